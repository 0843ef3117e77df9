"""First-order J2 periodic terms and the mean <-> osculating map (13), in equinoctial elements.

osculating = mean + delta(mean), with delta = -J2 R_e^2 (x^(lp) + x^(sp)) as in (13) plus the m = 2
short-period terms Appendix A lacks. Elements are [a, h, k, p, q, lam] (..., 6) [m, -, -, -, -, rad].

Terms (see ../shared/notes/paper-errata.md, "Sections 2, 4 and Appendices A, B"):

- ``long_periodic_delta``: (A.1) corrected - lam^(lp) has 4 eta^2 (s3^2 - s1^2)^2 Theta, the overall
  signs of h^(lp) and p^(lp) are reversed, ``p_2`` in q^(lp) is p. These are Brouwer's long-period
  terms; they are singular at the critical inclination (cos^2 i = 1/5, s3^2 = s1^2).
- ``short_periodic_delta``: (A.2) corrected - eps2 = k cos L + h sin L (= e cos nu), the first
  lam^(sp) denominator has no (s3^2 - s1^2)^2, its second coefficient is 3 s3^2 - 2, Lambda is lam.
  These are the m = 0 short-period terms (independent of omega).
- ``short_periodic_m2_delta``: the m = 2 short-period terms (in 2 omega + j f, proportional to sin^2 i
  or sin i cos i), from Brouwer (1959) in the classical form of Schaub & Junkins App. F, with the
  term -e / (eta (1 + eta)) (e dM) that their (F.11) for M + omega + Omega lacks, mapped to
  equinoctial elements to first order.

``printed=True`` evaluates (A.1) and (A.2) literally as printed, typos included, only so that tests
can show what the typos cost (``p_2`` read as p; Lambda read as lam).

Map ``model`` names (what the periodic part contains):
``'first_order'`` (default) lp + sp + m = 2 sp: Brouwer's complete first-order theory;
``'appendix_a'`` lp + sp of Appendix A (the paper's plant, (13));
``'long_periodic'`` lp only (the paper's process model (25));
``'secular'`` no periodic terms (mean = osculating).

Measured against Cowell (tests/test_orbit_periodic.py): mean propagation + 'first_order' stays within
0.51 km (servicer, i = 5 deg) and 31-34 m (65, 98 deg) over one orbit, 0.59 km over 7266 s, with the
error falling 100x per decade of J2; 'long_periodic' (the paper's process model) is off by 9.7 km.
The (F.11) fix term belongs to the short-period parts only: the long-period part of Schaub &
Junkins equals the corrected (A.1) without it.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_vectors, require
from .constants import STANDARD, EarthConstants
from .elements import (cartesian_to_equinoctial, check_equinoctial, equinoctial_to_cartesian, true_longitude,
                       wrap_to_2pi, wrap_to_pi)

MODELS = ('first_order', 'appendix_a', 'long_periodic', 'secular')


class _Aux:
    """The auxiliary quantities of Appendix A for a batch of mean equinoctial elements."""

    def __init__(self, x):
        self.a, self.h, self.k, self.p, self.q, self.lam = (x[..., i] for i in range(6))
        h, k, p, q = self.h, self.k, self.p, self.q
        self.big_l = true_longitude(x)
        cl, sl = np.cos(self.big_l), np.sin(self.big_l)
        self.cos_l, self.sin_l = cl, sl
        self.eta = np.sqrt(1.0 - h * h - k * k)
        self.eps1 = np.hypot(h, k)
        self.eps2 = k * cl + h * sl                 # e cos(nu)   (corrected sign)
        self.eps2_printed = k * cl - h * sl
        self.eps3 = k * sl - h * cl                 # e sin(nu)
        self.s1sq = p * p + q * q                   # sigma_1^2 = tan^2(i/2)
        self.s2 = 1.0 + self.s1sq                   # sigma_2
        self.s3 = 1.0 - self.s1sq                   # sigma_3
        self.tau1 = q * cl + p * sl
        self.tau2 = q * sl - p * cl
        self.zeta1 = q * k + p * h                  # tan(i/2) e cos(omega)
        self.zeta2 = q * h - p * k                  # tan(i/2) e sin(omega)
        self.crit = self.s3 ** 2 - self.s1sq        # sigma_3^2 - sigma_1^2, zero at the critical inclination
        self.theta_lp = 1.0 + 5.0 * self.s3 ** 2 / (2.0 * self.crit)
        s = self.s1sq
        self.pi_lp = 28 - 150 * s + 290 * s ** 2 - 215 * s ** 3 + 60 * s ** 4 - 7 * s ** 5
        self.l_minus_lam = wrap_to_pi(self.big_l - self.lam)


def _check_model(model):
    require(model in MODELS, f'model must be one of {MODELS}, got {model!r}')


def _check_not_critical(aux):
    # (A.1) divides by (s3^2 - s1^2)^2 ~ (1 - 5 cos^2 i)^2: refuse inclinations within ~0.01 deg.
    require(np.abs(aux.crit) > 1e-4, 'x: inclination at the critical inclination (63.43 deg or 116.57 deg): '
            'the first-order long-periodic terms (A.1) are singular there')


def _long_periodic_terms(aux, printed=False):
    """x^(lp) of (A.1) (..., 6), so that the long-periodic osculating offset is -J2 R_e^2 x^(lp)."""
    a, h, k, p, q, eta = aux.a, aux.h, aux.k, aux.p, aux.q, aux.eta
    z1, z2, crit, big_theta, big_pi = aux.zeta1, aux.zeta2, aux.crit, aux.theta_lp, aux.pi_lp
    base = 8.0 * a ** 2 * eta ** 4 * aux.s2 ** 2 * crit ** 2
    crit_power_lam = crit if printed else crit ** 2
    lam_lp = z1 * z2 / (base * (1.0 + eta)) * (4.0 * eta ** 2 * crit_power_lam * big_theta + (1.0 + eta) * big_pi)
    sign = -1.0 if printed else 1.0
    h_lp = sign * (2.0 * eta ** 2 * (q * z2 - p * z1) * crit ** 2 * big_theta + k * z1 * z2 * big_pi) / base
    k_lp = -(2.0 * eta ** 2 * (q * z1 + p * z2) * crit ** 2 * big_theta + h * z1 * z2 * big_pi) / base
    factor_pq = aux.s3 / (16.0 * a ** 2 * eta ** 4 * aux.s2 * crit ** 2)
    p_lp = sign * factor_pq * (5.0 * q * aux.s2 ** 2 * z1 * z2 + (k * z2 + h * z1) * crit ** 2 * big_theta)
    q_lp = -factor_pq * (5.0 * p * aux.s2 ** 2 * z1 * z2 - (k * z1 - h * z2) * crit ** 2 * big_theta)
    return np.stack([np.zeros_like(a), h_lp, k_lp, p_lp, q_lp, lam_lp], axis=-1)


def _short_periodic_terms(aux, printed=False):
    """x^(sp) of (A.2) (..., 6): the m = 0 short-period terms, offset -J2 R_e^2 x^(sp)."""
    a, h, k, p, q, eta, s2, s3 = aux.a, aux.h, aux.k, aux.p, aux.q, aux.eta, aux.s2, aux.s3
    eps2 = aux.eps2_printed if printed else aux.eps2
    eps3 = aux.eps3
    c_a = s3 ** 2 - 2.0 * aux.s1sq                 # = sigma_2^2 (3 cos^2 i - 1) / 2
    c_l = 3.0 * s3 ** 2 - (2.0 * aux.s1sq if printed else 2.0)
    center = aux.l_minus_lam + eps3                # (L - lam) + e sin(nu): equation of the centre + e sin nu
    a_sp = -c_a / (a * eta ** 6 * s2 ** 2) * ((1.0 + eps2) ** 3 - eta ** 3)
    first_den = 2.0 * a ** 2 * eta ** 4 * (1.0 + eta) * s2 ** 2 * (aux.crit ** 2 if printed else 1.0)
    lam_sp = (-eps3 * c_a / first_den * ((1.0 + eps2) * (2.0 + eps2) + eta ** 2)
              - 3.0 * c_l / (2.0 * a ** 2 * eta ** 4 * s2 ** 2) * center)
    bracket = eta ** 2 + (1.0 + eps2) * (2.0 + eps2)
    common = c_a / (2.0 * a ** 2 * eta ** 4 * s2 ** 2)
    rot = 3.0 * (3.0 * s3 ** 2 - 2.0) / (2.0 * a ** 2 * eta ** 4 * s2 ** 2) * center
    const = c_a / (2.0 * a ** 2 * eta ** 2 * (1.0 + eta) * s2 ** 2)
    h_sp = -h * const - common * (h * (1.0 + eps2) + bracket * aux.sin_l) - k * rot
    k_sp = -k * const - common * (k * (1.0 + eps2) + bracket * aux.cos_l) + h * rot
    node = 3.0 * s3 / (2.0 * a ** 2 * eta ** 4 * s2) * center
    return np.stack([a_sp, h_sp, k_sp, q * node, -p * node, lam_sp], axis=-1)


def _m2_classical_deltas(aux, j2_re2):
    """m = 2 short-period offsets in classical form: da, de, di, dOmega, dlam, e*dM (Brouwer / S&J App. F)."""
    a, e, eta = aux.a, aux.eps1, aux.eta
    lon_peri = np.arctan2(aux.h, aux.k)
    raan = np.arctan2(aux.p, aux.q)
    tan_half = np.sqrt(aux.s1sq)
    cos_i = aux.s3 / aux.s2
    sin_i = 2.0 * tan_half / aux.s2
    sin2 = sin_i ** 2
    nu = aux.big_l - lon_peri
    argp = lon_peri - raan
    gamma2 = 0.5 * j2_re2 / a ** 2                  # J2/2 (R_e/a)^2
    gamma2p = gamma2 / eta ** 4
    a_r = (1.0 + e * np.cos(nu)) / eta ** 2         # a / r
    c1, c2, c3 = (np.cos(2.0 * argp + j * nu) for j in (1, 2, 3))
    s1, s2_, s3 = (np.sin(2.0 * argp + j * nu) for j in (1, 2, 3))
    cf = np.cos(nu)
    d_a = 3.0 * a * gamma2 * sin2 * a_r ** 3 * c2
    d_e = 0.5 * eta ** 2 * (3.0 * gamma2 * sin2 / eta ** 6 * (e + 3.0 * cf + 3.0 * e * cf ** 2 + e ** 2 * cf ** 3) * c2
                            - gamma2p * sin2 * (3.0 * c1 + c3))
    d_i = 0.5 * gamma2p * cos_i * sin_i * (3.0 * c2 + 3.0 * e * c1 + e * c3)
    big_s = 3.0 * s2_ + 3.0 * e * s1 + e * s3
    d_raan = 0.5 * gamma2p * cos_i * big_s
    e_dm = -0.75 * gamma2p * eta ** 3 * sin2 * ((-(a_r * eta) ** 2 - a_r + 1.0) * s1
                                                 + ((a_r * eta) ** 2 + a_r + 1.0 / 3.0) * s3)
    d_lam = (0.25 * gamma2p * (3.0 - 5.0 * cos_i ** 2) * big_s + 0.5 * gamma2p * cos_i * big_s
             - e / (eta * (1.0 + eta)) * e_dm)      # the last term is the fix to (F.11)
    return d_a, d_e, d_i, d_raan, d_lam, e_dm, lon_peri, raan, tan_half


def _classical_to_equinoctial_offsets(d_a, d_e, d_i, d_raan, d_lam, e_dm, e, lon_peri, raan, tan_half):
    """First-order map of classical offsets to [da, dh, dk, dp, dq, dlam]; e*d(varpi) = e*dlam - e*dM."""
    e_dvarpi = e * d_lam - e_dm
    cw, sw = np.cos(lon_peri), np.sin(lon_peri)
    co, so = np.cos(raan), np.sin(raan)
    d_tan = 0.5 * d_i * (1.0 + tan_half ** 2)
    return np.stack([d_a, d_e * sw + e_dvarpi * cw, d_e * cw - e_dvarpi * sw,
                     d_tan * so + tan_half * co * d_raan, d_tan * co - tan_half * so * d_raan, d_lam], axis=-1)


def long_periodic_delta(x, constants: EarthConstants = STANDARD, printed: bool = False):
    """Long-periodic osculating offset -J2 R_e^2 x^(lp) of (A.1) at mean elements x (..., 6)."""
    aux = _Aux(check_equinoctial(x))
    _check_not_critical(aux)
    return -constants.j2 * constants.r_e ** 2 * _long_periodic_terms(aux, printed)


def short_periodic_delta(x, constants: EarthConstants = STANDARD, printed: bool = False):
    """m = 0 short-periodic offset -J2 R_e^2 x^(sp) of (A.2) at mean elements x (..., 6)."""
    aux = _Aux(check_equinoctial(x))
    return -constants.j2 * constants.r_e ** 2 * _short_periodic_terms(aux, printed)


def short_periodic_m2_delta(x, constants: EarthConstants = STANDARD):
    """m = 2 short-periodic offset (terms in 2 omega + j nu) at mean elements x (..., 6)."""
    aux = _Aux(check_equinoctial(x))
    return _m2_delta(aux, constants)


def _m2_delta(aux, constants):
    *deltas, lon_peri, raan, tan_half = _m2_classical_deltas(aux, constants.j2 * constants.r_e ** 2)
    return _classical_to_equinoctial_offsets(*deltas, aux.eps1, lon_peri, raan, tan_half)


def periodic_delta(x, constants: EarthConstants = STANDARD, model: str = 'first_order', printed: bool = False):
    """Osculating minus mean elements (..., 6) at mean elements x for a map ``model`` (see module doc)."""
    _check_model(model)
    x = check_equinoctial(x)
    if model == 'secular':
        return np.zeros_like(x)
    aux = _Aux(x)
    _check_not_critical(aux)
    terms = _long_periodic_terms(aux, printed)
    if model != 'long_periodic':
        terms = terms + _short_periodic_terms(aux, printed)
    delta = -constants.j2 * constants.r_e ** 2 * terms
    if model == 'first_order':
        delta = delta + _m2_delta(aux, constants)
    return delta


def mean_to_osculating(x, constants: EarthConstants = STANDARD, model: str = 'first_order', printed: bool = False):
    """Osculating equinoctial elements from mean ones, eq. (13) (+ m = 2 terms for 'first_order')."""
    x = check_equinoctial(x)
    out = x + periodic_delta(x, constants, model, printed)
    out[..., 5] = wrap_to_2pi(out[..., 5])
    return out


def osculating_to_mean(x_osc, constants: EarthConstants = STANDARD, model: str = 'first_order',
                       printed: bool = False, tol: float = 1e-13, max_iter: int = 20, return_iterations: bool = False):
    """Mean elements whose ``mean_to_osculating`` image is x_osc (..., 6): fixed point x <- x_osc - delta(x).

    Converges in 3-5 iterations (the map's Jacobian is I + O(J2)); stops when every element moves
    by less than ``tol`` (relative for a, absolute otherwise). Raises RuntimeError if not converged.
    """
    x_osc = check_equinoctial(x_osc, 'x_osc')
    x = x_osc.copy()
    for iteration in range(1, max_iter + 1):
        new = x_osc - periodic_delta(x, constants, model, printed)
        new[..., 5] = x_osc[..., 5] + wrap_to_pi(new[..., 5] - x_osc[..., 5])
        change = np.abs(new - x)
        change[..., 0] /= x_osc[..., 0]
        x = new
        if np.all(change < tol):
            x[..., 5] = wrap_to_2pi(x[..., 5])
            return (x, iteration) if return_iterations else x
    raise RuntimeError(f'osculating_to_mean did not converge in {max_iter} iterations (max change {change.max():.3g})')


def mean_to_cartesian(x_mean, constants: EarthConstants = STANDARD, model: str = 'first_order'):
    """Cartesian ECI state [r, v] (..., 6) [m, m/s] of mean equinoctial elements under map ``model``."""
    return equinoctial_to_cartesian(mean_to_osculating(x_mean, constants, model), constants.mu)


def cartesian_to_mean(rv, constants: EarthConstants = STANDARD, model: str = 'first_order'):
    """Mean equinoctial elements (..., 6) of a Cartesian ECI state (..., 6), with the inverse of ``model``."""
    return osculating_to_mean(cartesian_to_equinoctial(rv, constants.mu), constants, model)


def apply_impulse_to_mean(x_mean, dv_eci, constants: EarthConstants = STANDARD, model: str = 'first_order'):
    """Mean elements after an impulse dv_eci (..., 3) [m/s, ECI] at mean elements x_mean (..., 6).

    The impulse changes the osculating state (where it physically acts), which is then re-mapped
    to mean elements. Adding B(x_mean) dv to the mean elements instead, as (21) approximates, gets
    the mean semi-major-axis jump wrong by O(J2) (errata: about 0.13 %).
    """
    dv_eci = as_vectors(dv_eci, 'dv_eci', 3)
    rv = mean_to_cartesian(x_mean, constants, model)
    rv = np.concatenate([rv[..., :3], rv[..., 3:] + dv_eci], axis=-1)
    return cartesian_to_mean(rv, constants, model)
