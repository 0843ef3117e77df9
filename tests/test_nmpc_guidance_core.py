"""nmpc_guidance.core without ROS: Algorithm 1's sequencing over a designed reference.

Which problem decides which impulse (29 for 1..N-2, 31 for N-1, the velocity match for N), when each
is due (the first tick at or after t_i - burn/2), the horizons each problem gets, how the last
horizon's t_N moves impulse N, and the reference-command fallbacks (no state, no feasible candidate).
Truths: the reference's own impulse times and vectors; for the velocity match, a servicer placed on
the target with a known velocity offset.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc_core.guidance import ga, nmpc
from gnc_core.guidance.prediction import ProcessModel
from gnc_core.guidance.reference import design_reference
from gnc_core.guidance.table1 import example_states
from gnc_core.propulsion import Propulsion

from nmpc_guidance import core
from orbit_plant import core as plant_core                # the truth, to check what it flies (tests only)

SMALL_GA = ga.GASettings(population=6, generations=3)     # sequencing tests: the GA's quality is not tested here


@pytest.fixture(scope='module')
def reference():
    servicer, target = example_states()
    return design_reference(servicer, target)              # 5 impulses, t_f = 9000 s (~3 s)


def plan_for(reference, model='first_order', **options):
    options.setdefault('horizon_ga', SMALL_GA)
    options.setdefault('final_ga', SMALL_GA)
    return core.GuidancePlan(reference, core.GuidanceConfig(model=ProcessModel(model), **options))


def test_each_impulse_gets_its_problem_and_is_due_half_a_burn_before_it(reference):
    plan = plan_for(reference)
    assert [plan.kind_of(k) for k in range(1, 6)] == ['tracking', 'tracking', 'tracking', 'final', 'match']
    times = reference.impulse_times
    for k in range(1, 6):
        assert plan.planned_burn_start(k) == pytest.approx(times[k - 1] - 15.0)
    # Due at the first tick at or after t_1 - 15 s, not before.
    assert not plan.due(times[0] - 15.0 - 0.5) and plan.due(times[0] - 15.0)
    assert plan.due_ns(round((times[0] - 15.0) * 1e9)) and not plan.due_ns(round((times[0] - 15.5) * 1e9))


def test_horizons_run_from_the_burn_start_to_the_next_burn_start_and_the_last_to_t_N(reference):
    plan = plan_for(reference)
    t = reference.impulse_times
    for k in (1, 2, 3):
        t0 = t[k - 1] - 15.0 + 0.4                       # a tick that fell 0.4 s late
        problem = plan.problem(k, t0, reference.state(t0), reference.target_state(t0))
        assert type(problem) is nmpc.HorizonProblem
        assert problem.horizon == pytest.approx(t[k] - 15.0 - t0)
        assert problem.weights is plan.config.tracking_weights
        assert np.allclose(problem.dv_ref, reference.impulses.delta_v[k - 1])
    t0 = t[3] - 15.0
    final = plan.problem(4, t0, reference.state(t0), reference.target_state(t0))
    assert type(final) is nmpc.FinalHorizonProblem
    assert final.horizon == pytest.approx(t[4] - t0)     # to t_N, the last burn's midpoint
    assert final.lower[3] == pytest.approx(0.5 * final.horizon) and final.upper[3] == pytest.approx(2 * final.horizon)
    assert final.weights.H is not None


def test_the_whole_sequence_on_reference_states_moves_t_N_and_ends_with_the_match(reference):
    """Fed the reference's own states (a perfect plant under two-body motion), every impulse is solved
    in order; the last horizon's optimal T_N sets the last burn's time; the match is the last."""
    plan = plan_for(reference)
    kinds = []
    while not plan.done:
        k = plan.next_index
        t0 = math.ceil(plan.decision_time(k) - 1e-6)     # 1 s ticks (t_1 - 15 = 45.00000000002 s)
        assert plan.due(t0) and not plan.due(t0 - 1.0)
        d = plan.decide(t0, reference.state(t0), reference.target_state(t0))
        kinds.append(d.kind)
        assert d.index == k and d.burn_start == t0 and d.burn_duration == 30.0 and not d.fallback
        assert np.linalg.norm(d.delta_v) <= 40.0 * 30.0 + 1e-9
        if d.kind == 'final':
            assert d.t_final == pytest.approx(t0 + d.solution.horizon) and plan.t_final == d.t_final
            assert plan.planned_burn_start(5) == pytest.approx(d.t_final - 15.0)
        if d.kind in ('tracking', 'final'):
            assert d.generations >= 1 and np.isfinite(d.cost) and d.solve_wall_time > 0
    assert kinds == ['tracking'] * 3 + ['final', 'match'] and plan.next_index is None
    with pytest.raises(RuntimeError):
        plan.decide(1e4, reference.state(1e4), reference.target_state(1e4))


def test_the_velocity_match_cancels_a_known_relative_velocity(reference):
    plan = plan_for(reference)
    for _ in range(4):
        k = plan.next_index
        t0 = plan.decision_time(k)
        plan.decide(t0, reference.state(t0), reference.target_state(t0))
    t0 = plan.decision_time(5)
    target = reference.target_state(t0)
    offset = np.array([3.0, -2.0, 0.5])                   # servicer minus target velocity [m/s]
    servicer = np.concatenate([target[:3], target[3:] + offset])
    d = plan.decide(t0, servicer, target)
    # Over the 15 s to the burn midpoint the offset moves the servicer ~55 m; the gravity gradient
    # there changes the relative velocity by ~n^2 * 55 m * 15 s ~ 1e-3 m/s.
    assert d.kind == 'match' and np.allclose(d.delta_v, -offset, atol=5e-3)
    assert d.predicted_miss == pytest.approx(np.linalg.norm(offset) * 15.0, rel=0.01)
    assert d.t_final == pytest.approx(t0 + 15.0)


def test_no_feasible_candidate_falls_back_to_the_reference_impulse(reference):
    """A horizon whose every candidate leaves on an unbound orbit (as in test_nmpc_problems: a 5 km/s
    reference impulse, +-100 m/s box): the target is not reachable in the horizon. The decision is
    the reference impulse, reported, not raised, and the sequence goes on."""
    plan = plan_for(reference, u_max=None, propulsion=None)          # no bound at all
    t0 = plan.decision_time(1)
    rv = reference.state(t0)
    plan.reference_dv[0] = 5000.0 * rv[3:] / np.linalg.norm(rv[3:])
    d = plan.decide(t0, rv, reference.target_state(t0))
    assert d.fallback and d.kind == 'reference' and 'no feasible candidate' in d.message, d.message
    assert np.array_equal(d.delta_v, plan.reference_dv[0]) and d.burn_start == t0
    assert math.isnan(d.cost) and plan.next_index == 2


def test_a_solve_that_raises_falls_back_to_the_reference_impulse(reference):
    """Feedback the model cannot use (an unbound state slipped through): reported, reference kept."""
    plan = plan_for(reference)
    t0 = plan.decision_time(1)
    rv = reference.state(t0)
    d = plan.decide(t0, np.concatenate([rv[:3], rv[3:] * 1.5]), reference.target_state(t0))
    assert d.fallback and 'solve failed' in d.message and 'elliptic' in d.message
    assert np.array_equal(d.delta_v, reference.impulses.delta_v[0])


def test_no_state_falls_back_and_keeps_the_reference_t_N(reference):
    plan = plan_for(reference)
    for k in range(1, 6):
        t0 = plan.decision_time(k)
        d = plan.fallback(t0, f'impulse {k}: no state')
        assert d.fallback and np.array_equal(d.delta_v, reference.impulses.delta_v[k - 1])
        assert d.t_final == reference.transfer_time
    assert plan.done


def test_reference_impulses_above_u_max_are_clipped_and_solutions_respect_it(reference):
    plan = plan_for(reference, u_max=1.0)                 # 30 m/s per burn, below every reference impulse but #3
    t0 = plan.decision_time(1)
    d = plan.fallback(t0, 'no state')
    assert np.linalg.norm(d.delta_v) == pytest.approx(30.0)
    d = plan.decide(plan.decision_time(2), reference.state(plan.decision_time(2)),
                    reference.target_state(plan.decision_time(2)))
    assert np.linalg.norm(d.delta_v) <= 30.0 + 1e-9


def _plant(propulsion: Propulsion) -> plant_core.OrbitPlant:
    """The orbit plant with the spacecraft guidance believes it flies (limits on, its defaults)."""
    servicer, target = example_states()
    fields = dict(thrust_n=propulsion.thrust_n, mass_kg=propulsion.mass_kg, isp_s=propulsion.isp_s,
                  propellant_kg=propulsion.propellant_kg)
    return plant_core.OrbitPlant(plant_core.PlantConfig(
        (plant_core.SpacecraftConfig('servicer', tuple(servicer), **fields),
         plant_core.SpacecraftConfig('target', tuple(target)))), 0)


def test_the_bound_the_old_u_max_let_through_is_refused_by_the_plant_the_onboard_model_plans_one_it_flies(
        reference):
    """u_max = 40 m/s^2 allows 1,200 m/s in a 30 s burn; the paper's servicer (10 kN, 354 kg) flies at most
    10000 / 354 x 30 = 847.46 m/s (F = m a). A reference impulse of 1,100 m/s along the velocity: planned
    with u_max alone (the old bound) the impulse is above 847 m/s whatever the GA's +-100 m/s correction
    (|dv| >= 1100 - 100 sqrt(3) = 927 m/s) and the plant refuses it on its thrust; planned with the onboard
    model, it is held to 847.46 m/s and the plant schedules it."""
    paper = Propulsion()
    most = paper.thrust_n / paper.mass_kg * 30.0
    for propulsion in (None, paper):
        for how in ('fallback', 'solve'):
            plan = plan_for(reference, propulsion=propulsion)
            t0 = plan.decision_time(1)
            rv = reference.state(t0)
            plan.reference_dv[0] = 1100.0 * rv[3:] / np.linalg.norm(rv[3:])
            d = (plan.fallback(t0, 'no state') if how == 'fallback'
                 else plan.decide(t0, rv, reference.target_state(t0)))
            norm = float(np.linalg.norm(d.delta_v))
            plant = _plant(paper)
            start_ns = round(d.burn_start * 1e9)
            if propulsion is None:
                assert 927.0 < norm <= 1200.0 * (1 + 1e-12), (how, norm)
                with pytest.raises(plant_core.CommandRejected, match="servicer's thrust servicer.thrust_n = 10000 N"):
                    plant.schedule('servicer', start_ns, d.burn_duration, d.delta_v)
            else:
                assert norm == pytest.approx(most, rel=1e-12), how      # held to the thrust bound, not below
                assert 'held to the bound 847.458 m/s' in d.message and 'thrust 847.458 m/s' in d.message, d.message
                assert d.bounded
                plant.schedule('servicer', start_ns, d.burn_duration, d.delta_v)
                assert len(plant.burns) == 1


def test_each_impulse_is_bounded_by_the_propellant_left_after_the_burns_commanded(reference):
    """A servicer with 20 kg of propellant: 300 g0 ln(354 / 334) = 171.1 m/s in all. Impulse 1 of the
    reference (69.3 m/s) fits; impulse 2 (169.6 m/s) does not fit in the 101.7 m/s left. Without the model
    guidance commands it and the plant refuses it on its propellant; with it, guidance commands what is
    left (the rocket equation in closed form) and the plant flies it; nothing is left for impulse 3."""
    small = Propulsion(propellant_kg=20.0)
    capacity = small.isp_s * 9.80665 * math.log(small.mass_kg / (small.mass_kg - small.propellant_kg))
    for propulsion in (None, small):
        plan = plan_for(reference, propulsion=propulsion)
        plant = _plant(small)
        first = plan.fallback(plan.decision_time(1), 'no state')
        plant.schedule('servicer', round(first.burn_start * 1e9), first.burn_duration, first.delta_v)
        assert np.array_equal(first.delta_v, reference.impulses.delta_v[0]) and first.message == 'no state'
        assert not first.bounded
        second = plan.fallback(plan.decision_time(2), 'no state')
        plant.step_to(round(plan.decision_time(2) * 1e9))          # burn 1 flown
        left = capacity - np.linalg.norm(first.delta_v)
        if propulsion is None:
            assert np.array_equal(second.delta_v, reference.impulses.delta_v[1])
            with pytest.raises(plant_core.CommandRejected, match="exceeds the servicer's per-burn limit 101.749 m/s"):
                plant.schedule('servicer', round(second.burn_start * 1e9), second.burn_duration, second.delta_v)
        else:
            assert np.linalg.norm(second.delta_v) == pytest.approx(left, rel=1e-9)
            assert 'propellant left 101.749 m/s' in second.message and second.bounded, second.message
            plant.schedule('servicer', round(second.burn_start * 1e9), second.burn_duration, second.delta_v)
            assert plan.impulse_bound() == pytest.approx(0.0, abs=1e-9)


def test_the_configured_bound_is_the_least_of_u_max_and_the_onboard_model():
    paper = Propulsion()
    config = core.GuidanceConfig(model=ProcessModel('first_order'))
    assert config.propulsion == paper                              # the paper's servicer, as the plant's default
    assert config.impulse_bound() == pytest.approx(10000.0 / 354.0 * 30.0, rel=1e-12)
    assert config.impulse_bound(2500.0) == pytest.approx(paper.delta_v_capacity_mps - 2500.0, rel=1e-12)
    assert core.GuidanceConfig(model=ProcessModel('first_order'), u_max=10.0).impulse_bound() == 300.0
    assert core.GuidanceConfig(model=ProcessModel('first_order'), propulsion=None).impulse_bound() == 1200.0
    assert core.GuidanceConfig(model=ProcessModel('first_order'), propulsion=None, u_max=None).impulse_bound() is None
    with pytest.raises(ValueError, match='propulsion'):
        core.GuidanceConfig(model=ProcessModel('first_order'), propulsion={'thrust_n': 1.0})


def test_decision_lead_gives_the_exact_burn_start_and_predicts_the_feedback_to_it(reference):
    """Deciding ahead: the burn starts exactly at t_1 - 15 s (between ticks), and the feedback is the
    state at the decision tick predicted to it: equal to deciding there with the state there."""
    ahead = plan_for(reference, decision_lead=1.0)
    t_burn = ahead.planned_burn_start(1)
    assert ahead.decision_time(1) == pytest.approx(t_burn - 1.0)
    t = 44.3                                              # a tick in [t_burn - 1, t_burn)
    model = ahead.config.model
    d = ahead.decide(t, reference.state(t), reference.target_state(t))
    assert d.burn_start == t_burn and d.feedback_time == t
    at_burn = plan_for(reference)
    direct = at_burn.decide(t_burn, model.coast(reference.state(t), t_burn - t),
                            model.coast(reference.target_state(t), t_burn - t))
    assert np.array_equal(direct.delta_v, d.delta_v)
    # Without a lead the burn starts at the (late) tick.
    late = plan_for(reference).decide(45.7, reference.state(45.7), reference.target_state(45.7))
    assert late.burn_start == 45.7


def test_midcourse_re_solves_of_the_last_horizon_move_t_N(reference):
    """Not in the paper (option): re-solves of (31) at fractions of the last horizon, zero reference impulse."""
    plan = plan_for(reference, midcourse_fractions=(0.5,))
    assert [s[1] for s in plan.steps] == ['tracking'] * 3 + ['final', 'midcourse', 'match']
    while plan.next_step[1] != 'midcourse':
        t0 = math.ceil(plan.next_decision_time() - 1e-6)
        plan.decide(t0, reference.state(t0), reference.target_state(t0))
    final = plan.decisions[-1]
    assert plan.next_decision_time() == pytest.approx(final.burn_start + 0.5 * (plan.t_final - final.burn_start))
    t0 = math.ceil(plan.next_decision_time())
    d = plan.decide(t0, reference.state(t0), reference.target_state(t0))
    assert d.kind == 'midcourse' and d.index == 4 and d.t_final == plan.t_final
    assert np.array_equal(d.solution.dv - d.solution.correction, np.zeros(3))   # reference impulse zero
    assert plan.next_step[1] == 'match'
    with pytest.raises(ValueError, match='midcourse_fractions'):
        core.GuidanceConfig(model=ProcessModel('paper'), midcourse_fractions=(0.8, 0.5))


@pytest.mark.parametrize('options, message', [
    (dict(u_max=0.0), 'u_max'), (dict(dv_bound=-1.0), 'dv_bound'),
    (dict(final_horizon_factors=(1.2, 2.0)), 'final_horizon_factors'),
    (dict(final_impulse='guess'), 'final_impulse'), (dict(decision_lead=-1.0), 'decision_lead'),
    (dict(final_weights=nmpc.PAPER_TRACKING_WEIGHTS), 'final_weights.H'),
])
def test_bad_configuration_is_refused_naming_it(options, message):
    with pytest.raises(ValueError, match=message):
        core.GuidanceConfig(model=ProcessModel('paper'), **options)


def test_state_problems():
    mu = 398600.4418e9
    good = np.array([7.0e6, 0, 0, 0, 7.5e3, 0])
    assert core.state_problem(good, mu) is None
    assert 'NaN' in core.state_problem(np.array([math.nan, 0, 0, 0, 7.5e3, 0]), mu)
    assert 'inside the Earth' in core.state_problem(np.array([1.0e6, 0, 0, 0, 7.5e3, 0]), mu)
    assert 'unbound' in core.state_problem(np.array([7.0e6, 0, 0, 0, 11.0e3, 0]), mu)
