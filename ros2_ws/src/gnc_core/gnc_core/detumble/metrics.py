"""Detumbling metrics of Avanzini & Giulietti (JGCD 2012), Sec. IV, on sampled time histories.

Layout: sample times ``t`` (K,) in s, shared by the batch; scalar histories (..., K) and vector
histories (..., K, 3) with any leading batch axes. Times returned in orbits when an orbit period
(s) is given. A level never reached within the record gives NaN.

- ``t_95``: time at which |w| has fallen by 95 % of its initial value (Fig. 7's dashed line);
- ``t_F``: time at which |w| < 1e-4 rad/s (the paper's "stopped", 99.99 % of ~1 rad/s);
- energy index ``E = int_0^t_F sum_i |m_i| dt`` (A m^2 s), proportional to the coils' energy;
- the angle ``alpha`` between w and b (Fig. 5).
"""

from __future__ import annotations

import numpy as np

from ..attitude.checks import finite_array, positive_array
from ..attitude.vector import cross

REST_RATE = 1e-4  # rad/s, the paper's threshold for t_F


def rate_norm(omega_body) -> np.ndarray:
    """|w| (rad/s) of a (..., K, 3) history."""
    return np.linalg.norm(finite_array('omega_body', omega_body, last_dim=3), axis=-1)


def _check_history(t, signal):
    times = finite_array('t', t)
    values = np.asarray(signal, dtype=float)
    if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0.0):
        raise ValueError('t must be a strictly increasing 1-D array of at least two sample times')
    if values.shape[-1] != times.size:
        raise ValueError(f'signal must have {times.size} samples on its last axis, got shape {values.shape}')
    if np.any(np.isnan(values)):
        raise ValueError('signal must not contain NaN')
    return times, values


def crossing_time(t, signal, threshold, persistent: bool = False) -> np.ndarray:
    """Time (s) at which ``signal`` (..., K) falls to ``threshold`` (broadcast to the batch).

    Linear interpolation between the samples either side. ``persistent=False``: the first such
    time; ``persistent=True``: the time after which the signal stays at or below the threshold.
    NaN where it never gets there (or, persistent, ends above it).
    """
    times, values = _check_history(t, signal)
    level = np.broadcast_to(np.asarray(threshold, dtype=float), values.shape[:-1])[..., None]
    below = values <= level
    if persistent:
        above = ~below
        last_above = values.shape[-1] - 1 - np.argmax(above[..., ::-1], axis=-1)
        index = np.where(np.any(above, axis=-1), last_above + 1, 0)
        reached = ~above[..., -1]
    else:
        index = np.argmax(below, axis=-1)
        reached = np.any(below, axis=-1)
    index = np.minimum(index, values.shape[-1] - 1)
    before = np.maximum(index - 1, 0)
    v0 = np.take_along_axis(values, before[..., None], -1)[..., 0]
    v1 = np.take_along_axis(values, index[..., None], -1)[..., 0]
    t0, t1 = times[before], times[index]
    fraction = np.where(v1 != v0, (level[..., 0] - v0) / np.where(v1 != v0, v1 - v0, 1.0), 0.0)
    crossing = np.where(index == 0, times[0], t0 + fraction * (t1 - t0))
    return np.where(reached, crossing, np.nan)


def reduction_time(t, rate, orbit_period, fraction: float = 0.95, persistent: bool = False) -> np.ndarray:
    """t_95 (orbits) for ``fraction=0.95``: when |w| (..., K) first reaches (1 - fraction) |w(t_0)|."""
    times, values = _check_history(t, rate)
    period = positive_array('orbit_period', orbit_period)
    return (crossing_time(times, values, (1.0 - fraction) * values[..., 0], persistent) - times[0]) / period


def rest_time(t, rate, orbit_period, threshold: float = REST_RATE, persistent: bool = False) -> np.ndarray:
    """t_F (orbits): when |w| (..., K) first reaches ``threshold`` (rad/s, default the paper's 1e-4)."""
    times, values = _check_history(t, rate)
    period = positive_array('orbit_period', orbit_period)
    return (crossing_time(times, values, threshold, persistent) - times[0]) / period


def energy_index(t, dipole_body, t_end=None, hold: str = 'zoh') -> np.ndarray:
    """E = int_{t_0}^{t_end} sum_i |m_i| dt (A m^2 s) of a (..., K, 3) dipole history.

    ``hold='zoh'``: sample k holds over [t_k, t_k+1) (a zero-order-hold command; the last sample
    adds nothing); ``hold='linear'``: trapezoidal rule. ``t_end`` (s, per batch member, e.g. t_F in
    s) defaults to the last sample; NaN gives NaN.
    """
    dipole = finite_array('dipole_body', dipole_body, last_dim=3)
    times, total = _check_history(t, np.sum(np.abs(dipole), axis=-1))
    end = np.broadcast_to(times[-1] if t_end is None else np.asarray(t_end, dtype=float), total.shape[:-1])
    upper = np.minimum(times[1:], end[..., None])
    width = np.clip(upper - times[:-1], 0.0, None)
    if hold == 'zoh':
        integral = np.sum(total[..., :-1] * width, axis=-1)
    elif hold == 'linear':
        slope = np.diff(total, axis=-1) / np.diff(times)
        integral = np.sum(total[..., :-1] * width + 0.5 * slope * width**2, axis=-1)
    else:
        raise ValueError(f"hold must be 'zoh' or 'linear', got {hold!r}")
    return np.where(np.isnan(end), np.nan, integral)


def peak_dipole_sum(dipole_body) -> np.ndarray:
    """max over the record of sum_i |m_i| (A m^2); the paper's P_max (6.0 A m^2 when all coils saturate)."""
    dipole = finite_array('dipole_body', dipole_body, last_dim=3)
    return np.max(np.sum(np.abs(dipole), axis=-1), axis=-1)


def rate_field_angle(omega_body, field_body) -> np.ndarray:
    """alpha in [0, pi] (rad) between w and b (Fig. 5), NaN where either vector is zero."""
    omega = finite_array('omega_body', omega_body, last_dim=3)
    field = finite_array('field_body', field_body, last_dim=3)
    sine = np.linalg.norm(cross(omega, field), axis=-1)
    cosine = np.sum(omega * field, axis=-1)
    defined = (np.linalg.norm(omega, axis=-1) > 0.0) & (np.linalg.norm(field, axis=-1) > 0.0)
    return np.where(defined, np.arctan2(sine, cosine), np.nan)
