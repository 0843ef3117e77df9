"""The mission manager's phase logic (gnc_mission.phases), no ROS."""

from __future__ import annotations

import math

import pytest

from gnc_mission import phases

NS = 1_000_000_000


def _feed(machine, rates, step_s=0.2):
    changes = []
    for k, rate in enumerate(rates):
        change = machine.on_attitude(round(k * step_s * NS), rate)
        if change is not None:
            changes.append(change)
    return changes


def test_detumble_then_rendezvous_after_the_dwell_and_not_before():
    machine = phases.PhaseMachine(rate_threshold_radps=1e-3, dwell_s=1.0)
    # 0.2 s states: tumbling, below at k = 3 (t = 0.6 s), a spike at k = 5 restarts the dwell, below from k = 6
    rates = [1.0, 0.1, 0.01, 5e-4, 5e-4, 2e-3] + [5e-4] * 10
    changes = _feed(machine, rates)
    assert [c.name for c in changes] == ['detumble', 'rendezvous']
    first, second = changes
    assert first.t_ns == 0 and first.sequence == 0 and first.body_rate_radps == 1.0
    assert 'released tumbling' in first.reason
    # below since t = 1.2 s (k = 6); the dwell of 1 s ends at t = 2.2 s (k = 11)
    assert second.t_ns == round(2.2 * NS) and second.sequence == 1
    assert 'since t = 1.200 s' in second.reason and second.body_rate_radps == 5e-4
    assert machine.phase == phases.RENDEZVOUS


def test_a_nan_rate_counts_as_tumbling():
    machine = phases.PhaseMachine(1e-3, 0.4)
    changes = _feed(machine, [1.0, 5e-4, 5e-4, math.nan, 5e-4, 5e-4, 5e-4])
    assert [c.name for c in changes] == ['detumble', 'rendezvous']
    assert changes[1].t_ns == round(6 * 0.2 * NS)     # the dwell restarted after the NaN at k = 3


def test_guidance_reports_start_the_hold_or_fail_the_mission_only_during_the_rendezvous():
    machine = phases.PhaseMachine(1e-3, 0.0)
    machine.on_attitude(0, 1.0)
    assert machine.on_guidance(5 * NS, 'match', False, '') is None        # still detumbling: ignored
    machine.on_attitude(NS, 1e-4)
    assert machine.phase == phases.RENDEZVOUS
    assert machine.on_guidance(2 * NS, 'tracking', False, '') is None
    hold = machine.on_guidance(9000 * NS, 'match', False, '', predicted_miss_m=12.5)
    assert hold.name == 'hold' and hold.t_ns == 9000 * NS and '12.5 m' in hold.reason and hold.sequence == 2

    failing = phases.PhaseMachine(1e-3, 0.0)
    failing.on_attitude(0, 1e-4)
    failing.on_attitude(NS, 1e-4)
    failed = failing.on_guidance(NS, 'design', True, 'no design within 12000 s')
    assert failed.name == 'failed' and 'no design within 12000 s' in failed.reason
    assert failing.on_attitude(2 * NS, 1e-4) is None                     # failed is final


@pytest.mark.parametrize('threshold, dwell', [(0.0, 1.0), (-1.0, 1.0), (math.nan, 1.0), (1e-3, -1.0),
                                              (1e-3, math.inf)])
def test_bad_settings_are_refused(threshold, dwell):
    with pytest.raises(ValueError):
        phases.PhaseMachine(threshold, dwell)
