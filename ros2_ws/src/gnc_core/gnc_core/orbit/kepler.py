"""Two-body (Kepler) propagation of Cartesian ECI states (SI: m, m/s, s).

``kepler_propagate`` (checked, through the non-singular equinoctial elements of
:mod:`gnc_core.orbit.elements`) and ``kepler_propagate_fast`` (Lagrange f and g, no checks, for
optimiser loops). Used by the guidance (``gnc_core.guidance``) and by the attitude plant, which
predicts its orbit between an orbit plant's samples. Vectorised over leading batch axes.
"""

from __future__ import annotations

import numpy as np

from . import elements as el
from ._checks import as_finite, as_vectors


def kepler_propagate(rv, dt, mu):
    """Two-body state after a time ``dt`` [s] (broadcast against rv's batch axes) from rv (..., 6) [m, m/s].

    Exact Kepler motion: the mean longitude of the osculating equinoctial elements advances by n dt,
    with n = sqrt(mu / a^3). Works for any elliptic orbit except retrograde equatorial (core limitation).
    """
    return kepler_propagate_elements(kepler_elements(rv, mu), dt, mu)


def kepler_elements(rv, mu):
    """The osculating equinoctial elements (..., 6) that :func:`kepler_propagate` advances, from rv
    (..., 6) [m, m/s]: for a caller that propagates one state to many times (the attitude plant)."""
    return el.cartesian_to_equinoctial(as_vectors(rv, 'rv', 6), mu)


def kepler_propagate_elements(x, dt, mu):
    """:func:`kepler_propagate` from ``kepler_elements(rv, mu)``: the same numbers, bit for bit."""
    dt = as_finite(dt, 'dt')
    x, dt = np.broadcast_arrays(x, dt[..., None])
    x = x.copy()
    x[..., 5] = x[..., 5] + np.sqrt(mu / x[..., 0] ** 3) * dt[..., 0]
    return el.equinoctial_to_cartesian(x, mu)


def kepler_propagate_fast(rv, dt, mu, tol=1e-13, max_iter=50):
    """Two-body state after ``dt`` [s] by Lagrange f and g functions, without input checks (for optimiser loops).

    rv (B, 6) [m, m/s], dt (B,) [s]; elliptic orbits only (the caller guarantees it). Solves the
    eccentric-anomaly-difference form of Kepler's equation
    n dt = dE - (1 - r0/a) sin dE + (r0.v0 / sqrt(mu a)) (1 - cos dE), whose derivative
    1 - e cos(E0 + dE) > 0 makes the root unique for any dt (multi-revolution included).
    """
    r0, v0 = rv[:, :3], rv[:, 3:]
    radius0 = np.sqrt(np.sum(r0 * r0, axis=1))
    a = 1.0 / (2.0 / radius0 - np.sum(v0 * v0, axis=1) / mu)
    n = np.sqrt(mu / a ** 3)
    e_cos = 1.0 - radius0 / a
    e_sin = np.sum(r0 * v0, axis=1) / np.sqrt(mu * a)
    mean_motion_dt = n * dt
    revs = np.floor(mean_motion_dt / (2 * np.pi))
    target = mean_motion_dt - 2 * np.pi * revs
    d_e = target.copy()
    for _ in range(max_iter):
        s, c = np.sin(d_e), np.cos(d_e)
        step = (d_e - e_cos * s + e_sin * (1.0 - c) - target) / (1.0 - e_cos * c + e_sin * s)
        d_e -= step
        if np.all(np.abs(step) < tol):
            break
    s, c = np.sin(d_e), np.cos(d_e)
    d_e_total = d_e + 2 * np.pi * revs
    radius = a + (radius0 - a) * c + e_sin * a * s
    f = 1.0 - a / radius0 * (1.0 - c)
    g = dt + (s - d_e_total) / n
    f_dot = -np.sqrt(mu * a) / (radius * radius0) * s
    g_dot = 1.0 - a / radius * (1.0 - c)
    return np.concatenate([f[:, None] * r0 + g[:, None] * v0, f_dot[:, None] * r0 + g_dot[:, None] * v0], axis=1)
