"""Participant periods in the sim clock's core (gnc_sim.clock.core): no ROS, no processes.

The graph of the mission: a 0.2 s attitude pair (period 0 = every tick, or 0.2 s) beside a 1 s
orbit pair, on a 0.2 s clock. The clock must wait at each tick for exactly the participants due
at it, publish a tick nobody is due at at once, and still time out (naming it) a slow
participant that stops acknowledging.
"""

from __future__ import annotations

import pytest

from gnc_sim.clock import core
from gnc_sim.clock.core import ClockCore, ConfigError, config_from_parameters

NS = core.NS_PER_S
STEP = 200_000_000
# name -> period [ns]: attitude plant and controller every tick, orbit plant and guidance 1 s
PERIODS = {'attitude_plant': 0, 'detumble': STEP, 'orbit_plant': NS, 'guidance': NS}


def make(end_s: float = 3.0, start_s: float = 0.0, names=tuple(PERIODS)) -> ClockCore:
    return ClockCore(config_from_parameters({'mode': 'lockstep', 'step_s': 0.2, 'start_s': start_s,
                                             'end_s': end_s, 'participants': list(names)}))


def ack_due(clock: ClockCore, periods: dict[str, int], t_ns: int) -> list[str]:
    """Every participant due at t_ns acknowledges it with the next_due its period gives; returns
    who was waited for (sorted). Asserts that the last of them completes the tick."""
    due = clock.waiting_for()
    for index, name in enumerate(due):
        result = clock.acknowledge(name, t_ns, core.next_due_ns(t_ns, periods[name]))
        assert result == (core.COMPLETE if index == len(due) - 1 else core.ACCEPTED), name
    return due


def run(clock: ClockCore, periods: dict[str, int]) -> dict[int, list[str]]:
    """A whole lockstep run: tick time -> participants waited for."""
    waited = {}
    while clock.can_publish(0.0):
        t_ns = clock.publish(0.0)
        waited[t_ns] = ack_due(clock, periods, t_ns) if clock.waiting else []
    assert clock.finished and not clock.error
    return waited


def test_next_due_and_is_due_arithmetic_in_integer_ns():
    assert core.next_due_ns(0, NS) == NS
    assert core.next_due_ns(800_000_000, NS) == NS          # 0.8 s -> 1.0 s
    assert core.next_due_ns(NS, NS) == 2 * NS                # due at 1.0 s -> next 2.0 s
    assert core.next_due_ns(1_234_567, 0) == 0               # period 0: "the next tick"
    assert core.is_due(0, NS, first=True) and core.is_due(3 * NS, NS)
    assert not core.is_due(1_200_000_000, NS)
    # start 0.4 s: tick 0 is due (first), then 1.0 s, 2.0 s, ...
    assert core.is_due(400_000_000, NS, first=True) and not core.is_due(400_000_000, NS)
    # 0.1 s as a float accumulates error; the ns arithmetic does not
    assert core.period_ns_from_seconds(0.1) * 10 == NS


def test_the_due_set_is_a_pure_function_of_the_periods():
    ticks = [k * STEP for k in range(11)]
    table = {t: core.due_participants(t, 0, PERIODS) for t in ticks}
    fast = ['attitude_plant', 'detumble']
    assert table[0] == sorted(PERIODS)                       # everyone at tick 0
    assert table[NS] == table[2 * NS] == sorted(PERIODS)
    for t in ticks:
        if t % NS:
            assert table[t] == fast, t


def test_the_clock_waits_at_each_tick_only_for_those_due():
    waited = run(make(end_s=3.0), PERIODS)
    assert sorted(waited) == [k * STEP for k in range(16)]   # every tick published
    for t_ns, names in waited.items():
        assert names == core.due_participants(t_ns, 0, PERIODS), t_ns
    slow_ticks = [t for t, names in waited.items() if 'orbit_plant' in names]
    assert slow_ticks == [0, NS, 2 * NS, 3 * NS]


def test_between_due_ticks_the_slow_participant_is_not_waited_for():
    clock = make()
    clock.publish(0.0)
    ack_due(clock, PERIODS, 0)
    t = clock.publish(0.0)
    assert t == STEP and clock.waiting_for() == ['attitude_plant', 'detumble']
    # the slow pair's silence at 0.2 s does not hold the tick; the fast pair's acks complete it
    ack_due(clock, PERIODS, t)
    assert clock.can_publish(0.0)
    assert clock.check_timeout(100.0) is None                # nothing owed at 0.2 s


def test_a_tick_nobody_is_due_at_goes_out_at_once_and_can_end_the_run():
    periods = {'orbit_plant': NS, 'guidance': NS}
    clock = make(end_s=1.4, names=periods)
    waited = run(clock, periods)
    assert [t for t, names in waited.items() if names] == [0, NS]
    assert waited[1_400_000_000] == [] and clock.finished    # the last tick: nobody due


def test_old_acks_without_next_due_mean_every_tick():
    clock = make(end_s=1.0)
    run(clock, dict.fromkeys(PERIODS, 0))                    # next_due 0: waited for every tick
    assert clock.ticks_published == 6


def test_a_stalled_slow_participant_is_timed_out_and_named():
    clock = make()
    for _ in range(5):                                       # ticks 0 .. 0.8 s
        t = clock.publish(0.0)
        ack_due(clock, PERIODS, t)
    t = clock.publish(10.0)                                  # 1.0 s: the slow pair is due
    assert t == NS and clock.waiting_for() == sorted(PERIODS)
    for name in ('attitude_plant', 'detumble', 'guidance'):
        clock.acknowledge(name, t, core.next_due_ns(t, PERIODS[name]))
    assert clock.waiting_for() == ['orbit_plant']
    assert clock.should_resend(10.3)                          # resends go to the one owed
    error = clock.check_timeout(10.0 + clock.config.ack_timeout_s + 0.1)
    assert error == ("participant 'orbit_plant' did not acknowledge tick t=1.000000000 s within "
                     '10.0 s')
    assert clock.ended and not clock.can_publish(30.0)


def test_pause_and_step_count_ticks_with_nobody_due():
    periods = {'orbit_plant': NS}
    clock = ClockCore(config_from_parameters({'mode': 'lockstep', 'step_s': 0.2, 'end_s': 3.0,
                                              'participants': ['orbit_plant'],
                                              'start_paused': True}))
    assert clock.step(3)[0]
    published = []
    while clock.can_publish(0.0):
        published.append(clock.publish(0.0))
        if clock.waiting:
            ack_due(clock, periods, published[-1])
    assert published == [0, STEP, 2 * STEP] and clock.paused


@pytest.mark.parametrize('next_due, words', [
    (300_000_000, 'which is no tick'),                       # period 0.3 s on a 0.2 s clock
    (1_100_000_000, 'which is no tick'),
])
def test_a_bad_period_ends_the_run_naming_participant_and_parameter(next_due, words):
    clock = make()
    clock.publish(0.0)
    for name in ('attitude_plant', 'detumble', 'guidance'):
        clock.acknowledge(name, 0, core.next_due_ns(0, PERIODS[name]))
    assert clock.acknowledge('orbit_plant', 0, next_due) == core.BAD_PERIOD
    assert clock.error.startswith("participant 'orbit_plant': parameter 'lockstep_period_s' must "
                                  "be 0 or a whole multiple of the clock's step_s = 0.200000000 s")
    assert words in clock.error and clock.ended and not clock.can_publish(0.0)


@pytest.mark.parametrize('period_s, start_s, words', [
    (0.3, 0.0, "whole multiple of the clock's step_s = 0.200000000 s, got 0.300000000 s"),
    (1.0, 0.1, 'needs start_s (0.100000000 s) to be a whole number of steps'),
    (-0.2, 0.0, 'must be >= 0'),
    (1e-10, 0.0, 'not a whole number of nanoseconds'),
    (float('nan'), 0.0, 'finite'),
])
def test_the_static_period_check_names_the_parameter(period_s, start_s, words):
    config = config_from_parameters({'mode': 'lockstep', 'step_s': 0.2, 'start_s': start_s,
                                     'end_s': start_s + 2.0, 'participants': ['orbit_plant']})
    with pytest.raises(ConfigError) as info:
        core.check_period('orbit_plant', period_s, config)
    assert info.value.parameter == 'lockstep_period_s' and words in str(info.value)
    assert str(info.value).startswith("parameter 'lockstep_period_s': ")
    assert str(info.value).endswith("(participant 'orbit_plant')")


def test_good_periods_pass_the_static_check():
    config = make().config
    assert core.check_period('orbit_plant', 1.0, config) == NS
    assert core.check_period('attitude_plant', 0.0, config) == 0
    assert core.check_period('detumble', 0.2, config) == STEP


# --- followers: the ticks only the recorder would be due at are not published ----------------

def run_with_follower(clock: ClockCore, periods: dict[str, int], follower: str) -> dict[int, list[str]]:
    """A whole run in which ``follower`` acknowledges with FOLLOW_NS; tick time -> who was waited for."""
    waited = {}
    while clock.can_publish(0.0):
        t_ns = clock.publish(0.0)
        due = clock.waiting_for()
        for index, name in enumerate(due):
            next_due = core.FOLLOW_NS if name == follower else core.next_due_ns(t_ns, periods[name])
            result = clock.acknowledge(name, t_ns, next_due)
            assert result == (core.COMPLETE if index == len(due) - 1 else core.ACCEPTED), name
        waited[t_ns] = due
    assert clock.finished and not clock.error
    return waited


def test_a_clock_skips_the_ticks_only_a_follower_is_due_at():
    """Loops at 1 s on a 0.2 s clock with the recorder following: ticks 0, 1, 2, 3 s and the end
    (3.2 s is the last tick: it always goes out) and nothing in between, every one with the
    recorder waited for; with a 0.2 s participant in the graph nothing is skipped."""
    periods = {'orbit_plant': NS, 'guidance': NS, 'recorder': 0}
    clock = make(end_s=3.2, names=tuple(periods))
    waited = run_with_follower(clock, periods, 'recorder')
    assert list(waited) == [0, NS, 2 * NS, 3 * NS, 3_200_000_000]
    assert all('recorder' in names for names in waited.values())
    assert waited[NS] == ['guidance', 'orbit_plant', 'recorder'] and waited[3_200_000_000] == ['recorder']
    assert clock.ticks_published == 5 and clock.skipped == 12
    assert clock.skipped + clock.ticks_published == clock.config.tick_count
    with_fast = {**periods, 'attitude_plant': STEP}
    clock = make(end_s=3.2, names=tuple(with_fast))
    assert len(run_with_follower(clock, with_fast, 'recorder')) == clock.config.tick_count
    assert clock.skipped == 0


def test_a_follower_alone_gets_every_tick_and_a_paused_step_is_one_tick():
    clock = make(end_s=1.0, names=('recorder',))
    assert len(run_with_follower(clock, {'recorder': 0}, 'recorder')) == clock.config.tick_count
    periods = {'orbit_plant': NS, 'recorder': 0}
    clock = make(end_s=3.0, names=tuple(periods))
    clock.publish(0.0)
    clock.acknowledge('orbit_plant', 0, NS)
    clock.acknowledge('recorder', 0, core.FOLLOW_NS)
    clock.pause()
    assert clock.step(1)[0]
    assert clock.publish(0.0) == STEP                  # stepping: the next tick, not the next due one
    assert clock.acknowledge('recorder', STEP, core.FOLLOW_NS) == core.COMPLETE
    clock.resume(0.0)
    assert clock.publish(0.0) == NS                    # running again: on to the next due tick
