"""Cowell propagation of the Cartesian ECI state under point-mass gravity + J2 (the truth model).

State rv = [x, y, z, vx, vy, vz] (..., 6) [m, m/s] in ECI (z along the Earth's spin axis; J2 is
zonal, so no Earth rotation enters). Batch-capable: any leading shape is propagated at once.
Two integrators: a vectorised fixed-step classical RK4 (cheap, batch-friendly, error controlled
by ``step``) and scipy's adaptive DOP853 over the flattened batch (tight-tolerance reference).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ._checks import as_finite, as_vectors, require
from .constants import STANDARD, EarthConstants


def j2_acceleration(r, constants: EarthConstants = STANDARD, include_point_mass: bool = True):
    """Gravitational acceleration [m/s^2] (..., 3) at ECI position r (..., 3) [m]: -grad of ``potential``."""
    r = as_vectors(r, 'r', 3)
    radius2 = np.sum(r * r, axis=-1, keepdims=True)
    require(radius2 > 0, 'r: position must be non-zero')
    radius = np.sqrt(radius2)
    z2_over_r2 = r[..., 2:3] ** 2 / radius2
    factor = -1.5 * constants.j2 * constants.mu * constants.r_e ** 2 / radius ** 5
    acc = factor * r * (1.0 - 5.0 * z2_over_r2)
    acc[..., 2:3] += factor * r[..., 2:3] * 2.0
    if include_point_mass:
        acc = acc - constants.mu * r / radius ** 3
    return acc


def potential(r, constants: EarthConstants = STANDARD):
    """Specific gravitational potential energy V [J/kg] of point mass + J2 at r (..., 3) [m].

    V = -mu/r + mu J2 R_e^2 (3 z^2 / r^2 - 1) / (2 r^3); the acceleration is -grad V.
    """
    r = as_vectors(r, 'r', 3)
    radius = np.linalg.norm(r, axis=-1)
    sin_lat2 = (r[..., 2] / radius) ** 2
    return -constants.mu / radius + constants.mu * constants.j2 * constants.r_e ** 2 * (3.0 * sin_lat2 - 1.0) / (2.0 * radius ** 3)


def specific_energy(rv, constants: EarthConstants = STANDARD):
    """Conserved specific energy v^2/2 + V [J/kg] of the J2 problem (..., )."""
    rv = as_vectors(rv, 'rv', 6)
    return 0.5 * np.sum(rv[..., 3:] ** 2, axis=-1) + potential(rv[..., :3], constants)


def polar_angular_momentum(rv):
    """z-component of r x v [m^2/s] (..., ), conserved by the zonal J2 field."""
    rv = as_vectors(rv, 'rv', 6)
    return rv[..., 0] * rv[..., 4] - rv[..., 1] * rv[..., 3]


def derivative(rv, constants: EarthConstants = STANDARD, acceleration=None):
    """d rv / dt (..., 6). ``acceleration`` (..., 3) [m/s^2] (ECI) is added, e.g. thrust."""
    acc = j2_acceleration(rv[..., :3], constants)
    if acceleration is not None:
        acc = acc + acceleration
    return np.concatenate([rv[..., 3:], acc], axis=-1)


def _rk4_step(rv, dt, constants, acceleration):
    k1 = derivative(rv, constants, acceleration)
    k2 = derivative(rv + 0.5 * dt * k1, constants, acceleration)
    k3 = derivative(rv + 0.5 * dt * k2, constants, acceleration)
    k4 = derivative(rv + dt * k3, constants, acceleration)
    return rv + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _check_times(times):
    times = as_finite(times, 'times')
    require(times.ndim == 1 and times.size >= 1, 'times must be a non-empty 1-D array [s]')
    require(np.all(np.diff(times) >= 0), 'times must be non-decreasing')
    return times


def propagate_rk4(rv0, times, constants: EarthConstants = STANDARD, step: float = 10.0, acceleration=None):
    """Fixed-step RK4 Cowell propagation from t = times[0] to every entry of ``times`` [s].

    rv0 (..., 6) at times[0]; returns (len(times), ..., 6). Each interval is split into equal steps
    no longer than ``step`` [s] so that the output times are hit exactly. ``acceleration`` (..., 3)
    [m/s^2] is a constant extra ECI acceleration (a finite burn) applied over the whole span.
    Global error ~ step^4: about 1.4 cm over one 7000 km orbit at 10 s, 1 mm at 5 s (see tests).
    """
    rv = as_vectors(rv0, 'rv0', 6).copy()
    times = _check_times(times)
    require(np.isfinite(step) and step > 0, 'step must be a finite number > 0')
    out = np.empty((times.size,) + rv.shape)
    out[0] = rv
    for index in range(1, times.size):
        span = times[index] - times[index - 1]
        n_steps = int(np.ceil(span / step - 1e-12)) if span > 0 else 0
        for _ in range(n_steps):
            rv = _rk4_step(rv, span / n_steps, constants, acceleration)
        out[index] = rv
    return out


def propagate_dop853(rv0, times, constants: EarthConstants = STANDARD, rtol: float = 1e-12,
                     atol_position: float = 1e-6, acceleration=None):
    """Adaptive DOP853 (scipy) Cowell propagation of a batch, outputs at ``times`` [s] (len(times), ..., 6).

    The batch is flattened into one ODE so the whole batch shares the step sequence.
    atol is atol_position [m] on positions and atol_position * 1e-3 [m/s] on velocities.
    """
    rv = as_vectors(rv0, 'rv0', 6)
    times = _check_times(times)
    shape = rv.shape
    if times.size == 1 or times[-1] == times[0]:
        return np.broadcast_to(rv, (times.size,) + shape).copy()
    flat = rv.reshape(-1, 6)
    atol = np.tile(np.array([atol_position] * 3 + [atol_position * 1e-3] * 3), flat.shape[0])
    extra = None if acceleration is None else np.broadcast_to(acceleration, shape[:-1] + (3,)).reshape(-1, 3)

    def rhs(_t, y):
        return derivative(y.reshape(-1, 6), constants, extra).ravel()

    sol = solve_ivp(rhs, (times[0], times[-1]), flat.ravel(), method='DOP853', t_eval=times,
                    rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f'DOP853 propagation failed: {sol.message}')
    return sol.y.T.reshape((times.size,) + shape)


def propagate(rv0, times, constants: EarthConstants = STANDARD, method: str = 'rk4', **options):
    """Cowell propagation with ``method`` 'rk4' (fixed step, default) or 'dop853' (adaptive)."""
    if method == 'rk4':
        return propagate_rk4(rv0, times, constants, **options)
    if method == 'dop853':
        return propagate_dop853(rv0, times, constants, **options)
    raise ValueError(f"method must be 'rk4' or 'dop853', got {method!r}")
