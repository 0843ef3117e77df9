"""First-order J2 periodic terms and the mean <-> osculating map (orbit.periodic) against Cowell truth.

Truth: a Cowell integration (scipy DOP853, rtol 1e-12) started from the map's osculating state;
the model is the exact mean propagation of (11) mapped back to osculating elements. Over one
orbit the error of a map correct to first order is O(J2^2) (second-order periodic terms and the
second-order secular drift the mean rates lack), so scaling J2 by 0.1 divides it by ~100; a map
with an O(J2) mistake (missing or wrong terms) only by ~10.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gnc_core.orbit import elements as el
from gnc_core.orbit import gauss, j2_mean, periodic
from gnc_core.orbit.constants import STANDARD

from _orbit_cases import CASES, DEG, SERVICER, angle_diff, classical

T_PAPER = 7266.4
SCALES = (1.0, 0.1, 0.01)


def cowell_truth(rv0, times, constants):
    """Point mass + J2 (textbook form, written out here) by scipy DOP853 at rtol 1e-12."""
    mu, re, j2 = constants.mu, constants.r_e, constants.j2

    def rhs(_t, y):
        r = np.linalg.norm(y[:3])
        c = 1.5 * j2 * mu * re ** 2 / r ** 4
        z2 = 5 * y[2] ** 2 / r ** 2
        acc = -mu * y[:3] / r ** 3 + c * y[:3] / r * np.array([z2 - 1, z2 - 1, z2 - 3])
        return np.concatenate([y[3:], acc])

    sol = solve_ivp(rhs, (times[0], times[-1]), rv0, method='DOP853', t_eval=times, rtol=1e-12, atol=1e-9)
    return sol.y.T


def map_error(case, scale, model='first_order', printed=False, span=None, n_samples=41):
    """Largest position error [m] over ``span`` (one orbit by default) of mean propagation + ``model`` map."""
    constants = STANDARD.with_j2_scaled(scale)
    x_mean = el.classical_to_equinoctial(classical(case))
    span = 2 * np.pi * np.sqrt(case['a'] ** 3 / constants.mu) if span is None else span
    times = np.linspace(0.0, span, n_samples)
    rv0 = el.equinoctial_to_cartesian(periodic.mean_to_osculating(x_mean, constants, model, printed), constants.mu)
    truth = cowell_truth(rv0, times, constants)
    x_model = periodic.mean_to_osculating(j2_mean.propagate_mean(x_mean, times, constants), constants, model, printed)
    return np.linalg.norm(el.equinoctial_to_cartesian(x_model, constants.mu)[:, :3] - truth[:, :3], axis=-1).max()


# --- J2 scaling: what is first order and what is not -------------------------------------------------

@pytest.mark.parametrize('name', ['servicer', 'target', 'inc65', 'inc98'])
def test_full_first_order_map_error_falls_100x_per_decade_of_j2(name):
    errors = [map_error(CASES[name], s) for s in SCALES]
    # Measured ratios 99.6-100.5 per decade; 60 still separates O(J2^2) from an O(J2) error (10).
    assert errors[0] / errors[1] > 60 and errors[1] / errors[2] > 60, errors
    # At full J2 the residual is the second-order drift: ~0.5 km near the equator (servicer,
    # target), tens of metres at 65 and 98 deg (errata: 0.4-0.65 km and tens of metres).
    assert errors[0] < (700.0 if CASES[name]['i'] < 10 * DEG else 60.0), errors


@pytest.mark.parametrize('name', ['servicer', 'inc65', 'inc98'])
def test_appendix_a_alone_and_mean_only_are_wrong_at_first_order(name):
    # Without the m = 2 terms (the paper's plant) or without any periodic term, the error is O(J2):
    # it falls only ~10x per decade (measured 2.7-10 for appendix_a, 10.0 for secular).
    for model in ('appendix_a', 'secular'):
        errors = [map_error(CASES[name], s, model) for s in SCALES]
        assert errors[1] / errors[2] < 15, (model, errors)
    # And mean-only is off by kilometres over one orbit, far more than the full map.
    assert map_error(CASES[name], 1.0, 'secular') > 20 * map_error(CASES[name], 1.0)


def test_paper_example_figures_over_the_paper_span():
    # The figures the errata quotes, recomputed over t_N = 7266.4 s: full first-order map about
    # 0.4-0.65 km, the paper's process model (25) (mean + long-periodic) about 9-10 km.
    assert 300.0 < map_error(SERVICER, 1.0, span=T_PAPER) < 700.0
    constants = STANDARD
    x_mean = el.classical_to_equinoctial(classical(SERVICER))
    times = np.linspace(0.0, T_PAPER, 121)
    truth = cowell_truth(el.equinoctial_to_cartesian(periodic.mean_to_osculating(x_mean), constants.mu), times, constants)
    process = periodic.mean_to_osculating(j2_mean.propagate_mean(x_mean, times), model='long_periodic')
    miss = np.linalg.norm(el.equinoctial_to_cartesian(process, constants.mu)[:, :3] - truth[:, :3], axis=-1)
    assert 8e3 < miss.max() < 11e3, miss.max()


def test_printed_appendix_a_costs_kilometres_and_is_not_first_order():
    # (A.1)/(A.2) as printed (the eps2 sign above all): ~9 km over one orbit on the servicer,
    # against ~0.16 km for the corrected Appendix A; and its error falls only ~10x per decade.
    printed = [map_error(SERVICER, s, 'appendix_a', printed=True) for s in SCALES]
    assert printed[0] > 5e3 and printed[0] > 20 * map_error(SERVICER, 1.0, 'appendix_a')
    assert printed[1] / printed[2] < 15


# --- the corrected Appendix A equals Brouwer's theory ------------------------------------------------

def schaub_junkins_offsets(coe, constants, with_f11_fix=True):
    """Brouwer's first-order offsets in Schaub & Junkins App. F form, by part: {'lp', 'sp0', 'sp2'}.

    Each part is (da, de, di, dOmega, d(M + omega + Omega), e dM). Transcribed here independently
    of the library. ``with_f11_fix`` adds the term -e/(eta(1+eta)) (e dM)_sp that (F.11) lacks
    (errata) to the short-period parts.
    """
    a, e, inc, raan, argp, m = coe
    gamma2 = constants.j2 / 2 * (constants.r_e / a) ** 2
    eta = np.sqrt(1 - e * e)
    g2p = gamma2 / eta ** 4
    c = np.cos(inc)
    f = el.true_from_mean_anomaly(m, e)
    a_r = (1 + e * np.cos(f)) / eta ** 2
    center = angle_diff(f, m) + e * np.sin(f)
    k_lp = 1 - 11 * c ** 2 - 40 * c ** 4 / (1 - 5 * c ** 2)
    node_lp = 11 + 80 * c ** 2 / (1 - 5 * c ** 2) + 200 * c ** 4 / (1 - 5 * c ** 2) ** 2
    de_lp = g2p / 8 * e * eta ** 2 * k_lp * np.cos(2 * argp)
    lp = (0.0, de_lp, -e * de_lp / (eta ** 2 * np.tan(inc)), -g2p / 8 * e ** 2 * c * node_lp * np.sin(2 * argp),
          (g2p / 8 * eta ** 3 * k_lp - g2p / 16 * (2 + e ** 2 - 11 * (2 + 3 * e ** 2) * c ** 2
                                                  - 40 * (2 + 5 * e ** 2) * c ** 4 / (1 - 5 * c ** 2)
                                                  - 400 * e ** 2 * c ** 6 / (1 - 5 * c ** 2) ** 2)
           - g2p / 8 * e ** 2 * c * node_lp) * np.sin(2 * argp),
          g2p / 8 * e * eta ** 3 * k_lp * np.sin(2 * argp))
    cos_sum = 3 * np.cos(2 * argp + 2 * f) + 3 * e * np.cos(2 * argp + f) + e * np.cos(2 * argp + 3 * f)
    sin_sum = 3 * np.sin(2 * argp + 2 * f) + 3 * e * np.sin(2 * argp + f) + e * np.sin(2 * argp + 3 * f)
    cubic = 3 * np.cos(f) + 3 * e * np.cos(f) ** 2 + e ** 2 * np.cos(f) ** 3
    sp0_edm = -g2p / 4 * eta ** 3 * 2 * (3 * c ** 2 - 1) * ((a_r * eta) ** 2 + a_r + 1) * np.sin(f)
    sp0 = [a * gamma2 * (3 * c ** 2 - 1) * (a_r ** 3 - eta ** -3),
           eta ** 2 / 2 * gamma2 * (3 * c ** 2 - 1) / eta ** 6 * (e * eta + e / (1 + eta) + cubic),
           0.0, -g2p / 2 * c * 6 * center,
           g2p / 4 * (-6 * (1 - 5 * c ** 2) * center) - g2p / 2 * c * 6 * center, sp0_edm]
    sp2_edm = -g2p / 4 * eta ** 3 * 3 * (1 - c ** 2) * ((-(a_r * eta) ** 2 - a_r + 1) * np.sin(2 * argp + f)
                                                       + ((a_r * eta) ** 2 + a_r + 1 / 3) * np.sin(2 * argp + 3 * f))
    sp2 = [3 * a * gamma2 * (1 - c ** 2) * a_r ** 3 * np.cos(2 * argp + 2 * f),
           eta ** 2 / 2 * (3 * gamma2 * (1 - c ** 2) / eta ** 6 * (e + cubic) * np.cos(2 * argp + 2 * f)
                           - g2p * (1 - c ** 2) * (3 * np.cos(2 * argp + f) + np.cos(2 * argp + 3 * f))),
           g2p / 2 * c * np.sqrt(1 - c ** 2) * cos_sum, g2p / 2 * c * sin_sum,
           g2p / 4 * (3 - 5 * c ** 2) * sin_sum + g2p / 2 * c * sin_sum, sp2_edm]
    if with_f11_fix:
        sp0[4] -= e / (eta * (1 + eta)) * sp0_edm
        sp2[4] -= e / (eta * (1 + eta)) * sp2_edm
    return {'lp': tuple(lp), 'sp0': tuple(sp0), 'sp2': tuple(sp2)}


def offsets_in_equinoctial(coe, parts):
    """Equinoctial offset from classical ones: the chain rule of eqs. (1)-(2), first order.

    dh = de sin(varpi) + e d(varpi) cos(varpi), dk = de cos(varpi) - e d(varpi) sin(varpi) with
    e d(varpi) = e d(lam) - e dM; dp = di / (2 cos^2(i/2)) sin(Omega) + tan(i/2) cos(Omega) dOmega, ...
    """
    da, de, di, draan, dlam, edm = (sum(p[j] for p in parts) for j in range(6))
    a, e, inc, raan, argp, m = coe
    varpi = raan + argp
    e_dvarpi = e * dlam - edm
    dtan = di / (2 * np.cos(inc / 2) ** 2)
    t = np.tan(inc / 2)
    return np.array([da, de * np.sin(varpi) + e_dvarpi * np.cos(varpi), de * np.cos(varpi) - e_dvarpi * np.sin(varpi),
                     dtan * np.sin(raan) + t * np.cos(raan) * draan, dtan * np.cos(raan) - t * np.sin(raan) * draan, dlam])


@pytest.mark.parametrize('name', ['servicer', 'inc65', 'inc98'])
@pytest.mark.parametrize('part, function', [('lp', periodic.long_periodic_delta), ('sp0', periodic.short_periodic_delta),
                                            ('sp2', periodic.short_periodic_m2_delta)])
def test_each_part_equals_the_classical_brouwer_terms(name, part, function):
    # Both sides are first-order offsets built from the same mean elements, so they agree to
    # round-off (~1e-13 of the offsets); a mis-transcribed term changes them by >= 1e-3 of their size.
    constants = STANDARD
    coe = classical(CASES[name])
    expected = offsets_in_equinoctial(coe, [schaub_junkins_offsets(coe, constants)[part]])
    got = function(el.classical_to_equinoctial(coe), constants)
    scale = np.abs(np.concatenate([expected[:1] / coe[0], expected[1:]])).max()
    diff = np.concatenate([(got[:1] - expected[:1]) / coe[0], got[1:] - expected[1:]])
    assert np.abs(diff).max() < 1e-9 * scale, (part, diff / scale)


def test_schaub_junkins_f11_as_transcribed_is_not_first_order():
    # Errata claim: without -e/(eta(1+eta)) (e dM)_sp, (F.11) makes an O(J2) error (~1 km in lam at
    # e ~ 0.05-0.2). Build the whole map from the transcription above, with and without the term,
    # and run the J2-scaling test on the servicer with e = 0.2 (where the term is largest).
    case = dict(SERVICER, e=0.2)

    def error(scale, fix):
        constants = STANDARD.with_j2_scaled(scale)
        period = 2 * np.pi * np.sqrt(case['a'] ** 3 / constants.mu)
        times = np.linspace(0, period, 21)
        x_mean = j2_mean.propagate_mean(el.classical_to_equinoctial(classical(case)), times, constants)
        coe_t = el.equinoctial_to_classical(x_mean)
        rv = np.stack([el.equinoctial_to_cartesian(
            el.classical_to_equinoctial(c) + offsets_in_equinoctial(c, schaub_junkins_offsets(c, constants, fix).values()),
            constants.mu) for c in coe_t])
        truth = cowell_truth(rv[0], times, constants)
        return np.linalg.norm(rv[:, :3] - truth[:, :3], axis=-1).max()

    with_fix = [error(s, True) for s in (0.1, 0.01)]
    without = [error(s, False) for s in (0.1, 0.01)]
    assert with_fix[0] / with_fix[1] > 60 and without[0] / without[1] < 15, (with_fix, without)


# --- the inverse map -------------------------------------------------------------------------------

@pytest.mark.parametrize('model', ['first_order', 'appendix_a', 'long_periodic'])
def test_osculating_to_mean_inverts_the_map(model):
    rng = np.random.default_rng(3)
    n = 200
    coe = np.stack([rng.uniform(6.7e6, 8e6, n), rng.uniform(0, 0.2, n), rng.uniform(0, 60 * DEG, n),
                    rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n)], -1)
    x_mean = el.classical_to_equinoctial(coe)
    x_osc = periodic.mean_to_osculating(x_mean, model=model)
    back, iterations = periodic.osculating_to_mean(x_osc, model=model, return_iterations=True)
    # Fixed point of x <- x_osc - delta(x): contraction ~J2 per iteration, stopped at 1e-13.
    assert iterations <= 6
    assert np.allclose(back[:, 0], x_mean[:, 0], rtol=1e-12)
    assert np.allclose(back[:, 1:5], x_mean[:, 1:5], atol=1e-12)
    assert np.max(np.abs(angle_diff(back[:, 5], x_mean[:, 5]))) < 1e-11
    # And it is a real inverse: x_osc - delta(x_osc) alone is off at O(J2^2) (~1e-7 in h, k, lam),
    # 1000x more than the iterated inverse.
    crude = x_osc - periodic.periodic_delta(x_osc, model=model)
    crude_error = np.abs(angle_diff(crude[:, 1:], x_mean[:, 1:])).max()
    assert crude_error > 1e3 * np.abs(angle_diff(back[:, 1:], x_mean[:, 1:])).max()


def test_cartesian_helpers_round_trip():
    x_mean = el.classical_to_equinoctial(np.stack([classical(c) for c in CASES.values()]))
    rv = periodic.mean_to_cartesian(x_mean)
    assert np.allclose(rv, el.equinoctial_to_cartesian(periodic.mean_to_osculating(x_mean), STANDARD.mu), rtol=0, atol=1e-9)
    back = periodic.cartesian_to_mean(rv)
    assert np.allclose(back[:, :5], x_mean[:, :5], rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(angle_diff(back[:, 5], x_mean[:, 5]))) < 1e-11


@pytest.mark.parametrize('name', ['servicer', 'target'])
def test_gauss_matrix_on_mean_elements_misses_the_mean_semi_major_axis_jump(name):
    # Errata: B(x_mean) dv, as (21) approximates, gets the mean a jump wrong by ~0.13 %. Truth here is
    # the physical route (impulse on the osculating state, then the Cowell-validated inverse map),
    # differentiated by central differences with 0.1 m/s (its own error ~1e-6 relative).
    constants = STANDARD
    period = 2 * np.pi * np.sqrt(CASES[name]['a'] ** 3 / constants.mu)
    x_mean = j2_mean.propagate_mean(el.classical_to_equinoctial(classical(CASES[name])), np.linspace(0, period, 7)[:-1])
    frame = gauss.rtn_to_eci_matrix(periodic.mean_to_cartesian(x_mean))
    dv = 0.1 * frame[..., 1]  # transverse impulse
    da_remapped = (periodic.apply_impulse_to_mean(x_mean, dv)[:, 0] - periodic.apply_impulse_to_mean(x_mean, -dv)[:, 0]) / 2
    da_gauss_on_mean = 0.1 * gauss.gauss_matrix(x_mean, constants.mu)[:, 0, 1]
    relative = da_gauss_on_mean / da_remapped - 1
    assert np.all((np.abs(relative) > 5e-4) & (np.abs(relative) < 3e-3)), relative  # measured 0.12-0.15 %


def test_map_is_regular_on_circular_and_equatorial_orbits():
    # e = 0 and i = 0 are ordinary points of the equinoctial theory: the offset is finite there and
    # changes linearly with a small step away from it in h, k, p or q (a 100x smaller step gives a
    # ~100x smaller change; a jump or a 1/e, 1/i singularity would not shrink).
    base = el.classical_to_equinoctial(classical(dict(a=7e6, e=0.0, i=0.0, raan=0.0, argp=0.0, nu=1.0)))
    at_base = periodic.periodic_delta(base)
    assert np.all(np.isfinite(at_base))
    scale = np.array([1 / 7e6, 1, 1, 1, 1, 1])
    for direction in np.eye(6)[1:5]:
        big, small = (np.abs(periodic.periodic_delta(base + eps * direction) - at_base) * scale for eps in (1e-7, 1e-9))
        assert small.max() < big.max() / 50 + 1e-16, (direction, big, small)


def test_bad_input_is_refused():
    x = el.classical_to_equinoctial(classical(SERVICER))
    with pytest.raises(ValueError, match='model'):
        periodic.mean_to_osculating(x, model='brouwer2')
    critical = el.classical_to_equinoctial(classical(dict(SERVICER, i=np.arccos(np.sqrt(0.2)))))
    with pytest.raises(ValueError, match='critical inclination'):
        periodic.mean_to_osculating(critical)
    with pytest.raises(ValueError, match='NaN'):
        periodic.osculating_to_mean(np.full(6, np.nan))
