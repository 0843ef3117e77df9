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
from .elements import (_equinoctial_to_cartesian, _in_plane_equinoctial, _kepler_longitude, cartesian_to_equinoctial,
                       check_equinoctial, equinoctial_to_cartesian, wrap_to_2pi, wrap_to_pi)

MODELS = ('first_order', 'appendix_a', 'long_periodic', 'secular')


class _Aux:
    """The auxiliary quantities of Appendix A for a batch of mean equinoctial elements x (..., 6).

    ``longitude=False`` leaves out those of the true longitude L (cos L, sin L, eps2, eps3, L - lam):
    the long-periodic terms do not depend on L, and L costs a Kepler solve. ``base``: elements that
    broadcast against x with the same a, h^2 + k^2 and p^2 + q^2 (under the mean motion (11) a, e and
    i stay fixed: a propagation's start, shaped (..., 1, 6) against its (..., K, 6) points); the
    quantities that depend only on a, e and i (eta, sigma_1..3, Theta, Pi, ...) are then computed once
    per orbit from it instead of at every point (the same numbers to round-off).
    """

    def __init__(self, x, longitude=True, base=None):
        self.h, self.k, self.p, self.q, self.lam = (x[..., i] for i in range(1, 6))
        h, k = self.h, self.k
        orbit = x if base is None else base
        a, h0, k0, p0, q0 = (orbit[..., i] for i in range(5))
        self.a = a
        self.eta_sq = 1.0 - h0 * h0 - k0 * k0
        self.eta = np.sqrt(self.eta_sq)
        self.eps1 = np.sqrt(h0 * h0 + k0 * k0)       # e
        self.s1sq = p0 * p0 + q0 * q0                # sigma_1^2 = tan^2(i/2)
        self.s2 = 1.0 + self.s1sq                    # sigma_2
        self.s3 = 1.0 - self.s1sq                    # sigma_3
        self.crit = self.s3 * self.s3 - self.s1sq    # sigma_3^2 - sigma_1^2, zero at the critical inclination
        self.theta_lp = 1.0 + 2.5 * self.s3 * self.s3 / self.crit
        s = self.s1sq                                # Pi = 28 - 150 s + 290 s^2 - 215 s^3 + 60 s^4 - 7 s^5
        self.pi_lp = 28.0 + s * (-150.0 + s * (290.0 + s * (-215.0 + s * (60.0 - 7.0 * s))))
        self.zeta1 = self.q * k + self.p * h         # tan(i/2) e cos(omega)
        self.zeta2 = self.q * h - self.p * k         # tan(i/2) e sin(omega)
        if longitude:
            _, cos_f, sin_f = _kepler_longitude(h, k, self.lam)
            x1, y1, _ = _in_plane_equinoctial(1.0, h, k, cos_f, sin_f)   # (X1, Y1) / a
            e_cos_e = k * cos_f + h * sin_f          # e cos E
            e_sin_e = k * sin_f - h * cos_f          # e sin E = F - lam (Kepler's equation)
            a_over_r = 1.0 / (1.0 - e_cos_e)
            self.cos_l, self.sin_l = x1 * a_over_r, y1 * a_over_r
            self.eps2 = k * self.cos_l + h * self.sin_l      # e cos(nu)   (corrected sign)
            self.eps3 = k * self.sin_l - h * self.cos_l      # e sin(nu)
            # L - lam = (nu - E) + (E - M), nu - E = 2 atan(beta sin E / (1 - beta cos E)), beta = e / (1 + eta):
            # continuous, no wrapping.
            self.l_minus_lam = 2.0 * np.arctan2(e_sin_e, (1.0 + self.eta) - e_cos_e) + e_sin_e


def _check_model(model):
    require(model in MODELS, f'model must be one of {MODELS}, got {model!r}')


def _check_not_critical(aux):
    # (A.1) divides by (s3^2 - s1^2)^2 ~ (1 - 5 cos^2 i)^2: refuse inclinations within ~0.01 deg.
    require(np.abs(aux.crit) > 1e-4, 'x: inclination at the critical inclination (63.43 deg or 116.57 deg): '
            'the first-order long-periodic terms (A.1) are singular there')


def _long_periodic_terms(aux, printed=False):
    """x^(lp) of (A.1) as its 6 components (a's is 0), so that the long-periodic osculating offset is
    -J2 R_e^2 x^(lp). (Factors that depend only on a, e, i are grouped first: see ``_Aux``'s base.)"""
    a, h, k, p, q, eta, eta_sq, s2 = aux.a, aux.h, aux.k, aux.p, aux.q, aux.eta, aux.eta_sq, aux.s2
    z1, z2, crit, big_theta, big_pi = aux.zeta1, aux.zeta2, aux.crit, aux.theta_lp, aux.pi_lp
    crit_sq = crit * crit
    inv_base = 1.0 / (8.0 * a * a * eta_sq * eta_sq * s2 * s2 * crit_sq)   # 1 / (8 a^2 eta^4 s2^2 crit^2)
    z12 = z1 * z2
    theta_term = 2.0 * eta_sq * crit_sq * big_theta                        # 2 eta^2 crit^2 Theta
    crit_power_lam = crit if printed else crit_sq
    lam_lp = (inv_base / (1.0 + eta) * (4.0 * eta_sq * crit_power_lam * big_theta + (1.0 + eta) * big_pi)) * z12
    sign = -1.0 if printed else 1.0
    h_lp = (sign * inv_base) * (theta_term * (q * z2 - p * z1) + big_pi * (k * z12))
    k_lp = -inv_base * (theta_term * (q * z1 + p * z2) + big_pi * (h * z12))
    factor_pq = 0.5 * aux.s3 * s2 * inv_base      # s3 / (16 a^2 eta^4 s2 crit^2)
    half_theta = 0.5 * theta_term / eta_sq        # crit^2 Theta
    p_lp = (sign * factor_pq) * ((5.0 * s2 * s2) * (q * z12) + half_theta * (k * z2 + h * z1))
    q_lp = -factor_pq * ((5.0 * s2 * s2) * (p * z12) - half_theta * (k * z1 - h * z2))
    return 0.0, h_lp, k_lp, p_lp, q_lp, lam_lp


def _short_periodic_terms(aux, printed=False):
    """x^(sp) of (A.2) as its 6 components: the m = 0 short-period terms, offset -J2 R_e^2 x^(sp)."""
    a, h, k, p, q, eta, eta_sq, s2, s3 = aux.a, aux.h, aux.k, aux.p, aux.q, aux.eta, aux.eta_sq, aux.s2, aux.s3
    eps2 = k * aux.cos_l - h * aux.sin_l if printed else aux.eps2
    eps3 = aux.eps3
    s3_sq = s3 * s3
    c_a = s3_sq - 2.0 * aux.s1sq                   # = sigma_2^2 (3 cos^2 i - 1) / 2
    c_l = 3.0 * s3_sq - (2.0 * aux.s1sq if printed else 2.0)
    center = aux.l_minus_lam + eps3                # (L - lam) + e sin(nu): equation of the centre + e sin nu
    inv_d = 1.0 / (2.0 * a * a * eta_sq * eta_sq * s2 * s2)   # 1 / (2 a^2 eta^4 s2^2), the common denominator
    common = c_a * inv_d
    one_eps2 = 1.0 + eps2
    a_sp = (-2.0 * a * common / eta_sq) * (one_eps2 * one_eps2 * one_eps2 - eta_sq * eta)
    bracket = eta_sq + one_eps2 * (2.0 + eps2)
    first = common / (1.0 + eta) / (aux.crit * aux.crit if printed else 1.0)
    lam_sp = -first * (eps3 * bracket) - (3.0 * c_l * inv_d) * center
    rot = (3.0 * (3.0 * s3_sq - 2.0) * inv_d) * center
    const = common * eta_sq / (1.0 + eta)
    h_sp = -const * h - common * (h * one_eps2 + bracket * aux.sin_l) - k * rot
    k_sp = -const * k - common * (k * one_eps2 + bracket * aux.cos_l) + h * rot
    node = (3.0 * s3 * s2 * inv_d) * center
    return a_sp, h_sp, k_sp, q * node, -p * node, lam_sp


def _direction(x, y, norm):
    """cos and sin of atan2(y, x), norm = hypot(x, y), with atan2(0, 0) = 0 (the elements' convention)."""
    defined = norm > 0
    inv = 1.0 / np.where(defined, norm, 1.0)
    return np.where(defined, x * inv, 1.0), y * inv


def _m2_classical_deltas(aux, j2_re2):
    """m = 2 short-period offsets in classical form: da, de, di, dOmega, dlam, e*dM (Brouwer / S&J App. F).

    Also returns cos and sin of the longitude of perigee and of the node and tan(i/2). The angles
    2 omega + j nu come from cos and sin of L, varpi and Omega by angle addition (no trigonometric calls).
    """
    a, e, eta, eta_sq = aux.a, aux.eps1, aux.eta, aux.eta_sq
    tan_half = np.sqrt(aux.s1sq)
    cos_i = aux.s3 / aux.s2
    sin_i = 2.0 * tan_half / aux.s2
    sin2 = sin_i * sin_i
    cos_w, sin_w = _direction(aux.k, aux.h, e)          # varpi = omega + Omega
    cos_o, sin_o = _direction(aux.q, aux.p, tan_half)   # Omega
    cf = aux.cos_l * cos_w + aux.sin_l * sin_w          # nu = L - varpi
    sf = aux.sin_l * cos_w - aux.cos_l * sin_w
    ca = cos_w * cos_o + sin_w * sin_o                  # omega = varpi - Omega
    sa = sin_w * cos_o - cos_w * sin_o
    cj, sj = ca * ca - sa * sa, 2.0 * sa * ca           # 2 omega
    c1, s1 = cj * cf - sj * sf, sj * cf + cj * sf       # 2 omega + nu
    c2, s2_ = c1 * cf - s1 * sf, s1 * cf + c1 * sf      # 2 omega + 2 nu
    c3, s3 = c2 * cf - s2_ * sf, s2_ * cf + c2 * sf     # 2 omega + 3 nu
    gamma2 = 0.5 * j2_re2 / (a * a)                     # J2/2 (R_e/a)^2
    eta4 = eta_sq * eta_sq
    gamma2p = gamma2 / eta4
    a_r = (1.0 + aux.eps2) * (1.0 / eta_sq)             # a / r
    d_a = (3.0 * a * gamma2 * sin2) * (a_r * a_r * a_r * c2)
    d_e = ((1.5 * gamma2 * sin2 / eta4) * ((e + cf * (3.0 + cf * (3.0 * e + (e * e) * cf))) * c2)
           - (0.5 * eta_sq * gamma2p * sin2) * (3.0 * c1 + c3))
    d_i = (0.5 * gamma2p * cos_i * sin_i) * (3.0 * c2 + (3.0 * e) * c1 + e * c3)
    big_s = 3.0 * s2_ + (3.0 * e) * s1 + e * s3
    d_raan = (0.5 * gamma2p * cos_i) * big_s
    ar_eta_sq = (a_r * a_r) * eta_sq                    # (a_r eta)^2
    e_dm = (-0.75 * gamma2p * eta_sq * eta * sin2) * ((1.0 - ar_eta_sq - a_r) * s1 + (ar_eta_sq + a_r + 1.0 / 3.0) * s3)
    d_lam = ((0.25 * gamma2p * (3.0 - 5.0 * cos_i * cos_i) + 0.5 * gamma2p * cos_i) * big_s
             - (e / (eta * (1.0 + eta))) * e_dm)    # the last term is the fix to (F.11)
    return d_a, d_e, d_i, d_raan, d_lam, e_dm, (cos_w, sin_w), (cos_o, sin_o), tan_half


def _classical_to_equinoctial_offsets(d_a, d_e, d_i, d_raan, d_lam, e_dm, e, lon_peri, raan, tan_half):
    """First-order map of classical offsets to (da, dh, dk, dp, dq, dlam); e*d(varpi) = e*dlam - e*dM.

    lon_peri, raan: (cos, sin) of the longitude of perigee and of the node."""
    e_dvarpi = e * d_lam - e_dm
    cw, sw = lon_peri
    co, so = raan
    d_tan = (0.5 * (1.0 + tan_half * tan_half)) * d_i
    t_raan = tan_half * d_raan
    return (d_a, d_e * sw + e_dvarpi * cw, d_e * cw - e_dvarpi * sw, d_tan * so + co * t_raan, d_tan * co - so * t_raan,
            d_lam)


def _stack(components, x):
    """The 6 components (arrays or scalars) as one (..., 6) array shaped like x."""
    out = np.empty(x.shape)
    for i, component in enumerate(components):
        out[..., i] = component
    return out


def long_periodic_delta(x, constants: EarthConstants = STANDARD, printed: bool = False):
    """Long-periodic osculating offset -J2 R_e^2 x^(lp) of (A.1) at mean elements x (..., 6)."""
    x = check_equinoctial(x)
    aux = _Aux(x, longitude=False)
    _check_not_critical(aux)
    return -constants.j2 * constants.r_e ** 2 * _stack(_long_periodic_terms(aux, printed), x)


def short_periodic_delta(x, constants: EarthConstants = STANDARD, printed: bool = False):
    """m = 0 short-periodic offset -J2 R_e^2 x^(sp) of (A.2) at mean elements x (..., 6)."""
    x = check_equinoctial(x)
    return -constants.j2 * constants.r_e ** 2 * _stack(_short_periodic_terms(_Aux(x), printed), x)


def short_periodic_m2_delta(x, constants: EarthConstants = STANDARD):
    """m = 2 short-periodic offset (terms in 2 omega + j nu) at mean elements x (..., 6)."""
    x = check_equinoctial(x)
    return _stack(_m2_delta(_Aux(x), constants), x)


def _m2_delta(aux, constants):
    *deltas, lon_peri, raan, tan_half = _m2_classical_deltas(aux, constants.j2 * constants.r_e ** 2)
    return _classical_to_equinoctial_offsets(*deltas, aux.eps1, lon_peri, raan, tan_half)


def periodic_delta(x, constants: EarthConstants = STANDARD, model: str = 'first_order', printed: bool = False):
    """Osculating minus mean elements (..., 6) at mean elements x for a map ``model`` (see module doc)."""
    _check_model(model)
    return _periodic_delta(check_equinoctial(x), constants, model, printed)


def _periodic_delta(x, constants, model, printed=False):
    """``periodic_delta`` of valid mean elements x (no input checks; the critical inclination is refused)."""
    return _stack(_delta_components(x, constants, model, printed), x)


def _delta_components(x, constants, model, printed=False, base=None):
    """The 6 components of osculating minus mean elements at valid mean elements x (..., 6) (base: see ``_Aux``)."""
    if model == 'secular':
        return (0.0,) * 6
    aux = _Aux(x, longitude=model != 'long_periodic', base=base)
    _check_not_critical(aux)
    terms = _long_periodic_terms(aux, printed)
    if model != 'long_periodic':
        terms = [lp + sp for lp, sp in zip(terms, _short_periodic_terms(aux, printed))]
    scale = -constants.j2 * constants.r_e ** 2
    if model != 'first_order':
        return [scale * term for term in terms]
    return [scale * term + m2 for term, m2 in zip(terms, _m2_delta(aux, constants))]


def mean_to_osculating(x, constants: EarthConstants = STANDARD, model: str = 'first_order', printed: bool = False):
    """Osculating equinoctial elements from mean ones, eq. (13) (+ m = 2 terms for 'first_order')."""
    _check_model(model)
    x = check_equinoctial(x)
    return _stack(_osculating_components(x, constants, model, printed), x)


def _osculating_components(x, constants, model, printed=False, base=None):
    """The 6 components of ``mean_to_osculating`` of valid mean elements x (lam wrapped to [0, 2 pi))."""
    osc = [x[..., i] + d for i, d in enumerate(_delta_components(x, constants, model, printed, base))]
    osc[5] = wrap_to_2pi(osc[5])
    return osc


def osculating_to_mean(x_osc, constants: EarthConstants = STANDARD, model: str = 'first_order',
                       printed: bool = False, tol: float = 1e-13, max_iter: int = 20, return_iterations: bool = False):
    """Mean elements whose ``mean_to_osculating`` image is x_osc (..., 6): fixed point x <- x_osc - delta(x).

    Converges in 3-5 iterations (the map's Jacobian is I + O(J2)); stops when every element moves
    by less than ``tol`` (relative for a, absolute otherwise). Raises RuntimeError if not converged.
    """
    _check_model(model)
    x_osc = check_equinoctial(x_osc, 'x_osc')
    x = x_osc.copy()
    for iteration in range(1, max_iter + 1):
        new = x_osc - _periodic_delta(check_equinoctial(x), constants, model, printed)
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


def _mean_to_cartesian(x_mean, constants, model, base=None):
    """``mean_to_cartesian`` of valid mean elements whose osculating image is elliptic (no input checks;
    base: see ``_Aux``)."""
    return _equinoctial_to_cartesian(_osculating_components(x_mean, constants, model, base=base), constants.mu)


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
