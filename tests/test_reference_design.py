"""The designed smooth reference (guidance.design, guidance.reference) against independent two-body truth.

One 5-impulse design of the paper's example (t_f = 9000 s, floor 150 km, standard constants) is made
once per module and checked by integrating the two-body motion through its impulses with DOP853
(own right-hand side, rtol 1e-12): tangency at every impulse, rendezvous with the target, perigees
above the floor; plus X_d(t) / u_d, refusals, bad input and determinism.
"""

from __future__ import annotations

import numpy as np
import pytest

from gnc_core.guidance import design, reference, smooth, table1, twobody
from gnc_core.guidance.reference import ReferenceRefused, SmoothReference
from gnc_core.orbit.constants import PAPER, STANDARD

from _reference_truth import eccentricity_vector, flight_path_angle, integrate, perigee_radius

MU = STANDARD.mu
FLOOR = 6378.137e3 + 150e3
T_F = 9000.0


@pytest.fixture(scope='module')
def example():
    return table1.example_states(STANDARD)


@pytest.fixture(scope='module')
def ref(example):
    servicer, target = example
    return design.design_reference(servicer, target, n_impulses=5, transfer_time=T_F, constants=STANDARD,
                                   guesses=[design.table1_guess()])


@pytest.fixture(scope='module')
def flown(ref, example):
    """DOP853 through the impulses: states just before and after each, and a dense solution per arc."""
    servicer, _ = example
    schedule = ref.impulses
    before, after, arcs = [], [], []
    y, t0 = servicer.copy(), 0.0
    for t_i, dv in zip(schedule.times, schedule.delta_v):
        sol = integrate(MU, y, (t0, t_i), dense=True)
        arcs.append(sol)
        y = sol.y[:, -1].copy()
        before.append(y.copy())
        y[3:] += dv
        after.append(y.copy())
        t0 = t_i
    return np.array(before), np.array(after), arcs


def test_design_is_five_impulses_at_the_requested_time_and_cheaper_than_table1(ref):
    assert ref.n_impulses == 5
    assert ref.transfer_time == pytest.approx(T_F, abs=1e-6)
    assert np.all(ref.coast_durations >= 60.0 - 1e-6)
    assert ref.total_delta_v < sum(table1.TABLE1_DV_KMS) * 1e3   # 2.086 km/s (errata: designs near 9000 s do better)


def test_every_impulse_is_tangent(ref, flown):
    before, after, _ = flown
    for k in range(ref.n_impulses):
        r = before[k, :3]
        # Same point, so equal radii; the velocity keeps its direction, so equal flight-path angles.
        # Delta v parallel to v to round-off (1e-12 relative) -> angles equal to 1e-10 rad.
        assert flight_path_angle(r, after[k, 3:]) == pytest.approx(flight_path_angle(r, before[k, 3:]), abs=1e-10)
        # and the two conics, written as polar equations from their own elements, touch there:
        # radius p / (1 + e cos nu) of each orbit within 1 mm, and tan(gamma) = v_r / v_t equal
        radii, slopes = [], []
        for state in (before[k], after[k]):
            ecc = eccentricity_vector(MU, state[:3], state[3:])
            h = np.linalg.norm(np.cross(state[:3], state[3:]))
            e = np.linalg.norm(ecc)
            cos_nu = np.dot(ecc, r) / (e * np.linalg.norm(r)) if e > 0 else 1.0
            radii.append(h * h / MU / (1 + e * cos_nu))
            slopes.append(np.dot(r, state[3:]) / h)     # v_r / v_t = (r . v / r) / (h / r)
        assert radii[0] == pytest.approx(radii[1], abs=1e-3)
        assert slopes[0] == pytest.approx(slopes[1], abs=1e-10)
    # (14) and (15) evaluated with the design's planar elements (paper convention) vanish too
    f1, f2 = ref.tangency_residuals()
    assert np.all(np.abs(f1) < 1e-10) and np.all(np.abs(f2) < 1e-3)


def test_the_reference_meets_the_target_under_two_body_motion(ref, flown, example):
    _, after, _ = flown
    _, target = example
    target_tf = integrate(MU, target, (0.0, ref.transfer_time)).y[:, -1]
    # design tolerance 1 m; DOP853 at rtol 1e-12 over 9000 s adds < 1 mm: "within metres"
    assert np.linalg.norm(after[-1, :3] - target_tf[:3]) < 2.0
    # the last impulse matches the target's velocity: 1e-3 m/s design tolerance
    assert np.linalg.norm(after[-1, 3:] - target_tf[3:]) < 2e-3


def test_every_perigee_and_the_whole_path_stay_above_the_floor(ref, flown, example):
    before, after, arcs = flown
    servicer, _ = example
    perigees = [perigee_radius(MU, servicer[:3], servicer[3:])] + [perigee_radius(MU, s[:3], s[3:]) for s in after]
    # 1 m design margin above the floor; the e-vector perigee is accurate to ~1e-8 m
    assert min(perigees) >= FLOOR
    for sol in arcs:
        t = np.linspace(sol.t[0], sol.t[-1], 2001)
        assert np.linalg.norm(sol.sol(t)[:3], axis=0).min() >= FLOOR
    np.testing.assert_allclose(ref.perigee_radii(), perigees, atol=1e-3)


def test_x_d_and_u_d_agree_with_the_integration(ref, flown):
    before, after, arcs = flown
    for sol in arcs:
        t = np.linspace(sol.t[0], sol.t[-1], 7)[1:-1]
        # Kepler (reference) vs DOP853: < 1 mm of integration error, 1 cm allowed
        np.testing.assert_allclose(ref.state(t), sol.sol(t).T, atol=1e-2)
    # right-continuous at the impulses: X_d(t_i) is the state after impulse i
    np.testing.assert_allclose(ref.state(ref.impulse_times), after, atol=1e-2)
    schedule = ref.impulses
    np.testing.assert_allclose(np.linalg.norm(schedule.delta_v, axis=1), np.abs(ref.delta_v_tangential),
                               rtol=1e-12, atol=1e-9)   # round-off of v (1 + dv/|v|) - v: ~1e-12 m/s
    np.testing.assert_allclose(ref.burn_accelerations(30.0), schedule.delta_v / 30.0, rtol=1e-15)
    # after t_f it rides with the target
    np.testing.assert_allclose(ref.state(ref.transfer_time + 500.0), ref.target_state(ref.transfer_time + 500.0),
                               atol=5.0)
    with pytest.raises(ValueError, match='t must be >= 0'):
        ref.state(-1.0)
    with pytest.raises(ValueError, match='burn_duration'):
        ref.burn_accelerations(0.0)


def test_summary_round_trip_rebuilds_the_same_reference(ref):
    import json
    rebuilt = SmoothReference.from_summary(json.loads(json.dumps(ref.summary())), STANDARD)
    t = np.linspace(0.0, ref.transfer_time, 11)
    # JSON keeps doubles exactly (repr round trip): identical states
    assert np.array_equal(rebuilt.state(t), ref.state(t))
    with pytest.raises(ValueError, match='mu'):
        SmoothReference.from_summary(ref.summary(), PAPER)


def test_eq16_with_correct_timing_holds_for_the_design(ref):
    # (16)/(20) with nu = theta + omega on the design's planar elements: the mean-anomaly phase of the
    # target at t_f equals the servicer's; the design met the target numerically, so (16) must vanish
    orbits = ref.orbits()
    theta = ref.impulse_angles()
    theta_0 = ref.plane.polar_angle(ref.servicer_rv0)
    theta_t0 = ref.plane.polar_angle(ref.target_rv0)
    a, e, w = orbits['a'], orbits['e'], orbits['omega_paper']
    times, t_f = smooth.coast_times(MU, a[:5], e[:5], w[:5], theta_0, theta)
    np.testing.assert_allclose(times, ref.coast_durations, atol=1e-6)
    residual = smooth.chasing_residual(MU, a[:5], e[:5], w[:5], theta_0, theta, a[5], e[5], w[5], theta_t0)
    assert abs(residual) < 1e-9     # 1e-9 rad = 7 mm along track


def test_design_is_deterministic(example):
    servicer, target = example
    # a cheaper configuration (no seeded starts), designed twice: bit-identical output
    first, second = (reference.design_reference(servicer, target, transfer_time=9500.0, n_seeded=0) for _ in range(2))
    assert np.array_equal(first.impulse_times, second.impulse_times)
    assert np.array_equal(first.delta_v_tangential, second.delta_v_tangential)
    assert np.array_equal(first.impulses.delta_v, second.impulses.delta_v)


def test_too_short_a_transfer_is_refused_with_a_clear_message(example):
    servicer, target = example
    # the paper's 6391 s is out of reach above the floor (errata: nothing under ~8,700 s)
    with pytest.raises(design.ReferenceDesignError, match='no smooth 5-impulse reference .* above 150 km'):
        design.design_reference(servicer, target, transfer_time=6391.0, guesses=[design.table1_guess()], n_seeded=0)


def test_a_reference_below_the_floor_is_refused(ref, example):
    servicer, target = example
    dv = ref.delta_v_tangential.copy()
    dv[1] -= 60.0          # brake harder at impulse 2: orbit 3's perigee drops ~200 km, below the floor
    with pytest.raises(ReferenceRefused, match=r'reference refused: orbit 3 .* below the floor'):
        SmoothReference.from_impulses(servicer, target, ref.impulse_times, dv, STANDARD)


def test_non_coplanar_and_bad_input_are_refused(example):
    servicer, target = example
    tilt = 0.1 * np.pi / 180
    rot = np.array([[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    tilted = np.r_[rot @ servicer[:3], rot @ servicer[3:]]
    with pytest.raises(ValueError, match='not coplanar'):
        design.design_reference(tilted, target)
    with pytest.raises(ValueError, match='servicer_rv0'):
        design.design_reference(np.r_[servicer[:5], np.nan], target)
    with pytest.raises(ValueError, match='target_rv0'):
        design.design_reference(servicer, target[:5])
    with pytest.raises(ValueError, match='n_impulses'):
        design.design_reference(servicer, target, n_impulses=1)
    with pytest.raises(ValueError, match='transfer_time'):
        design.design_reference(servicer, target, transfer_time=100.0)
    low = servicer.copy()
    low[3:] *= 0.97        # perigee far below the floor
    with pytest.raises(ValueError, match='servicer_rv0: orbit perigee'):
        design.design_reference(low, target)
    with pytest.raises(ValueError, match='increasing'):
        SmoothReference.from_impulses(servicer, target, [100.0, 50.0], [1.0, 1.0])


def test_kepler_propagators_agree_with_dop853(example):
    servicer, target = example
    eccentric = servicer.copy()
    eccentric[3:] *= 1.15                                    # e ~ 0.3: a harder Kepler inversion
    states = np.stack([servicer, target, eccentric])
    dt = np.array([20000.0, -3000.0, 12345.6])               # multi-revolution and backwards
    truth = np.stack([integrate(MU, s, (0.0, d)).y[:, -1] for s, d in zip(states, dt)])
    # DOP853 at rtol 1e-12 over <= 4 orbits: < 1 cm; both Kepler solutions are exact to ~1e-7 m
    np.testing.assert_allclose(twobody.kepler_propagate(states, dt, MU)[:, :3], truth[:, :3], atol=1e-2)
    np.testing.assert_allclose(twobody.kepler_propagate_fast(states, dt, MU)[:, :3], truth[:, :3], atol=1e-2)
    np.testing.assert_allclose(twobody.kepler_propagate_fast(states, dt, MU)[:, 3:], truth[:, 3:], atol=1e-5)


def test_a_vanishing_impulse_is_zero_and_pinned_midway_so_round_off_cannot_move_it(ref):
    """The least-Delta-v 9,000 s design has a vanishing third impulse (a 4-impulse transfer): its time is
    not determined by the problem, so it is pinned at the midpoint of its neighbours and set to 0. The same
    reference comes out wherever the optimiser left that time (here moved by 7 s either way)."""
    times, dv = ref.impulse_times, ref.delta_v_tangential
    assert dv[2] == 0.0 and times[2] == 0.5 * (times[1] + times[3])
    assert np.all(np.abs(np.delete(dv, 2)) > 1.0)                 # the others are real impulses (> 1 m/s)
    for shift in (-7.0, 7.0):
        moved = SmoothReference.from_impulses(ref.servicer_rv0, ref.target_rv0, times + np.eye(5)[2] * shift,
                                              dv + np.eye(5)[2] * 1e-9, STANDARD)
        pinned = design.pin_vanishing_impulses(moved, STANDARD)
        assert np.array_equal(pinned.impulse_times, times) and np.array_equal(pinned.delta_v_tangential, dv)
    miss, speed = ref.rendezvous_error()
    assert miss < 1.0 and speed < 1e-3                               # still meets the target (design tolerance)
