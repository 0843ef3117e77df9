"""Magnetorquer detumbling laws of Avanzini & Giulietti (JGCD 2012), batched over leading axes.

- rate feedback (8)/(14): ``m = -(k_w / |b|) (b_hat x w)``, torque ``m x b = -k_w (I - b_hat b_hat^T) w``;
- gain (30): ``k_w = 2 Omega (1 + sin xi_m) J_min``;
- standard B-dot (Stickler & Alfriend, the paper's Fig. 6): ``m = -K db/dt`` with
  ``K = k_w / |b_mean|^2``;
- modified B-dot (15): ``m = -(k_w / |b|) d(b_hat)/dt``;
- per-coil saturation at ``m_max`` (the paper states 2 A m^2 but not how it saturates): per-axis
  clipping (default; it is the reading that gives the paper's peak sum |m_i| = 6.0 A m^2) or
  direction-preserving scaling.

All vectors in body axes: rates rad/s, field T, field rate T/s, dipoles A m^2, gains
k_w in N m s (= kg m^2/s) and K in A m^2 s / T.
"""

from __future__ import annotations

import numpy as np

from ..attitude.checks import finite_array, nonnegative_array, nonzero_vectors, positive_array
from ..attitude.vector import cross

SATURATION_MODES = ('clip', 'scale')


def nominal_gain(orbit_rate, min_inertia, xi_m) -> np.ndarray:
    """Eq. (30): k-bar_w = 2 Omega (1 + sin xi_m) J_min (kg m^2/s).

    ``orbit_rate`` Omega in rad/s, ``min_inertia`` J_min in kg m^2, ``xi_m`` the orbit's inclination
    on the geomagnetic equator (rad). The paper does not say which xi_m (it varies with the Earth's
    rotation); callers choose it explicitly, e.g. its value at the start.
    """
    rate = positive_array('orbit_rate', orbit_rate)
    inertia = positive_array('min_inertia', min_inertia)
    xi = finite_array('xi_m', xi_m)
    return 2.0 * rate * (1.0 + np.sin(xi)) * inertia


def bdot_gain(rate_gain, mean_field) -> np.ndarray:
    """Standard B-dot gain K = k_w / |b_mean|^2 (A m^2 s/T), Sec. IV.A; ``mean_field`` in T."""
    return nonnegative_array('rate_gain', rate_gain) / positive_array('mean_field', mean_field) ** 2


def rate_feedback(omega_body, field_body, gain) -> np.ndarray:
    """Eq. (14): m = -(k_w/|b|) (b_hat x w) (A m^2) from absolute rate w (rad/s) and field b (T)."""
    omega = finite_array('omega_body', omega_body, last_dim=3)
    field, _ = nonzero_vectors('field_body', field_body)
    return rate_feedback_kernel(omega, field, nonnegative_array('gain', gain))


def rate_feedback_kernel(omega_body, field_body, gain) -> np.ndarray:
    """:func:`rate_feedback` without input checks, for integrator loops (b must be non-zero)."""
    norm2 = np.sum(field_body * field_body, axis=-1, keepdims=True)
    return -(np.asarray(gain)[..., None] / norm2) * cross(field_body, omega_body)


def bdot(field_rate_body, gain) -> np.ndarray:
    """Standard B-dot: m = -K db/dt (A m^2), db/dt in body axes (T/s), K in A m^2 s/T."""
    rate = finite_array('field_rate_body', field_rate_body, last_dim=3)
    return -nonnegative_array('gain', gain)[..., None] * rate


def modified_bdot(field_body, field_rate_body, gain) -> np.ndarray:
    """Eq. (15): m = -(k_w/|b|) d(b_hat)/dt (A m^2), with d(b_hat)/dt = (db/dt - b_hat (b_hat . db/dt)) / |b|."""
    field, _ = nonzero_vectors('field_body', field_body)
    rate = finite_array('field_rate_body', field_rate_body, last_dim=3)
    return modified_bdot_kernel(field, rate, nonnegative_array('gain', gain))


def modified_bdot_kernel(field_body, field_rate_body, gain) -> np.ndarray:
    """:func:`modified_bdot` without input checks, for integrator loops (b must be non-zero)."""
    norm2 = np.sum(field_body * field_body, axis=-1, keepdims=True)
    radial = np.sum(field_body * field_rate_body, axis=-1, keepdims=True) / norm2
    direction_rate = (field_rate_body - field_body * radial) / np.sqrt(norm2)
    return -(np.asarray(gain)[..., None] / np.sqrt(norm2)) * direction_rate


def saturate(dipole_body, max_dipole, mode: str = 'clip') -> tuple[np.ndarray, np.ndarray]:
    """Limit each coil to |m_i| <= m_max (A m^2); return (dipole, saturated axes mask (..., 3)).

    ``mode='clip'`` clips each axis on its own (changes the direction of m when one coil saturates);
    ``mode='scale'`` divides the whole vector by max_i |m_i| / m_max, keeping its direction. The
    paper does not say which; both keep the torque's power w . (m x b) of the rate law <= 0.
    """
    dipole = finite_array('dipole_body', dipole_body, last_dim=3)
    limit = positive_array('max_dipole', max_dipole)[..., None]
    if mode not in SATURATION_MODES:
        raise ValueError(f'mode must be one of {SATURATION_MODES}, got {mode!r}')
    return saturate_kernel(dipole, limit, mode), np.abs(dipole) > limit


def saturate_kernel(dipole_body, limit, mode: str) -> np.ndarray:
    """The saturated dipole of :func:`saturate` without checks; ``limit`` broadcasts against (..., 1)."""
    if mode == 'clip':
        return np.clip(dipole_body, -limit, limit)
    peak = np.max(np.abs(dipole_body), axis=-1, keepdims=True)
    return dipole_body * np.minimum(1.0, limit / np.maximum(peak, 1e-300))


def safe_command(dipole_body, max_dipole, mode: str = 'clip') -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A dipole command made safe to apply: (dipole (..., 3), rejected (...,), saturated axes (..., 3)).

    For actuator and node boundaries where a bad command must not stop the loop: a command with
    any NaN/inf component, or of the wrong shape per row, is rejected and replaced by zero dipole;
    the others are saturated as in :func:`saturate`. Callers log the flags.
    """
    limit = positive_array('max_dipole', max_dipole)[..., None]
    if mode not in SATURATION_MODES:
        raise ValueError(f'mode must be one of {SATURATION_MODES}, got {mode!r}')
    dipole = np.asarray(dipole_body, dtype=float)
    if dipole.ndim == 0 or dipole.shape[-1] != 3:
        raise ValueError(f'dipole_body must have a last axis of length 3, got shape {dipole.shape}')
    rejected = ~np.all(np.isfinite(dipole), axis=-1)
    cleaned = np.where(rejected[..., None], 0.0, dipole)
    return saturate_kernel(cleaned, limit, mode), rejected, np.abs(cleaned) > limit


def safe_dipole(dipole, max_dipole: float, mode: str = 'clip') -> tuple[np.ndarray, bool, np.ndarray]:
    """One incoming dipole command (3,) [A m^2, body axes] made safe: (dipole to apply (3,),
    rejected, saturated axes (3,)), for the actuator end of a link (the attitude plant node).

    NaN/inf: rejected, zero dipole. Over the coil limit ``max_dipole`` [A m^2]: saturated per
    ``mode`` (``clip``: each coil on its own, as real coils saturate; ``scale``: direction kept).
    :func:`safe_command` does the work; this only unbatches its flag.
    """
    applied, rejected, saturated = safe_command(np.asarray(dipole, dtype=float), max_dipole, mode)
    return applied, bool(rejected), saturated
