"""Independent two-body truth for the reference-trajectory tests: polar-equation orbits and a DOP853 integrator.

Written from the textbook relations only (r = p / (1 + e cos nu), vis-viva, tan(gamma) = e sin nu /
(1 + e cos nu), the eccentricity vector), not from gnc_core.guidance. The paper's planar elements
use nu = theta + omega (its literal convention); theta is the polar angle from the node.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

DEG = np.pi / 180.0
MU_PAPER = 398601.2e9


def polar_radius(a, e, omega, theta):
    """Radius [m] of orbit (a, e, omega_paper) at polar angle theta [rad]: nu = theta + omega."""
    return a * (1 - e * e) / (1 + e * np.cos(theta + omega))


def polar_flight_path_angle(e, omega, theta):
    """Flight-path angle [rad] on orbit (e, omega_paper) at theta."""
    nu = theta + omega
    return np.arctan2(e * np.sin(nu), 1 + e * np.cos(nu))


def vis_viva(mu, r, a):
    return np.sqrt(mu * (2.0 / r - 1.0 / a))


def planar_state(mu, a, e, omega, theta):
    """Planar [x, y, vx, vy] on orbit (a, e, omega_paper) at theta (prograde)."""
    nu = theta + omega
    p = a * (1 - e * e)
    h = np.sqrt(mu * p)
    r = p / (1 + e * np.cos(nu))
    v_r, v_t = mu / h * e * np.sin(nu), h / r
    c, s = np.cos(theta), np.sin(theta)
    return np.array([r * c, r * s, v_r * c - v_t * s, v_r * s + v_t * c])


def two_body_rhs(mu):
    def rhs(_t, y):
        n = y.size // 2
        r = y[:n]
        return np.concatenate([y[n:], -mu * r / np.linalg.norm(r) ** 3])
    return rhs


def integrate(mu, y0, t_span, t_eval=None, events=None, dense=False):
    """DOP853 at rtol 1e-12, atol 1e-6 m / 1e-9 m/s (sub-millimetre over a few orbits)."""
    n = len(y0) // 2
    atol = np.r_[np.full(n, 1e-6), np.full(n, 1e-9)]
    return solve_ivp(two_body_rhs(mu), t_span, np.asarray(y0, float), method='DOP853', rtol=1e-12, atol=atol,
                     t_eval=t_eval, events=events, dense_output=dense)


def eccentricity_vector(mu, r, v):
    r, v = np.asarray(r, float), np.asarray(v, float)
    if r.size == 2:
        r, v = np.r_[r, 0.0], np.r_[v, 0.0]
    return np.cross(v, np.cross(r, v)) / mu - r / np.linalg.norm(r)


def perigee_radius(mu, r, v):
    """a (1 - e) from energy and the eccentricity vector."""
    a = 1.0 / (2.0 / np.linalg.norm(r) - np.dot(v, v) / mu)
    return a * (1.0 - np.linalg.norm(eccentricity_vector(mu, r, v)))


def flight_path_angle(r, v):
    return np.arcsin(np.dot(r, v) / (np.linalg.norm(r) * np.linalg.norm(v)))
