"""nmpc_guidance.mission without ROS: the online design at the rendezvous phase, the epoch shift, the hold.

Truth for the epoch shift: J2 is zonal, so the dynamics do not depend on absolute time; a plan
designed at t_d and fed the same states as a plan at t = 0 must decide the same impulses, to the bit,
with every time shifted by exactly t_d.
"""

from __future__ import annotations

import numpy as np
import pytest

from gnc_core.guidance import ga
from gnc_core.guidance.prediction import ProcessModel
from gnc_core.guidance.reference import ReferenceRefused, design_reference
from gnc_core.guidance.table1 import example_states

from nmpc_guidance import core, mission

NS = 1_000_000_000
SMALL_GA = ga.GASettings(population=6, generations=3)
T_PHASE_NS = 4000 * NS          # the rendezvous phase begins
DELAY_S = 1.0


@pytest.fixture(scope='module')
def reference():
    return design_reference(*example_states())


def _config():
    return core.GuidanceConfig(model=ProcessModel('first_order'), horizon_ga=SMALL_GA, final_ga=SMALL_GA,
                               decision_lead=1.0)


def _ticks_of(due, start_ns, end_ns, step_ns=NS):
    """The first tick (of step_ns) at or after start_ns at which ``due(t_ns)`` holds."""
    for t_ns in range(start_ns, end_ns, step_ns):
        if due(t_ns):
            return t_ns
    raise AssertionError('no decision was due')


def test_an_online_plan_decides_what_a_plan_at_t0_decides_shifted_by_the_design_time(reference):
    designed = []

    def designer(servicer, target):
        designed.append((servicer, target))
        return reference, {'transfer_time_s': float(reference.impulse_times[-1])}

    guidance = mission.MissionGuidance(_config(), mission.MissionSettings(design_delay=DELAY_S, hold_period=300.0),
                                       designer=designer)
    plain = mission.MissionGuidance(_config(), mission.MissionSettings(hold_period=300.0), reference=reference)
    assert guidance.mode == mission.WAITING and not guidance.due_ns(T_PHASE_NS + 10 * NS)
    guidance.start_rendezvous(T_PHASE_NS)
    guidance.start_rendezvous(T_PHASE_NS + 50 * NS)          # only the first start counts
    design_ns = T_PHASE_NS + round(DELAY_S * NS)
    assert not guidance.due_ns(design_ns - 1) and guidance.due_ns(design_ns)
    servicer0, target0 = reference.servicer_rv0, reference.target_rv0
    decision = guidance.decide(design_ns, servicer0, target0)
    assert decision.kind == 'design' and decision.delta_v is None and not decision.fallback
    assert guidance.mode == mission.FLYING and guidance.epoch_ns == design_ns
    assert guidance.design_summary['design_time_s'] == design_ns / NS
    assert designed and np.array_equal(designed[0][0], servicer0)

    shift_s = design_ns / NS
    while plain.mode == mission.FLYING:
        t_rel = _ticks_of(plain.due_ns, 0, 20000 * NS)
        t_abs = _ticks_of(guidance.due_ns, design_ns, design_ns + 20000 * NS)
        assert t_abs - design_ns == t_rel
        states = reference.state(t_rel / NS), reference.target_state(t_rel / NS)
        ours, theirs = guidance.decide(t_abs, *states), plain.decide(t_rel, *states)
        assert ours.kind == theirs.kind and ours.index == theirs.index
        assert np.array_equal(ours.delta_v, theirs.delta_v)
        assert ours.burn_start == pytest.approx(theirs.burn_start + shift_s, abs=1e-9)
        assert ours.t_final == pytest.approx(theirs.t_final + shift_s, abs=1e-9)
    # After the velocity match: hold, the first correction at the end of the match burn, then every period
    assert theirs.kind == 'match' and guidance.mode == mission.HOLDING
    match_end_ns = round((ours.burn_start + ours.burn_duration) * NS)
    assert guidance.hold_next_ns == match_end_ns
    t_ns = _ticks_of(guidance.due_ns, match_end_ns - 5 * NS, match_end_ns + 5 * NS)
    target = reference.target_state(t_ns / NS - shift_s)
    servicer = target + np.array([0.0, 0.0, 30.0, 0.0, 0.05, 0.0])
    hold = guidance.decide(t_ns, servicer, target)
    assert hold.kind == 'hold' and hold.index == reference.n_impulses + 1 and hold.burn_start == t_ns / NS
    assert hold.predicted_miss < 1e-3 and 0 < np.linalg.norm(hold.delta_v) < 1.0
    assert guidance.hold_next_ns == t_ns + 300 * NS and not guidance.due_ns(t_ns + 299 * NS)
    missing = guidance.fallback(t_ns + 300 * NS, 'no target state')
    assert missing.kind == 'hold' and missing.fallback and missing.delta_v is None
    assert guidance.hold_next_ns == t_ns + 600 * NS


def test_a_design_that_cannot_be_made_fails_the_mission_with_its_reason():
    def designer(_servicer, _target):
        raise ReferenceRefused('no 5-impulse design within 6000 s above the 150 km floor')

    guidance = mission.MissionGuidance(_config(), mission.MissionSettings(), designer=designer)
    guidance.start_rendezvous(0)
    servicer, target = example_states()
    decision = guidance.decide(NS, servicer, target)
    assert decision.kind == 'design' and decision.fallback and decision.delta_v is None
    assert 'no 5-impulse design within 6000 s' in decision.message and 't = 1.000 s' in decision.message
    assert guidance.mode == mission.FAILED and not guidance.due_ns(100 * NS)


def test_no_states_for_the_design_fail_the_mission_too():
    guidance = mission.MissionGuidance(_config(), mission.MissionSettings(), designer=lambda s, t: None)
    guidance.start_rendezvous(0)
    missing = guidance.fallback(NS, 'no state of target within 5 s')
    assert missing.kind == 'design' and missing.fallback and missing.delta_v is None
    assert guidance.mode == mission.FAILED and 'no state of target within 5 s' in missing.message


def test_either_a_reference_or_a_designer(reference):
    with pytest.raises(ValueError, match='either a reference'):
        mission.MissionGuidance(_config(), mission.MissionSettings())
    with pytest.raises(ValueError, match='either a reference'):
        mission.MissionGuidance(_config(), mission.MissionSettings(), reference=reference, designer=lambda s, t: None)


def test_the_hold_burns_are_bounded_by_the_propellant_left_after_every_burn_commanded(reference):
    """A servicer whose propellant covers the reference's 738.06 m/s and 0.01 m/s more (the rocket
    equation solved for the propellant): the plan's impulses (fallbacks: the reference's) fit, then
    the first hold burn, which would need some 5 cm/s to take out a 5 cm/s drift, is held to the 0.01 m/s
    left, says so, and the next hold has nothing left."""
    from gnc_core.propulsion import G0, Propulsion
    total = float(np.linalg.norm(reference.impulses.delta_v, axis=1).sum())
    m0, isp = 354.0, 300.0
    propellant = m0 * (1.0 - np.exp(-(total + 0.01) / (isp * G0)))
    config = core.GuidanceConfig(model=ProcessModel('first_order'), horizon_ga=SMALL_GA, final_ga=SMALL_GA,
                                 propulsion=Propulsion(mass_kg=m0, isp_s=isp, propellant_kg=float(propellant)))
    guidance = mission.MissionGuidance(config, mission.MissionSettings(hold_period=300.0), reference=reference)
    t_ns = 0
    while guidance.mode == mission.FLYING:
        t_ns = _ticks_of(guidance.due_ns, t_ns, 20000 * NS)
        decision = guidance.fallback(t_ns, 'no state')
        assert np.array_equal(decision.delta_v, reference.impulses.delta_v[decision.index - 1])
    assert guidance.commanded_delta_v() == pytest.approx(total, rel=1e-12)
    t_ns = _ticks_of(guidance.due_ns, t_ns, 20000 * NS)
    target = reference.target_state(t_ns / NS)
    servicer = target + np.array([0.0, 0.0, 0.0, 0.05, 0.0, 0.0])    # drifting away at 5 cm/s
    hold = guidance.decide(t_ns, servicer, target)
    assert hold.kind == mission.KIND_HOLD and np.linalg.norm(hold.delta_v) == pytest.approx(0.01, rel=1e-6)
    assert 'held to the bound 0.01 m/s' in hold.message and 'propellant left 0.01 m/s' in hold.message, hold.message
    assert hold.bounded and not decision.bounded
    assert guidance.commanded_delta_v() == pytest.approx(total + 0.01, rel=1e-9)
    t_ns = _ticks_of(guidance.due_ns, t_ns + NS, 30000 * NS)
    assert np.linalg.norm(guidance.decide(t_ns, servicer, target).delta_v) == pytest.approx(0.0, abs=1e-9)
