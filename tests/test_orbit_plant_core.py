"""The orbit plant's ROS-free core: coasting vs DOP853, finite burns (delta-v, tick-phase independence),
command rejections, the seeded disturbance, mass, and the 'paper' truth model. No ROS here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc_core.guidance.table1 import example_states
from gnc_core.orbit import cowell
from gnc_core.orbit.constants import STANDARD
from orbit_plant import core

NS = 1_000_000_000
SERVICER, TARGET = example_states()
BURN_START_S = 1003.7          # between ticks of every tick pattern used below
BURN_S = 30.0                  # the paper's burn time
DV = np.array([40.0, -75.0, 30.0])   # |dv| = 90.2 m/s, ECI


def plant(truth_model='cowell', fraction=0.0, seed=0, propulsion=None, **config):
    """Servicer and target of the paper's example; ``propulsion``: SpacecraftConfig fields of both."""
    propulsion = propulsion or {}
    spacecraft = (core.SpacecraftConfig('servicer', tuple(SERVICER), fraction, **propulsion),
                  core.SpacecraftConfig('target', tuple(TARGET), fraction, **propulsion))
    return core.OrbitPlant(core.PlantConfig(spacecraft, truth_model, seed=seed, **config), 0)


def run(p, ticks_s, burns=()):
    """Step through ``ticks_s`` [s]; burns (start_s, duration_s, dv) scheduled up front."""
    for start, duration, dv in burns:
        p.schedule('servicer', round(start * NS), duration, dv)
    for t in ticks_s:
        p.step_to(round(t * NS))
    return p


def dop853_with_burn(rv0, t_end, start=BURN_START_S, duration=BURN_S, dv=DV):
    """Independent truth: DOP853 coast - constant-acceleration arc - coast."""
    rv = core.coast_reference(rv0, [0.0, start])[-1]
    rv = cowell.propagate_dop853(rv, [0.0, duration], STANDARD, rtol=1e-12,
                                 acceleration=np.asarray(dv) / duration)[-1]
    return core.coast_reference(rv, [0.0, t_end - start - duration])[-1]


def test_coasting_equals_an_independent_dop853_propagation_to_a_millimetre():
    times = np.arange(10.0, 6500.0 + 1e-9, 10.0)
    p = plant()
    errors = []
    reference = core.coast_reference(SERVICER, np.concatenate([[0.0], times]))[1:]
    for t, ref in zip(times, reference):
        p.step_to(round(t * NS))
        errors.append(np.linalg.norm(p.state('servicer')[:3] - ref[:3]))
    assert max(errors) < 2e-3          # [m] over 6500 s (RK4 at 5 s: about 1 mm)
    target = core.coast_reference(TARGET, [0.0, 6500.0])[-1]
    assert np.linalg.norm(p.state('target')[:3] - target[:3]) < 2e-3


def test_a_burn_matches_dop853_and_gives_its_delta_v_whatever_the_tick_phase():
    t_end = 2000.0
    truth = dop853_with_burn(SERVICER, t_end)
    finals = {}
    for label, ticks in {'10 s': np.arange(10.0, t_end + 1e-9, 10.0),
                         '8 s': np.arange(8.0, t_end + 1e-9, 8.0),
                         '2.5 s from 0.9 s': np.append(np.arange(0.9, t_end, 2.5), t_end)}.items():
        finals[label] = run(plant(), ticks, [(BURN_START_S, BURN_S, DV)]).state('servicer')
        assert np.linalg.norm(finals[label][:3] - truth[:3]) < 5e-3, label    # [m]
        assert np.linalg.norm(finals[label][3:] - truth[3:]) < 5e-6, label    # [m/s]
    spread = max(np.linalg.norm(a[:3] - b[:3]) for a in finals.values() for b in finals.values())
    assert spread < 2e-3
    # delta-v: velocity after the burn minus the coast velocity at the burn's end
    t_after = BURN_START_S + BURN_S
    burned = run(plant(), [t_after], [(BURN_START_S, BURN_S, DV)]).state('servicer')
    coast = run(plant(), [t_after]).state('servicer')
    r = np.linalg.norm(coast[:3])
    # finite-burn error: gravity gradient (<= 2 mu / r^3) times the displacement |dv| t^2 / (2 T), integrated
    finite_burn_error = 2.0 * STANDARD.mu / r ** 3 * np.linalg.norm(DV) * BURN_S ** 2 / 6.0
    achieved = np.linalg.norm(burned[3:] - coast[3:])
    assert abs(achieved - np.linalg.norm(DV)) < finite_burn_error
    assert finite_burn_error < 0.05    # [m/s]: the check is tight


def test_the_velocity_change_across_a_burn_is_the_burns_flown_delta_v():
    """Burn.flown_delta_v (what the node publishes on /<name>/applied_burn) is what the plant
    flies: with the burn minus without it, at the burn's end, equals it as a vector. The two runs
    differ only by the thrust and by gravity at their slightly different positions; the
    displacement grows as a t^2 / 2, the gravity gradient is at most 2 mu / r^3 (J2 adds ~1e-3 of
    that), so the velocity difference strays from delta_v by at most
    2 mu / r^3 * |a| T^3 / 6 (= 0.033 m/s here for |dv| = 90 m/s in 30 s): the tolerance."""
    p = plant()
    burn = p.schedule('servicer', round(BURN_START_S * NS), BURN_S, DV)
    assert burn.duration_s == (burn.end_ns - burn.start_ns) / NS == BURN_S
    flown = np.array(burn.flown_delta_v)
    assert np.array_equal(flown, np.array(burn.acceleration) * burn.duration_s)
    assert np.allclose(flown, DV, rtol=1e-12, atol=0)   # only the ns rounding of the duration
    p.step_to(burn.end_ns)
    coast = run(plant(), [burn.end_ns / NS]).state('servicer')
    r = np.linalg.norm(coast[:3])
    tolerance = 2.0 * STANDARD.mu / r ** 3 * np.linalg.norm(burn.acceleration) * burn.duration_s ** 3 / 6.0
    error = np.linalg.norm((p.state('servicer')[3:] - coast[3:]) - flown)
    assert error < tolerance < 0.05        # [m/s], against |delta_v| = 90 m/s
    assert error > 0.05 * tolerance        # the gravity effect is there: the bound is not loose by far


def test_the_paper_truth_model_flies_the_same_delta_v():
    t_after = BURN_START_S + BURN_S
    burned = run(plant('paper'), [500.0, t_after], [(BURN_START_S, BURN_S, DV)]).state('servicer')
    coast = run(plant('paper'), [500.0, t_after]).state('servicer')
    r = np.linalg.norm(coast[:3])
    finite_burn_error = 2.0 * STANDARD.mu / r ** 3 * np.linalg.norm(DV) * BURN_S ** 2 / 6.0
    assert abs(np.linalg.norm(burned[3:] - coast[3:]) - np.linalg.norm(DV)) < finite_burn_error
    # and against Cowell with the same burn: the paper's plant lacks the m = 2 terms (errata: ~0.2 km)
    cowell_burned = run(plant(), [500.0, t_after], [(BURN_START_S, BURN_S, DV)]).state('servicer')
    assert np.linalg.norm(burned[:3] - cowell_burned[:3]) < 1000.0


def test_the_paper_truth_model_starts_on_the_given_state_and_tracks_cowell_within_a_km():
    p = plant('paper')
    assert np.allclose(p.state('servicer'), SERVICER, rtol=0, atol=1e-6)
    run(p, np.arange(60.0, 5820.0 + 1e-9, 60.0))
    reference = core.coast_reference(SERVICER, [0.0, 5820.0])[-1]
    error = np.linalg.norm(p.state('servicer')[:3] - reference[:3])
    assert 1.0 < error < 1000.0   # Appendix A (corrected) vs Cowell over an orbit: first-order error level


@pytest.mark.parametrize('kwargs, words', [
    (dict(spacecraft='chaser'), 'unknown spacecraft'),
    (dict(delta_v=[math.nan, 0.0, 0.0]), 'finite'),
    (dict(delta_v=[math.inf, 0.0, 0.0]), 'finite'),
    (dict(duration_s=math.inf), 'finite'),
    (dict(duration_s=math.nan), 'finite'),
    (dict(duration_s=0.0), '> 0'),
    (dict(duration_s=-30.0), '> 0'),
    (dict(start_s=99.0), 'in the past'),
    (dict(delta_v=[300.0, 0.0, 0.0], limit=('acceleration', 5.0)), 'above the limit'),
    (dict(delta_v=[300.0, 0.0, 0.0], limit=('thrust', 2000.0)), 'above the limit'),
])
def test_bad_commands_are_rejected_with_no_thrust(kwargs, words):
    limit = kwargs.get('limit', ('none', 1.0))
    if limit[0] == 'thrust':
        p = plant(thrust_limit='thrust', propulsion={'thrust_n': limit[1]})
    else:
        p = plant(thrust_limit=limit[0], max_acceleration_mps2=limit[1])
    p.step_to(100 * NS)
    with pytest.raises(core.CommandRejected, match=words):
        p.schedule(kwargs.get('spacecraft', 'servicer'), round(kwargs.get('start_s', 200.0) * NS),
                   kwargs.get('duration_s', 30.0), kwargs.get('delta_v', [10.0, 0.0, 0.0]))
    assert p.burns == []
    p.step_to(400 * NS)
    coast = run(plant(), [100.0, 400.0]).states()
    assert np.array_equal(p.states(), coast)


def test_a_limit_lets_a_command_below_it_through_and_overlaps_are_rejected():
    p = plant(thrust_limit='acceleration', max_acceleration_mps2=5.0)
    p.schedule('servicer', 200 * NS, 30.0, [100.0, 0.0, 0.0])     # 3.3 m/s^2
    with pytest.raises(core.CommandRejected, match='overlaps'):
        p.schedule('servicer', 220 * NS, 30.0, [1.0, 0.0, 0.0])
    p.schedule('target', 220 * NS, 30.0, [1.0, 0.0, 0.0])         # another spacecraft: no overlap
    p.schedule('servicer', 230 * NS, 30.0, [1.0, 0.0, 0.0])       # back to back
    assert len(p.burns) == 3


def test_a_command_at_the_current_time_is_in_time():
    p = plant()
    p.step_to(100 * NS)
    p.schedule('servicer', 100 * NS, BURN_S, DV)
    p.step_to(round(1000 * NS))
    assert np.isclose(p.flown_delta_v[0], np.linalg.norm(DV), rtol=1e-12)


def test_mass_follows_the_rocket_equation_and_the_thrust_limit_uses_it():
    p = plant(model_mass=True, thrust_limit='thrust', propulsion={'thrust_n': 1100.0})
    m0 = p.masses[0]
    p.schedule('servicer', 100 * NS, 30.0, [90.0, 0.0, 0.0])       # 3 m/s^2 * 354 kg = 1062 N
    p.step_to(115 * NS)
    assert np.isclose(p.masses[0], m0 * math.exp(-45.0 / (300.0 * core.G0)), rtol=1e-12)
    p.step_to(200 * NS)
    m1 = m0 * math.exp(-90.0 / (300.0 * core.G0))
    assert np.isclose(p.masses[0], m1, rtol=1e-12) and p.masses[1] == m0
    # the same acceleration now needs less thrust: 3 m/s^2 * m1 = 1053 N, still below 1100 N
    p.schedule('servicer', 300 * NS, 30.0, [90.0, 0.0, 0.0])
    with pytest.raises(core.CommandRejected, match='above the limit'):
        p.schedule('servicer', 400 * NS, 30.0, [100.0, 0.0, 0.0])   # 3.33 m/s^2 * m: ~1170 N


def disturbed_run(seed, ticks=np.arange(10.0, 1200.0 + 1e-9, 10.0), model='cowell'):
    return run(plant(model, fraction=0.1, seed=seed), ticks).states()


def test_same_seed_same_numbers_different_seed_different_numbers():
    first = disturbed_run(7)
    assert np.array_equal(first, disturbed_run(7))
    other = disturbed_run(8)
    assert np.linalg.norm(other[0, :3] - first[0, :3]) > 1.0       # [m] after 1200 s
    coast = run(plant(), np.arange(10.0, 1200.0 + 1e-9, 10.0)).states()
    assert np.linalg.norm(first[0, :3] - coast[0, :3]) > 1.0
    # the same seed gives each spacecraft its own named stream
    p = plant(fraction=0.1, seed=7)
    unit = p.disturbance() / np.linalg.norm(p.disturbance(), axis=-1, keepdims=True)
    assert abs(unit[0] @ unit[1]) < 0.999


def test_the_disturbance_is_bounded_one_order_below_j2_and_independent_of_the_tick_phase():
    p = plant(fraction=0.1, seed=3)
    ratios = []
    for k in range(1, 600):
        p.step_to(k * 10 * NS)
        j2 = np.linalg.norm(cowell.j2_acceleration(p.states()[:, :3], STANDARD, include_point_mass=False), axis=-1)
        ratios.append(np.linalg.norm(p.disturbance(), axis=-1) / j2)
    ratios = np.array(ratios)
    assert ratios.max() <= 0.1 + 1e-9
    assert 0.05 < ratios.mean() < 0.09          # uniform in the ball: mean radius 3/4 of the bound
    by_ten = disturbed_run(3, np.arange(10.0, 1200.0 + 1e-9, 10.0))
    by_seven = disturbed_run(3, np.append(np.arange(7.0, 1200.0, 7.0), 1200.0))
    assert np.linalg.norm(by_ten[:, :3] - by_seven[:, :3], axis=-1).max() < 1e-3


def test_the_paper_model_with_disturbance_is_seeded_too():
    ticks = np.arange(20.0, 200.0 + 1e-9, 20.0)
    first = disturbed_run(5, ticks, 'paper')
    assert np.array_equal(first, disturbed_run(5, ticks, 'paper'))
    assert not np.array_equal(first, disturbed_run(6, ticks, 'paper'))
    by_seven = disturbed_run(5, np.append(np.arange(7.0, 200.0, 7.0), 200.0), 'paper')
    assert np.linalg.norm(by_seven[:, :3] - first[:, :3], axis=-1).max() < 1e-4     # [m]
    coast = run(plant('paper'), ticks).states()
    assert np.linalg.norm(first[0, :3] - coast[0, :3]) > 0.01


def test_orbit_problems_name_what_is_wrong():
    assert core.orbit_problems(SERVICER) == []
    low = core.classical_state(6600e3, 0.05, 5.0, 10.0, 0.0, 0.0)
    assert 'perigee' in core.orbit_problems(low)[0]
    fast = np.concatenate([SERVICER[:3], SERVICER[3:] * 1.5])
    assert 'not a bound orbit' in core.orbit_problems(fast)[0]
