"""gnc_core.detumble.sampled.ControlSchedule: the control instants when the period changes once
(the mission leaving its detumble phase), the rule the attitude plant and the controller share.
Checked against an enumeration of the instants written out from the definition (every multiple
of the old period before the switch, every multiple of the new one from it on). No ROS.
"""

from __future__ import annotations

import pytest

from gnc_core.detumble.sampled import ControlSchedule

S = 1_000_000_000
STEP = S // 5                 # a 0.2 s clock


def instants(schedule: ControlSchedule, end_ns: int) -> list[int]:
    return [t for t in range(0, end_ns + 1, STEP) if schedule.is_control_instant(t)]


def test_without_a_decision_the_old_period_holds():
    schedule = ControlSchedule(STEP, 5 * S)
    assert instants(schedule, 3 * S) == list(range(0, 3 * S + 1, STEP))
    assert schedule.next_instant(S) == S + STEP


@pytest.mark.parametrize('decided_s, switch_s', [(3.0, 5.0), (4.8, 5.0), (5.0, 10.0), (0.0, 5.0)])
def test_the_switch_is_the_first_multiple_of_the_new_period_after_the_decision(decided_s, switch_s):
    schedule = ControlSchedule(STEP, 5 * S)
    assert schedule.switch_after(round(decided_s * S)) == round(switch_s * S)
    switch = round(switch_s * S)
    expected = list(range(0, switch, STEP)) + list(range(switch, 30 * S + 1, 5 * S))
    assert instants(schedule, 30 * S) == expected
    # next_instant walks the same list
    walked, t = [0], 0
    while (t := schedule.next_instant(t)) <= 30 * S:
        walked.append(t)
    assert walked == expected


def test_a_second_decision_keeps_the_first_switch_and_no_change_means_none():
    schedule = ControlSchedule(STEP, 5 * S)
    first = schedule.switch_after(2 * S)
    assert schedule.switch_after(7 * S) == first == 5 * S
    unchanged = ControlSchedule(STEP, 0)
    assert unchanged.switch_after(2 * S) is None and unchanged.period_at(10 * S) == STEP


def test_from_every_state_to_a_period():
    schedule = ControlSchedule(0, S)       # period 0: every state is a control instant
    assert schedule.is_control_instant(S // 7) and schedule.next_instant(S // 7) is None
    schedule.switch_after(S // 2)
    assert schedule.next_instant(S // 7) == S            # the switch itself
    assert not schedule.is_control_instant(S + STEP) and schedule.is_control_instant(2 * S)


def test_a_new_period_that_is_no_multiple_of_the_old_is_refused():
    with pytest.raises(ValueError, match='whole multiple'):
        ControlSchedule(2 * STEP, 3 * STEP)
    with pytest.raises(ValueError, match='>= 0'):
        ControlSchedule(STEP, -S)
