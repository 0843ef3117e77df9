"""The sim clock's functional core (gnc_sim.clock.core): no ROS, no processes."""

from __future__ import annotations

import math

import pytest

from gnc_sim.clock import core
from gnc_sim.clock.core import ClockCore, ConfigError, config_from_parameters

LOCKSTEP = {'mode': 'lockstep', 'step_s': 0.1, 'start_s': 0.0, 'end_s': 1.0,
            'participants': ['plant', 'controller']}


def make(**overrides) -> core.ClockConfig:
    return config_from_parameters({**LOCKSTEP, **overrides})


def test_tick_times_are_exact_integer_nanoseconds():
    cfg = make(step_s=0.1, start_s=0.0, end_s=100000.0)
    assert cfg.step_ns == 100_000_000
    assert cfg.tick_count == 1_000_001          # tick 0 is the start, the last one the end
    assert cfg.time_ns(cfg.last_index) == 100_000 * core.NS_PER_S
    # No float accumulation: a million additions of 0.1 s drift; integer ns do not.
    drifted = 0.0
    for _ in range(1_000_000):
        drifted += 0.1
    assert drifted != 100000.0
    assert cfg.time_ns(123_457) == 12_345_700_000_000


def test_seconds_to_ns_is_exact_for_written_decimals():
    assert core.seconds_to_ns('step_s', 0.1) == 100_000_000
    assert core.seconds_to_ns('step_s', 0.001) == 1_000_000
    assert core.seconds_to_ns('start_s', 12.3) == 12_300_000_000
    assert core.seconds_to_ns('step_s', 1) == core.NS_PER_S
    assert core.format_time(12_300_000_000) == '12.300000000'
    assert core.format_time(7) == '0.000000007'


@pytest.mark.parametrize('overrides, parameter, words', [
    ({'end_s': 0.0}, 'end_s', 'must be > start_s'),
    ({'start_s': 2.0, 'end_s': 1.0}, 'end_s', 'must be > start_s'),
    ({'step_s': 0.0}, 'step_s', 'must be > 0'),
    ({'step_s': -0.1}, 'step_s', 'must be > 0'),
    ({'step_s': 1e-10}, 'step_s', 'not a whole number of nanoseconds'),
    ({'step_s': math.nan}, 'step_s', 'finite'),
    ({'end_s': math.nan}, 'end_s', 'finite'),
    ({'end_s': math.inf}, 'end_s', 'finite'),
    ({'end_s': None}, 'end_s', 'required'),
    ({'end_s': 1.05}, 'end_s', 'not a whole number of steps'),
    ({'start_s': -1.0}, 'start_s', '>= 0'),
    ({'mode': 'warp'}, 'mode', "unknown mode 'warp'"),
    ({'participants': []}, 'participants', 'at least one participant'),
    ({'participants': ['plant', 'plant']}, 'participants', "'plant' more than once"),
    ({'participants': ['plant', '']}, 'participants', 'empty name'),
    ({'participants': 'plant'}, 'participants', 'list of participant names'),
    ({'real_time_factor': 0.0}, 'real_time_factor', 'must be > 0'),
    ({'ack_timeout_s': -1.0}, 'ack_timeout_s', 'must be > 0'),
    ({'step_s': 'fast'}, 'step_s', 'must be a number'),
    ({'end_s': True}, 'end_s', 'must be a number'),
    ({'start_paused': 'yes'}, 'start_paused', 'true or false'),
])
def test_bad_parameters_are_refused_naming_the_parameter(overrides, parameter, words):
    with pytest.raises(ConfigError) as err:
        make(**overrides)
    assert err.value.parameter == parameter
    assert f"parameter '{parameter}'" in str(err.value) and words in str(err.value)


def test_paced_and_fast_need_no_participants():
    assert make(mode='paced', participants=[]).participants == ()
    assert make(mode='fast', participants=None).participants == ()


def test_end_not_on_a_step_suggests_the_neighbours():
    with pytest.raises(ConfigError, match=r'end_s = 1\.000000000 or 1\.100000000'):
        make(end_s=1.05)


def run_lockstep(clock: ClockCore, now: float = 0.0) -> list[int]:
    """Publish and acknowledge every tick; the times published."""
    times = []
    while clock.can_publish(now):
        t = clock.publish(now)
        times.append(t)
        results = [clock.acknowledge(p, t) for p in clock.config.participants]
        assert results[-1] == core.COMPLETE and set(results[:-1]) <= {core.ACCEPTED}
    return times


def test_lockstep_publishes_n_plus_one_ticks_each_after_all_acks():
    clock = ClockCore(make())
    assert clock.can_publish(0.0)
    t0 = clock.publish(0.0)
    assert t0 == 0 and not clock.can_publish(0.0)       # waits for both
    assert clock.acknowledge('plant', 0) == core.ACCEPTED
    assert not clock.can_publish(0.0) and clock.waiting_for() == ['controller']
    assert clock.acknowledge('plant', 0) == core.DUPLICATE
    assert clock.acknowledge('controller', 0) == core.COMPLETE
    times = [t0] + run_lockstep(clock)
    assert times == [k * 100_000_000 for k in range(11)]
    assert clock.finished and not clock.can_publish(0.0)


def test_acks_for_other_ticks_and_strangers_do_not_count():
    clock = ClockCore(make())
    assert clock.acknowledge('plant', 0) == core.FUTURE      # nothing published yet
    clock.publish(0.0)
    clock.acknowledge('plant', 0)
    clock.acknowledge('controller', 0)
    clock.publish(0.0)
    assert clock.acknowledge('plant', 0) == core.STALE
    assert clock.acknowledge('plant', 200_000_000) == core.FUTURE
    assert clock.acknowledge('intruder', 100_000_000) == core.UNKNOWN
    assert clock.waiting_for() == ['controller', 'plant']


def test_timeout_names_the_participant_and_the_tick():
    clock = ClockCore(make(ack_timeout_s=10.0, startup_timeout_s=30.0))
    clock.publish(0.0)
    assert clock.check_timeout(29.0) is None              # tick 0: start-up allowance
    for p in ('plant', 'controller'):
        clock.acknowledge(p, 0)
    clock.publish(100.0)
    clock.acknowledge('plant', 100_000_000)
    assert clock.check_timeout(110.0) is None
    error = clock.check_timeout(110.5)
    assert error == ("participant 'controller' did not acknowledge tick t=0.100000000 s "
                     'within 10.0 s')
    assert clock.error == error and clock.ended and not clock.can_publish(200.0)
    assert clock.acknowledge('controller', 100_000_000) == core.IGNORED


def _at_tick_one(**overrides) -> ClockCore:
    """A clock whose tick 1 (t = 0.1 s) is out, after plant and controller acknowledged tick 0."""
    clock = ClockCore(make(ack_timeout_s=2.0, **overrides))
    clock.publish(0.0)
    for p in ('plant', 'controller'):
        clock.acknowledge(p, 0)
    clock.publish(1.0)
    return clock


def test_a_participant_parked_on_the_late_ones_data_is_not_named_late():
    # The plant is stopped (no note); the controller parked at t = 0.1 s on the state of 0.1 s.
    clock = _at_tick_one()
    assert clock.note_parked('controller', 100_000_000, 100_000_000)
    error = clock.check_timeout(3.5)
    assert error == ("participant 'plant' did not acknowledge tick t=0.100000000 s within 2.0 s;"
                     " 'controller' (an input stamped t=0.100000000 s) waits for it, parked")
    assert clock.late == ['plant'] and clock.waiting_for() == ['controller', 'plant']


def test_a_participant_parked_on_an_earlier_ticks_input_is_late_itself():
    # Both parked: the plant on the command of t = 0 (sent before the controller acknowledged
    # tick 0, so the plant is the one not processing), the controller on the state of t = 0.1.
    clock = _at_tick_one()
    clock.note_parked('plant', 100_000_000, 0)
    clock.note_parked('controller', 100_000_000, 100_000_000)
    clock.check_timeout(3.5)
    assert clock.late == ['plant']


def test_when_everyone_overdue_is_parked_all_are_named():
    clock = _at_tick_one()
    clock.note_parked('plant', 100_000_000, 100_000_000)
    clock.note_parked('controller', 100_000_000, 100_000_000)
    error = clock.check_timeout(3.5)
    assert clock.late == ['controller', 'plant']
    assert error == ("participants 'controller', 'plant' did not acknowledge tick "
                     't=0.100000000 s within 2.0 s')


def test_parked_notes_of_other_ticks_and_names_do_not_excuse():
    clock = _at_tick_one()
    assert clock.note_parked('controller', 0, 0)             # an old tick: not this one
    assert not clock.note_parked('intruder', 100_000_000, 100_000_000)
    assert not clock.note_parked('plant', 200_000_000, 200_000_000)   # not published yet
    clock.check_timeout(3.5)
    assert clock.late == ['controller', 'plant']
    assert core.late_participants({'plant'}, 5, {}) == (['plant'], {})


def test_a_participant_parked_on_an_input_already_published_is_late_itself():
    # The mission's case: the attitude plant parked on the orbit plant's state of the tick, and
    # was stopped after the orbit plant had published it and acknowledged; the controller and the
    # manager parked on the attitude plant's state. Without the topics every overdue participant
    # would be excused (and all named); with them the stopped plant alone is late.
    clock = ClockCore(make(participants=['orbit', 'plant', 'controller', 'manager'], ack_timeout_s=2.0))
    clock.publish(0.0)
    for p in ('orbit', 'plant', 'controller', 'manager'):
        clock.acknowledge(p, 0)
    clock.publish(1.0)
    clock.acknowledge('orbit', 100_000_000)
    clock.note_parked('plant', 100_000_000, 100_000_000, ['/servicer/orbit_state'])
    for p in ('controller', 'manager'):
        clock.note_parked(p, 100_000_000, 100_000_000, ['/attitude/state'])
    publishers = {'/servicer/orbit_state': ['orbit'], '/attitude/state': ['plant']}
    asked = []

    def producers(topic):
        asked.append(topic)
        return publishers.get(topic)
    assert clock.check_timeout(2.5, producers) is None and not asked   # asked only at a timeout
    error = clock.check_timeout(3.5, producers)
    assert clock.late == ['plant'], error
    assert error == ("participant 'plant' did not acknowledge tick t=0.100000000 s within 2.0 s; "
                     "'controller' (an input stamped t=0.100000000 s), 'manager' (an input stamped "
                     't=0.100000000 s) wait for it, parked')
    # the same notes without a graph to ask: nobody singled out on a guess
    assert core.late_participants(clock.waiting, 100_000_000, clock.parked)[0] == \
        ['controller', 'manager', 'plant']


def test_a_parked_participant_is_excused_while_one_of_its_producers_is_overdue():
    notes = {'plant': core.ParkedNote(5, 5, ('/orbit',)),
             'controller': core.ParkedNote(5, 5, ('/state', '/field'))}
    publishers = {'/orbit': {'orbit'}, '/state': {'plant'}, '/field': {'sensor'}}.get
    # the orbit plant overdue: it is late, both parked ones wait (the controller through the plant)
    assert core.late_participants({'orbit', 'plant', 'controller'}, 5, notes, publishers) == \
        (['orbit'], {'controller': 5, 'plant': 5})
    # a topic nobody known publishes, or a producer that is the participant itself: unknown,
    # the note excuses as without topics
    odd = {'controller': core.ParkedNote(5, 5, ('/nobody',)), 'plant': core.ParkedNote(5, 5, ('/state',))}
    assert core.late_participants({'controller', 'plant', 'x'}, 5, odd, publishers) == \
        (['x'], {'controller': 5, 'plant': 5})
    # a note of an earlier tick's input stays late whatever its producers
    early = {'plant': core.ParkedNote(5, 4, ('/cmd',))}
    assert core.late_participants({'plant', 'controller'}, 5, early, {'/cmd': ['controller']}.get)[0] == \
        ['controller', 'plant']


def test_a_newer_parked_note_of_the_same_tick_replaces_the_first():
    clock = _at_tick_one()
    clock.note_parked('plant', 100_000_000, 100_000_000, ['/orbit'])
    clock.note_parked('plant', 100_000_000, 0, ['/command'])      # the orbit state came
    assert clock.parked['plant'] == core.ParkedNote(100_000_000, 0, ('/command',))
    clock.note_parked('plant', 0, 0, ['/old'])                      # an older tick's: kept out
    assert clock.parked['plant'].topics == ('/command',)


def test_several_overdue_participants_are_all_named():
    clock = ClockCore(make(startup_timeout_s=5.0))
    clock.publish(0.0)
    assert clock.check_timeout(6.0) == ("participants 'controller', 'plant' did not "
                                        'acknowledge tick t=0.000000000 s within 5.0 s')


def test_the_waiting_tick_is_resent_periodically():
    clock = ClockCore(make())
    clock.publish(0.0)
    assert not clock.should_resend(0.1)
    assert clock.should_resend(0.25)
    assert not clock.should_resend(0.3)
    assert clock.should_resend(0.5)
    for p in ('plant', 'controller'):
        clock.acknowledge(p, 0)
    assert not clock.should_resend(10.0)


def test_pause_step_resume():
    clock = ClockCore(make(start_paused=True))
    assert clock.paused and not clock.can_publish(0.0)
    ok, message, target = clock.step(3)
    assert ok and target == 200_000_000 and 'to t=0.200000000 s' in message
    assert run_lockstep(clock) == [0, 100_000_000, 200_000_000]
    assert clock.paused and not clock.can_publish(0.0)
    assert clock.pause() == (True, 'already paused at t=0.200000000 s')
    ok, message = clock.resume(0.0)
    assert ok and message == 'resumed at t=0.200000000 s'
    assert clock.step(1)[0] is False                      # running: pause first
    assert clock.pause()[0] and clock.paused
    assert clock.step(0)[0] is False
    ok, message, target = clock.step(100)                 # only 8 left
    assert ok and target == core.NS_PER_S and 'only 8 left' in message
    assert len(run_lockstep(clock)) == 8 and clock.finished
    assert clock.pause()[0] is False and clock.resume(0.0)[0] is False


def test_paced_mode_follows_the_real_time_factor():
    clock = ClockCore(make(mode='paced', participants=[], real_time_factor=2.0))
    due = []
    now = 100.0
    while not clock.finished:
        if clock.can_publish(now):
            due.append((clock.publish(now), now))
        now = round(now + 0.01, 6)
    assert [t for t, _ in due] == [k * 100_000_000 for k in range(11)]
    walls = [w for _, w in due]
    assert walls[0] == 100.0 and walls[-1] == pytest.approx(100.5, abs=0.011)


def test_paced_mode_rebases_after_pause_and_after_a_stall():
    clock = ClockCore(make(mode='paced', participants=[], real_time_factor=1.0))
    clock.publish(0.0)
    clock.pause()
    clock.resume(50.0)
    assert clock.can_publish(50.0)                        # due at once, not 50 ticks of backlog
    clock.publish(50.0)
    assert not clock.can_publish(50.05) and clock.can_publish(50.1)
    assert clock.can_publish(60.0)                        # 10 s behind: re-based, one tick due
    clock.publish(60.0)
    assert not clock.can_publish(60.05)


def test_fast_mode_needs_no_acks_and_finishes_after_the_last_tick():
    clock = ClockCore(make(mode='fast', participants=[]))
    times = []
    while clock.can_publish(0.0):
        times.append(clock.publish(0.0))
    assert len(times) == 11 and clock.finished
    assert clock.acknowledge('plant', 0) == core.IGNORED


def test_ack_senders_name_the_node_that_speaks_for_a_participant():
    """Each participant's acks are taken from the node of its name, unless ack_senders names
    another ('participant=node', '*' for any sender), or '*' alone opens them all."""
    plain = make()
    assert plain.ack_sender('plant') == 'plant' and plain.ack_sender('controller') == 'controller'
    renamed = make(ack_senders=['plant=demo_plant', 'controller=*'])
    assert renamed.ack_sender('plant') == 'demo_plant' and renamed.ack_sender('controller') == '*'
    opened = make(ack_senders=['*'])
    assert opened.ack_sender('plant') == opened.ack_sender('controller') == '*'
    for bad, why in ((['plant'], "is not 'participant=node'"), (['plant='], "is not 'participant=node'"),
                     (['robot=x'], "names 'robot', which is not among the participants"),
                     (['plant=a', 'plant=b'], "names participant 'plant' twice"),
                     ('plant=a', "must be a list")):
        with pytest.raises(ConfigError, match="parameter 'ack_senders'") as error:
            make(ack_senders=bad)
        assert why in str(error.value)
