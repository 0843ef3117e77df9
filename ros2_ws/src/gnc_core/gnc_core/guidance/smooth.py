"""Equations (14)-(20) of the NMPC paper (Section 3), implemented literally, in SI (m, s, rad).

Planar orbital elements p = [a, e, theta, omega] of the paper: theta is the polar angle of a point
in the orbit plane, measured from the plane's reference direction. Read literally ("theta = nu -
omega"), the true anomaly is nu = theta + omega, which makes (14), (15) and (18) consistent: (14)
equates the flight-path angles of two orbits at theta, (15) their radii (errata, "Convention").
With theta the argument of latitude, the paper's omega is minus the classical argument of perigee.

Orbits are indexed as in the paper: orbit 1 is the servicer's parking orbit, orbit i + 1 the one
entered at impulse i, orbit N + 1 the target's. theta_0 = theta_S(0) (which (19) leaves undefined).
Mean-anomaly differences are taken modulo 2 pi (the paper omits this). ``omega_in_anomaly=False``
evaluates the mean anomalies at nu = theta, the (incorrect) timing that reproduces Table 1's T_i.
"""

from __future__ import annotations

import numpy as np

from ..orbit import elements as el
from ..orbit._checks import as_finite, require

TWO_PI = 2.0 * np.pi


def tangency_residuals(a_i, e_i, omega_i, a_j, e_j, omega_j, theta):
    """(f_i1, f_i2) of eqs. (14)-(15) for orbits i and j = i + 1 at the impulse polar angle theta.

    f_i1 [-]: e_i sin(theta + w_i) + e_i e_j sin(w_i - w_j) - e_j sin(theta + w_j) (flight-path angles);
    f_i2 [m]: a_i (1 - e_i^2)[1 + e_j cos(theta + w_j)] - a_j (1 - e_j^2)[1 + e_i cos(theta + w_i)] (radii).
    Both vanish when the orbits are tangent at theta. Angles [rad], a [m].
    """
    a_i, e_i, omega_i, a_j, e_j, omega_j, theta = (as_finite(v, name) for v, name in zip(
        (a_i, e_i, omega_i, a_j, e_j, omega_j, theta), ('a_i', 'e_i', 'omega_i', 'a_j', 'e_j', 'omega_j', 'theta')))
    f1 = e_i * np.sin(theta + omega_i) + e_i * e_j * np.sin(omega_i - omega_j) - e_j * np.sin(theta + omega_j)
    f2 = (a_i * (1 - e_i ** 2) * (1 + e_j * np.cos(theta + omega_j))
          - a_j * (1 - e_j ** 2) * (1 + e_i * np.cos(theta + omega_i)))
    return f1, f2


def flight_path_roots(e_i, omega_i, e_j, omega_j):
    """The two polar angles theta [rad] in [0, 2 pi) (..., 2) where (14) holds, in closed form.

    (14) is A sin(theta) + B cos(theta) + C = 0 with A = e_i cos w_i - e_j cos w_j,
    B = e_i sin w_i - e_j sin w_j, C = e_i e_j sin(w_i - w_j). NaN where it has no root (|C| > R).
    Identical (e, omega) pairs make (14) vacuous and are refused.
    """
    e_i, omega_i, e_j, omega_j = (as_finite(v, n) for v, n in zip((e_i, omega_i, e_j, omega_j),
                                                                   ('e_i', 'omega_i', 'e_j', 'omega_j')))
    big_a = e_i * np.cos(omega_i) - e_j * np.cos(omega_j)
    big_b = e_i * np.sin(omega_i) - e_j * np.sin(omega_j)
    big_c = e_i * e_j * np.sin(omega_i - omega_j)
    amplitude = np.hypot(big_a, big_b)
    require(amplitude > 0, 'flight_path_roots: orbits with identical (e, omega) have no distinct tangent point')
    phase = np.arctan2(big_b, big_a)  # A sin + B cos = R sin(theta + phase)
    ratio = -big_c / amplitude
    with np.errstate(invalid='ignore'):
        base = np.arcsin(ratio)
    roots = np.stack([base - phase, np.pi - base - phase], axis=-1)
    return np.where(np.abs(ratio)[..., None] <= 1.0, el.wrap_to_2pi(roots), np.nan)


def impulse_radius(a, e, omega, theta):
    """r_i of eq. (18): a (1 - e^2) / (1 + e cos(theta + omega)) [m] at polar angle theta on orbit (a, e, omega)."""
    a, e, omega, theta = (as_finite(v, n) for v, n in zip((a, e, omega, theta), ('a', 'e', 'omega', 'theta')))
    return a * (1 - e ** 2) / (1 + e * np.cos(theta + omega))


def velocity_change(mu, r, a_before, a_after):
    """Signed Delta v_i = v_i^+ - v_i^- of eq. (17) [m/s] (vis-viva at radius r [m]); negative = braking."""
    r, a_before, a_after = (as_finite(v, n) for v, n in zip((r, a_before, a_after), ('r', 'a_before', 'a_after')))
    v_after = np.sqrt(mu * (2.0 / r - 1.0 / a_after))
    v_before = np.sqrt(mu * (2.0 / r - 1.0 / a_before))
    return v_after - v_before


def mean_anomaly(theta, e, omega, omega_in_anomaly=True):
    """Mean anomaly [rad] in (-pi, pi] at polar angle theta on an orbit (e, omega) of the paper.

    omega_in_anomaly=True: nu = theta + omega (correct under the literal convention);
    False: nu = theta (the paper's evident computation behind Table 1's T_i; errata "Times").
    """
    theta, omega = as_finite(theta, 'theta'), as_finite(omega, 'omega')
    nu = theta + omega if omega_in_anomaly else theta
    return el.mean_from_true_anomaly(nu, e)


def coast_times(mu, a, e, omega, theta_start, theta_impulses, omega_in_anomaly=True):
    """Delta t_i of eq. (20) [s] (N,), i = 1..N, and their sum t_f of eq. (19).

    a, e, omega: orbits 1..N (N,) [m, -, rad]; theta_start = theta_0 = theta_S(0) [rad];
    theta_impulses: theta_1..theta_N (N,) [rad]. Delta t_i = ((M_i^- - M_{i-1}^+) mod 2 pi) / n_i, with
    both mean anomalies on orbit i: at theta_i and at theta_{i-1}.
    """
    a, e, omega = (np.atleast_1d(as_finite(v, n)) for v, n in zip((a, e, omega), ('a', 'e', 'omega')))
    theta_impulses = np.atleast_1d(as_finite(theta_impulses, 'theta_impulses'))
    require(a.shape == e.shape == omega.shape == theta_impulses.shape and a.ndim == 1,
            'coast_times: a, e, omega and theta_impulses must be 1-D arrays of equal length N')
    theta_prev = np.concatenate([[float(theta_start)], theta_impulses[:-1]])
    delta_m = np.mod(mean_anomaly(theta_impulses, e, omega, omega_in_anomaly)
                     - mean_anomaly(theta_prev, e, omega, omega_in_anomaly), TWO_PI)
    times = delta_m / np.sqrt(mu / a ** 3)
    return times, float(np.sum(times))


def chasing_residual(mu, a, e, omega, theta_start, theta_impulses, a_target, e_target, omega_target,
                     theta_target_start, omega_in_anomaly=True):
    """f_3 of eq. (16) [rad], wrapped to (-pi, pi]: zero when the servicer meets the target at theta_N.

    (M_T(0) - M_N^+) + sum_i (a_i / a_T)^(3/2) (M_i^- - M_{i-1}^+), the mean-anomaly differences mod 2 pi;
    M_T(0) and M_N^+ are on the target's orbit (N + 1) at theta_T(0) and theta_N. Orbits 1..N as in
    ``coast_times``; equivalent to n_T t_f = M_N^+ - M_T(0) (mod 2 pi).
    """
    times, t_f = coast_times(mu, a, e, omega, theta_start, theta_impulses, omega_in_anomaly)
    m_target_0 = mean_anomaly(theta_target_start, e_target, omega_target, omega_in_anomaly)
    m_target_n = mean_anomaly(np.atleast_1d(theta_impulses)[-1], e_target, omega_target, omega_in_anomaly)
    n_target = np.sqrt(mu / a_target ** 3)
    return float(el.wrap_to_pi(m_target_0 - m_target_n + n_target * t_f))
