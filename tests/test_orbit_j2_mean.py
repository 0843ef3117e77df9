"""Mean secular J2 dynamics (orbit.j2_mean, paper eqs. 10-12) against the classical closed-form rates."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gnc_core.orbit import elements as el
from gnc_core.orbit import j2_mean
from gnc_core.orbit.constants import PAPER, STANDARD

from _orbit_cases import CASES, SERVICER, angle_diff, classical

T_PAPER = 7266.4  # [s] the paper's t_N, the span the errata measured over


def closed_form_rates(coe, constants):
    """Classical first-order J2 secular rates (Vallado eqs. 9-41/42, Schaub & Junkins 14.?), written out here.

    Omega_dot = -3/2 n J2 (R/p)^2 cos i, omega_dot = 3/4 n J2 (R/p)^2 (5 cos^2 i - 1),
    M_dot = n + 3/4 n J2 (R/p)^2 sqrt(1 - e^2) (3 cos^2 i - 1).
    """
    a, e, inc = coe[..., 0], coe[..., 1], coe[..., 2]
    n = np.sqrt(constants.mu / a ** 3)
    factor = n * constants.j2 * (constants.r_e / (a * (1 - e * e))) ** 2
    c = np.cos(inc)
    raan_dot = -1.5 * factor * c
    argp_dot = 0.75 * factor * (5 * c * c - 1)
    m_dot = n + 0.75 * factor * np.sqrt(1 - e * e) * (3 * c * c - 1)
    return raan_dot, argp_dot, m_dot


@pytest.mark.parametrize('constants', [STANDARD, PAPER], ids=['standard', 'paper'])
@pytest.mark.parametrize('name', list(CASES))
def test_mean_rates_equal_the_classical_closed_form(name, constants):
    coe = classical(CASES[name])
    x = el.classical_to_equinoctial(coe)
    raan_dot, argp_dot, m_dot = closed_form_rates(coe, constants)
    _, h, k, p, q, _ = x
    expected = np.array([0.0, k * (argp_dot + raan_dot), -h * (argp_dot + raan_dot), q * raan_dot, -p * raan_dot,
                         m_dot + argp_dot + raan_dot])
    rates = j2_mean.mean_element_rates(x, constants)
    # Round-off: the rates are ~1e-6 rad/s (n ~ 1e-3) built from ~10 operations: relative 1e-13.
    scale = np.array([1.0, 1e-6, 1e-6, 1e-6, 1e-6, 1e-3]) * 1e-12
    assert np.all(np.abs(rates - expected) <= scale + 1e-13 * np.abs(expected)), rates - expected


def test_without_j2_only_the_mean_longitude_moves_at_the_kepler_rate():
    x = el.classical_to_equinoctial(classical(SERVICER))
    rates = j2_mean.mean_element_rates(x, STANDARD.with_j2_scaled(0.0))
    assert np.array_equal(rates[:5], np.zeros(5))
    assert rates[5] == pytest.approx(np.sqrt(STANDARD.mu / SERVICER['a'] ** 3), rel=1e-15)


def test_closed_form_propagation_matches_numerical_integration_of_11():
    # Truth: DOP853 integration of the rate function (11) itself at rtol 1e-12 over the paper's span.
    x0 = np.stack([el.classical_to_equinoctial(classical(c)) for c in CASES.values()])
    sol = solve_ivp(lambda _t, y: j2_mean.mean_element_rates(y.reshape(-1, 6)).ravel(), (0, T_PAPER), x0.ravel(),
                    method='DOP853', rtol=1e-12, atol=1e-14)
    numeric = sol.y[:, -1].reshape(-1, 6)
    exact = j2_mean.propagate_mean(x0, T_PAPER)
    assert np.allclose(exact[:, :5], numeric[:, :5], rtol=0, atol=1e-11)
    # lam grows by ~7 rad: rtol 1e-12 of that.
    assert np.max(np.abs(angle_diff(exact[:, 5], numeric[:, 5]))) < 1e-10


def test_propagation_broadcasts_over_times_and_batches():
    x0 = el.classical_to_equinoctial(classical(SERVICER))
    times = np.linspace(0, T_PAPER, 7)
    batch = j2_mean.propagate_mean(np.broadcast_to(x0, (7, 6)), times)
    single = np.stack([j2_mean.propagate_mean(x0, t) for t in times])
    assert np.array_equal(batch, single)
    assert np.allclose(batch[0], x0)


def test_paper_euler_discretisation_is_harmless_but_printed_b1_is_not():
    x0 = el.classical_to_equinoctial(classical(SERVICER))
    exact = el.equinoctial_to_cartesian(j2_mean.propagate_mean(x0, T_PAPER), STANDARD.mu)[:3]
    # Euler on (11) with 1 s steps (10x the paper's 0.1 s, to keep the test fast). (11) only turns
    # (h, k) and (p, q) at w ~ 1e-6 rad/s and lam is linear, so Euler's only error is the growth of
    # the turning amplitudes, ~ w^2 * step * t / 2 ~ 4e-9 relative: ~3 mm at 1 s, linear in the
    # step (measured 2.7, 5.4, 10.8 mm at 1, 2, 4 s), so ~0.3 mm at the paper's 0.1 s. Allow 1 cm.
    euler = j2_mean.integrate_mean_euler(x0, T_PAPER, 1.0)
    assert np.linalg.norm(el.equinoctial_to_cartesian(euler, STANDARD.mu)[:3] - exact) < 1e-2
    # (B.1) as printed (wrong-sign J2 term in lam, spurious q in p, q): the errata measured about
    # 300 km after 7266 s on this orbit; anything above 100 km shows the typos are not harmless.
    printed = j2_mean.integrate_mean_euler(x0, T_PAPER, 1.0, drift=j2_mean.b1_printed_drift)
    miss = np.linalg.norm(el.equinoctial_to_cartesian(printed, STANDARD.mu)[:3] - exact)
    assert 200e3 < miss < 400e3, miss


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='semi-major axis'):
        j2_mean.mean_element_rates([0.0, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match='dt'):
        j2_mean.propagate_mean([7e6, 0, 0, 0, 0, 0], np.nan)
    with pytest.raises(ValueError, match='step'):
        j2_mean.integrate_mean_euler([7e6, 0, 0, 0, 0, 0], 10.0, 0.0)
