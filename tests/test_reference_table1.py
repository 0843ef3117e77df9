"""Table 1 of the NMPC paper recomputed with eqs. (14)-(20) (guidance.smooth, guidance.table1) against
independent truth: the polar equation of a conic, vis-viva, and DOP853 two-body integration.

Every claim of the errata's "Section 3 and Table 1" is checked here. Paper constants (mu = 398601.2).
"""

from __future__ import annotations

import numpy as np
import pytest

from gnc_core.guidance import smooth, table1
from gnc_core.guidance.reference import ReferenceRefused, SmoothReference
from gnc_core.orbit import elements as el
from gnc_core.orbit.constants import PAPER

from _reference_truth import (DEG, MU_PAPER, integrate, planar_state, polar_flight_path_angle, polar_radius,
                              vis_viva)

KM = 1e3
A = np.array([7000.0, 6640.0, 6410.0, 7930.0, 6390.0, 7500.0]) * KM     # Table 1, typed in again here
E = np.array([0.05, 0.06, 0.026, 0.174, 0.173, 0.0])
W = np.array([10.0, -46.47, -37.41, 108.13, -175.8, 60.0]) * DEG
THETA_S0 = 270.0 * DEG
R_EQ = 6378.137e3


@pytest.fixture(scope='module')
def rep():
    return table1.reproduction()


def grid_near_tangent_point(i, samples=720001):
    """theta where the flight-path angles of orbits i, i+1 are equal with the smaller radius gap (grid + bisection)."""
    theta = np.linspace(0, 2 * np.pi, samples)
    diff = polar_flight_path_angle(E[i], W[i], theta) - polar_flight_path_angle(E[i + 1], W[i + 1], theta)
    best = None
    for j in np.nonzero(np.sign(diff[:-1]) != np.sign(diff[1:]))[0]:
        lo, hi = theta[j], theta[j + 1]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            d_mid = polar_flight_path_angle(E[i], W[i], mid) - polar_flight_path_angle(E[i + 1], W[i + 1], mid)
            d_lo = polar_flight_path_angle(E[i], W[i], lo) - polar_flight_path_angle(E[i + 1], W[i + 1], lo)
            lo, hi = (mid, hi) if np.sign(d_mid) == np.sign(d_lo) else (lo, mid)
        gap = abs(polar_radius(A[i], E[i], W[i], lo) - polar_radius(A[i + 1], E[i + 1], W[i + 1], lo))
        if best is None or gap < best[1]:
            best = (lo, gap)
    return best


def test_near_tangent_points_and_gaps_match_the_polar_equation_and_the_errata(rep):
    for i in range(5):
        theta, gap = grid_near_tangent_point(i)
        # bisection to ~1e-15 rad; the closed form of (14) agrees to round-off: 1e-9 rad, 1 mm
        assert rep['theta'][i] == pytest.approx(theta, abs=1e-9)
        assert rep['radius_gap'][i] == pytest.approx(gap, abs=1e-3)
    # errata: theta ~ 275.91, 53.68, 246.82, 311.48, 355.80 deg (printed to 0.01 deg -> 0.005 deg)
    np.testing.assert_allclose(rep['theta'] / DEG, [275.91, 53.68, 246.82, 311.48, 355.80], atol=0.005)
    # errata: gaps of 0.2 to 6.6 km (printed to 0.1 km)
    assert rep['radius_gap'].min() == pytest.approx(0.2e3, abs=0.05e3)
    assert rep['radius_gap'].max() == pytest.approx(6.6e3, abs=0.05e3)


def test_the_gaps_vanish_within_two_rounding_half_widths(rep):
    adjusted, thetas = rep['adjusted'], rep['adjusted_theta']
    half = np.array([[5e3, 0.005, 0.005 * DEG], [5e3, 0.0005, 0.005 * DEG], [5e3, 0.0005, 0.005 * DEG],
                     [5e3, 0.0005, 0.05 * DEG]])   # printed digits of orbits 2-5 (a in tens of km)
    shift = np.stack([adjusted.a[1:5] - A[1:5], adjusted.e[1:5] - E[1:5], adjusted.omega[1:5] - W[1:5]], -1)
    assert np.all(np.abs(shift) <= 2.0 * half)
    assert np.array_equal(adjusted.a[[0, 5]], A[[0, 5]]) and np.array_equal(adjusted.e[[0, 5]], E[[0, 5]])
    for i in range(5):
        r_i = polar_radius(adjusted.a[i], adjusted.e[i], adjusted.omega[i], thetas[i])
        r_j = polar_radius(adjusted.a[i + 1], adjusted.e[i + 1], adjusted.omega[i + 1], thetas[i])
        g_i = polar_flight_path_angle(adjusted.e[i], adjusted.omega[i], thetas[i])
        g_j = polar_flight_path_angle(adjusted.e[i + 1], adjusted.omega[i + 1], thetas[i])
        # exact tangency: SLSQP constraint tolerance ~1e-9 in km -> sub-metre, angles to 1e-9 rad
        assert abs(r_i - r_j) < 1.0
        assert abs(g_i - g_j) < 1e-8


def coast_time_by_integration(mu, i, theta_from, theta_to):
    """Time [s] to fly orbit i from theta_from to theta_to, by DOP853 with a polar-angle event."""
    y0 = planar_state(mu, A[i], E[i], W[i], theta_from)

    def reached(_t, y):
        return np.sin(np.arctan2(y[1], y[0]) - theta_to)
    reached.direction = 1.0
    sol = integrate(mu, y0, (1e-3, 20000.0), events=reached)
    return sol.t_events[0][0]


def test_correct_kepler_timing_equals_numerical_integration_and_the_errata(rep):
    thetas = np.r_[THETA_S0, rep['theta']]
    numerical = np.array([coast_time_by_integration(MU_PAPER, i, thetas[i], thetas[i + 1]) for i in range(5)])
    # event location of DOP853 at rtol 1e-12: ~1e-6 s; (20) with exact Kepler inversion must agree to 1 ms
    np.testing.assert_allclose(rep['times_correct'], numerical, atol=1e-3)
    # errata: about 93, 1968, 2773, 918, 841 s, t_f ~ 6593 s (rounded to 1 s)
    np.testing.assert_allclose(rep['times_correct'], [93, 1968, 2773, 918, 841], atol=1.0)
    assert rep['tf_correct'] == pytest.approx(6593.0, abs=1.0)


def test_printed_times_come_out_only_with_omega_left_out(rep):
    printed = np.array(table1.TABLE1_T_S)
    omega_less = rep['times_omega_less']
    # errata: T_2..T_5 within 0.4 % with nu = theta in (20)
    assert np.all(np.abs(omega_less[1:] / printed[1:] - 1) < 0.004)
    assert rep['tf_omega_less'] == pytest.approx(6391.0, rel=0.001)
    # correct timing misses two of them by 20 % and 86 %: not a rounding matter
    correct = rep['times_correct']
    assert abs(correct[3] / printed[3] - 1) > 0.15 and abs(correct[4] / printed[4] - 1) > 0.5


def test_delta_v_1_4_5_agree_and_2_3_are_impossible(rep):
    dv = rep['delta_v']
    printed = np.array(table1.TABLE1_DV_KMS) * KM
    for i in range(5):
        r = polar_radius(A[i], E[i], W[i], rep['theta'][i])
        assert dv[i] == pytest.approx(vis_viva(MU_PAPER, r, A[i + 1]) - vis_viva(MU_PAPER, r, A[i]), abs=1e-6)
    # errata: |dv_1|, |dv_4|, |dv_5| = 0.204, 0.807, 0.663 km/s, within a few (here 5) percent of the print
    np.testing.assert_allclose(np.abs(dv[[0, 3, 4]]) / KM, [0.204, 0.807, 0.663], atol=0.0005)
    assert np.all(np.abs(np.abs(dv[[0, 3, 4]]) / printed[[0, 3, 4]] - 1) < 0.05)
    # impulses 1, 2, 4 brake (a decreases)
    assert np.all(dv[[0, 1, 3]] < 0) and np.all(dv[[2, 4]] > 0)
    # vis-viva at every radius both orbits share: 0.132-0.139 and 0.737-0.740 km/s
    for i, (lo, hi), printed_i in ((1, (0.132, 0.139), 0.255), (2, (0.737, 0.740), 0.146)):
        low = max(A[i] * (1 - E[i]), A[i + 1] * (1 - E[i + 1]))
        high = min(A[i] * (1 + E[i]), A[i + 1] * (1 + E[i + 1]))
        r = np.linspace(low, high, 5001)
        reachable = np.abs(vis_viva(MU_PAPER, r, A[i + 1]) - vis_viva(MU_PAPER, r, A[i])) / KM
        assert reachable.min() == pytest.approx(lo, abs=0.0005) and reachable.max() == pytest.approx(hi, abs=0.0005)
        np.testing.assert_allclose(rep['delta_v_shared_range'][i] / KM, [reachable.min(), reachable.max()], atol=1e-6)
        assert not (reachable.min() - 0.0005 <= printed_i <= reachable.max() + 0.0005)


def fly_table1_numerically(mu, times, t_stop):
    """Servicer on Table 1 by DOP853, switching to the next printed orbit at each near-tangent theta."""
    thetas = [grid_near_tangent_point(i)[0] for i in range(5)]
    starts = np.r_[0.0, np.cumsum(times)]
    theta_start = np.r_[THETA_S0, thetas]
    k = int(np.searchsorted(starts, t_stop, side='right') - 1)
    y0 = planar_state(mu, A[k], E[k], W[k], theta_start[k])
    if t_stop == starts[k]:
        return y0
    return integrate(mu, y0, (starts[k], t_stop)).y[:, -1]


def test_with_correct_timing_table1_misses_the_target_by_over_1300_km(rep):
    times = rep['times_correct']
    servicer = fly_table1_numerically(MU_PAPER, times, table1.TABLE1_TF_S)
    n_t = np.sqrt(MU_PAPER / A[5] ** 3)
    target = A[5] * np.array([np.cos(n_t * table1.TABLE1_TF_S), np.sin(n_t * table1.TABLE1_TF_S)])
    miss = np.linalg.norm(servicer[:2] - target)
    # code (exact Kepler) vs DOP853: 1 m; errata: about 1,357 km
    assert rep['miss_at_printed_tf'] == pytest.approx(miss, abs=1.0)
    assert miss == pytest.approx(1357e3, abs=1e3)
    # at its own last impulse (t ~ 6593 s): errata about 1,490 to 1,560 km
    assert 1480e3 < rep['miss_at_own_final_impulse'] < 1560e3


def test_eq16_holds_only_with_the_omega_less_timing(rep):
    residual = rep['chasing_residual']
    # (16) is n_T t_f = theta_N - theta_T(0) for the circular target; check it from the times directly
    n_t = np.sqrt(MU_PAPER / A[5] ** 3)
    for flag, t_f in ((True, rep['tf_correct']), (False, rep['tf_omega_less'])):
        expected = np.angle(np.exp(1j * (n_t * t_f - rep['theta'][4])))
        assert residual[flag] == pytest.approx(expected, abs=1e-9)
    assert abs(residual[True]) > 10 * DEG and abs(residual[False]) < 0.5 * DEG


def test_orbit_2_passes_below_the_surface(rep):
    assert rep['perigee'][1] == pytest.approx(6241.6e3, abs=1.0)
    assert R_EQ - rep['perigee'][1] == pytest.approx(136.5e3, abs=0.1e3)
    # the arc flown on orbit 2 (theta_1 -> theta_2) passes through its perigee: integrate it and look
    sol = integrate(MU_PAPER, planar_state(MU_PAPER, A[1], E[1], W[1], rep['theta'][0]), (0, rep['times_correct'][1]),
                    t_eval=np.linspace(0, rep['times_correct'][1], 4001))
    r_min = np.linalg.norm(sol.y[:2], axis=0).min()
    assert r_min == pytest.approx(6241.6e3, abs=200.0)   # 4001 samples: sampling error < 200 m at perigee
    assert r_min < PAPER.r_e < R_EQ                        # below the mean radius too


def test_table1_as_flown_is_refused_below_the_floor():
    servicer, target = table1.example_states(PAPER)
    times, dv = table1.flown_impulses(PAPER)
    with pytest.raises(ReferenceRefused, match=r'orbit 2 .*below the floor of 150\.0 km'):
        SmoothReference.from_impulses(servicer, target, times, dv, PAPER)
    # with the floor check off, the flown Table 1 still misses the target by > 1,300 km (two-body)
    flown = SmoothReference.from_impulses(servicer, target, times, dv, PAPER, enforce_floor=False)
    assert flown.rendezvous_error()[0] > 1300e3


def test_example_states_follow_the_literal_convention():
    servicer, target = table1.example_states(PAPER)
    coe = el.cartesian_to_classical(np.stack([servicer, target]), PAPER.mu)
    # literal: classical argp = -omega_S = 350 deg, nu = theta + omega = 280 deg; i, Omega as given
    np.testing.assert_allclose(coe[:, 2], 5 * DEG, atol=1e-12)
    np.testing.assert_allclose(coe[:, 3], 10 * DEG, atol=1e-12)
    assert coe[0, 4] == pytest.approx(350 * DEG, abs=1e-10)
    assert el.true_from_mean_anomaly(coe[0, 5], coe[0, 1]) % (2 * np.pi) == pytest.approx(280 * DEG, abs=1e-10)
    assert coe[0, 0] == pytest.approx(7000e3, rel=1e-12) and coe[1, 0] == pytest.approx(7500e3, rel=1e-12)
    standard, _ = table1.example_states(PAPER, convention='standard')
    assert el.cartesian_to_classical(standard, PAPER.mu)[4] == pytest.approx(10 * DEG, abs=1e-10)
    with pytest.raises(ValueError, match='convention'):
        table1.example_states(PAPER, convention='other')


def test_smooth_equations_reject_bad_input():
    with pytest.raises(ValueError, match='theta'):
        smooth.tangency_residuals(7e6, 0.1, 0.0, 7.1e6, 0.1, 1.0, np.nan)
    with pytest.raises(ValueError, match='identical'):
        smooth.flight_path_roots(0.1, 0.2, 0.1, 0.2)
    with pytest.raises(ValueError, match='equal length'):
        smooth.coast_times(PAPER.mu, [7e6, 7e6], [0.1, 0.1], [0.0, 0.0], 0.0, [1.0])
