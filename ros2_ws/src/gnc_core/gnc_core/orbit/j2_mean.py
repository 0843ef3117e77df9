"""Mean secular J2 dynamics in equinoctial elements: paper eqs. (10)-(12), and (B.1) as printed.

State: mean equinoctial elements x = [a, h, k, p, q, lam] (..., 6) [m, -, -, -, -, rad]
(see ``elements``). Under (11) a, e = sqrt(h^2 + k^2) and tan(i/2) = sqrt(p^2 + q^2) are constant
and the rates are too, so (11) has the exact closed-form solution ``propagate_mean``: (h, k) turns at
omega_dot + Omega_dot, (p, q) at Omega_dot, lam grows at M_dot + omega_dot + Omega_dot.

The printed (B.1) drift has typos (errata: spurious factor q in the p and q rows, wrong sign of
the J2 term in the lam row); ``b1_printed_drift`` keeps it only so a test can show its cost.
"""

from __future__ import annotations

import numpy as np

from .constants import STANDARD, EarthConstants
from .elements import check_equinoctial, wrap_to_2pi
from ._checks import as_finite, require


def _secular_factors(x, constants: EarthConstants):
    """Common factors of (11)-(12): n, the J2 scale J/(eta1 eta2^4 a^3), gamma, alpha, beta, eta2, eta3."""
    a, h, k, p, q = (x[..., i] for i in range(5))
    n = np.sqrt(constants.mu / a ** 3)
    eta1 = np.sqrt(constants.mu * a)
    eta2 = np.sqrt(1.0 - h * h - k * k)
    eta3 = 1.0 + p * p + q * q
    gamma = (1.0 - p * p - q * q) / eta3          # cos i
    alpha = -2.0 * p / eta3
    beta = 2.0 * q / eta3
    scale = constants.j2_strength / (eta1 * eta2 ** 4 * a ** 3)
    return n, scale, gamma, alpha, beta, eta2, eta3


def mean_element_rates(x, constants: EarthConstants = STANDARD):
    """d x / dt of the mean equinoctial elements under J2, eq. (11) [per s] (..., 6).

    Equal to the classical rates: h_dot = k (omega_dot + Omega_dot), k_dot = -h (omega_dot + Omega_dot),
    p_dot = q Omega_dot, q_dot = -p Omega_dot, lam_dot = M_dot + omega_dot + Omega_dot.
    """
    x = check_equinoctial(x)
    h, k, p, q = x[..., 1], x[..., 2], x[..., 3], x[..., 4]
    apsidal, node, lam_rate = _secular_rates(x, constants)
    return np.stack([np.zeros_like(h), k * apsidal, -h * apsidal, q * node, -p * node, lam_rate], axis=-1)


def _secular_rates(x, constants):
    """omega_dot + Omega_dot, Omega_dot and lam_dot [rad/s] of (11): (h, k) turns at the first, (p, q) at the
    second (p_dot = q Omega_dot: in (11) -eta3 J beta gamma with beta = 2 q / eta3)."""
    n, scale, gamma, alpha, beta, eta2, _ = _secular_factors(x, constants)
    tilt = x[..., 3] * alpha - x[..., 4] * beta    # = cos i - 1
    zonal = 3.0 * gamma * gamma - 1.0
    apsidal = scale * (zonal + 2.0 * gamma * tilt)
    lam_rate = scale * ((1.0 + eta2) * zonal + 2.0 * gamma * tilt) + n
    return apsidal, -2.0 * scale * gamma, lam_rate


def b1_printed_drift(x, constants: EarthConstants = STANDARD):
    """The drift (control-free) part of (B.1) exactly as printed, typos included [per s] (..., 6).

    For tests that measure what the typos cost; never used by the library itself.
    """
    x = check_equinoctial(x)
    h, k, p, q = x[..., 1], x[..., 2], x[..., 3], x[..., 4]
    n, scale, gamma, alpha, beta, eta2, eta3 = _secular_factors(x, constants)
    tilt = p * alpha - q * beta
    apsidal = scale * (3.0 * gamma ** 2 - 1.0 + 2.0 * gamma * tilt)
    return np.stack([
        np.zeros_like(h),
        k * apsidal,
        -h * apsidal,
        -scale * q * eta3 * beta * gamma,            # printed: extra factor q(j)
        -scale * q * eta3 * alpha * gamma,           # printed: extra factor q(j)
        -scale * ((3.0 * gamma ** 2 - 1.0) * (eta2 + 1.0) - 2.0 * gamma * tilt) + n,  # printed signs
    ], axis=-1)


def propagate_mean(x0, dt, constants: EarthConstants = STANDARD):
    """Exact solution of (11): mean elements at x0's epoch + dt [s]; x0 (..., 6), dt broadcasts with x0[..., 0].

    Returns (..., 6) with lam wrapped to [0, 2 pi).
    """
    return _propagate_mean(check_equinoctial(x0, 'x0'), as_finite(dt, 'dt'), constants)


def _propagate_mean(x0, dt, constants):
    """``propagate_mean`` of valid mean elements x0 and finite dt (no input checks)."""
    h, k, p, q, lam = (x0[..., i] for i in range(1, 6))
    apsidal_rate, node_rate, lam_rate = _secular_rates(x0, constants)
    turn_hk = apsidal_rate * dt
    turn_pq = node_rate * dt
    cos_hk, sin_hk = np.cos(turn_hk), np.sin(turn_hk)
    cos_pq, sin_pq = np.cos(turn_pq), np.sin(turn_pq)
    lam_t = wrap_to_2pi(lam + lam_rate * dt)
    out = np.empty(lam_t.shape + (6,))
    out[..., 0] = x0[..., 0]
    out[..., 1] = h * cos_hk + k * sin_hk
    out[..., 2] = k * cos_hk - h * sin_hk
    out[..., 3] = p * cos_pq + q * sin_pq
    out[..., 4] = q * cos_pq - p * sin_pq
    out[..., 5] = lam_t
    return out


def integrate_mean_euler(x0, duration, step, constants: EarthConstants = STANDARD, drift=None):
    """Forward-Euler integration of a mean drift (default (11)) over ``duration`` [s] with ``step`` [s].

    The span is cut into equal steps no longer than ``step``. The paper discretises (11) this way
    (Appendix B, T_s = 0.1 s). ``drift`` may be
    ``b1_printed_drift`` to reproduce the printed model. Returns the final mean elements (..., 6).
    """
    x = check_equinoctial(x0, 'x0').copy()
    require(np.isfinite(duration) and duration >= 0, 'duration must be a finite number >= 0')
    require(np.isfinite(step) and step > 0, 'step must be a finite number > 0')
    drift = mean_element_rates if drift is None else drift
    n_steps = int(np.ceil(duration / step - 1e-9))
    if n_steps == 0:
        return x
    step = duration / n_steps  # equal steps no longer than the requested one, ending on duration
    for _ in range(n_steps):
        x = x + step * drift(x, constants)
    x[..., 5] = wrap_to_2pi(x[..., 5])
    return x
