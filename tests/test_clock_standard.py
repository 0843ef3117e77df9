"""The standard simulation_interfaces calls mapped onto the clock's core (gnc_sim.clock.standard)
and the stall rule around pauses (supervise.last_progress): no ROS, no processes."""

from __future__ import annotations

from gnc_sim.clock import standard
from gnc_sim.clock.core import COMPLETE, ClockCore, config_from_parameters
from gnc_sim.orchestrator import supervise

STEP_NS = 100_000_000


def paused_clock(end_s: float = 1.0) -> ClockCore:
    return ClockCore(config_from_parameters({
        'mode': 'lockstep', 'step_s': 0.1, 'end_s': end_s, 'participants': ['plant'],
        'start_paused': True}))


def publish_and_ack(clock: ClockCore) -> int:
    """Publish the next tick the clock lets out and acknowledge it as the only participant."""
    t_ns = clock.publish(0.0)
    assert clock.acknowledge('plant', t_ns) == COMPLETE
    return t_ns


def test_state_follows_the_clock_paused_playing_quitting():
    clock = paused_clock(end_s=0.1)
    assert standard.current_state(clock)[0] == standard.STATE_PAUSED   # before tick 0 too
    clock.resume(0.0)
    assert standard.current_state(clock)[0] == standard.STATE_PLAYING
    publish_and_ack(clock)
    publish_and_ack(clock)                      # the last tick: the run is over
    state, message = standard.current_state(clock)
    assert state == standard.STATE_QUITTING and 'finished' in message


def test_set_state_play_and_pause_with_the_standard_codes():
    clock = paused_clock()
    assert standard.set_state(clock, standard.STATE_PAUSED, 0.0)[0] == \
        standard.ALREADY_IN_TARGET_STATE
    assert standard.set_state(clock, standard.STATE_PLAYING, 0.0) == \
        (standard.OK, 'resumed at t=0.000000000 s')
    assert not clock.paused
    assert standard.set_state(clock, standard.STATE_PLAYING, 0.0)[0] == \
        standard.ALREADY_IN_TARGET_STATE
    assert standard.set_state(clock, standard.STATE_PAUSED, 0.0)[0] == standard.OK
    assert clock.paused


def test_stop_quit_and_worlds_are_refused_as_unsupported():
    clock = paused_clock()
    for target in (standard.STATE_STOPPED, standard.STATE_QUITTING, standard.STATE_NO_WORLD,
                   standard.STATE_LOADING_WORLD, 9):
        code, message = standard.set_state(clock, target, 0.0)
        assert code == standard.FEATURE_UNSUPPORTED, target
        assert 'not supported' in message
    assert clock.paused and not clock.ended                  # nothing changed
    assert 'cannot reset' in standard.set_state(clock, standard.STATE_STOPPED, 0.0)[1]


def test_an_ended_run_cannot_be_played_again():
    clock = paused_clock(end_s=0.1)
    clock.resume(0.0)
    publish_and_ack(clock)
    publish_and_ack(clock)
    code, message = standard.set_state(clock, standard.STATE_PAUSED, 0.0)
    assert code == standard.INCORRECT_TRANSITION and 'ended' in message


def test_step_waits_until_its_last_tick_is_acknowledged():
    clock = paused_clock()
    code, _, pending = standard.begin_step(clock, 3)
    assert code == standard.OK and (pending.first, pending.target) == (0, 3)
    publish_and_ack(clock)
    publish_and_ack(clock)
    assert standard.step_outcome(clock, pending) is None    # two of three
    t_ns = clock.publish(0.0)
    assert standard.step_outcome(clock, pending) is None    # the third is not acknowledged yet
    assert not clock.can_publish(0.0)
    clock.acknowledge('plant', t_ns)
    assert standard.step_outcome(clock, pending) == \
        (standard.OK, 'stepped 3 ticks to t=0.200000000 s')
    assert clock.paused and not clock.can_publish(0.0)      # paused again


def test_step_refusals_use_the_standard_codes():
    clock = paused_clock(end_s=0.2)                          # 3 ticks in all
    code, message, pending = standard.begin_step(clock, 4)
    assert (code, pending) == (standard.OPERATION_FAILED, None)
    assert 'only 3 steps are left' in message                # not cut short as /clock/step is
    assert standard.begin_step(clock, 0)[::2] == (standard.OK, None)
    clock.resume(0.0)
    code, message, pending = standard.begin_step(clock, 1)
    assert (code, pending) == (standard.OPERATION_FAILED, None)
    assert 'playing: pause it first' in message


def test_a_step_cancelled_by_resume_and_pause_is_answered_as_failed():
    clock = paused_clock()
    pending = standard.begin_step(clock, 3)[2]
    publish_and_ack(clock)
    clock.resume(0.0)
    clock.pause()                                            # the step budget is gone
    code, message = standard.step_outcome(clock, pending)
    assert code == standard.OPERATION_FAILED and 'after 1 of 3 ticks' in message


def test_time_spent_paused_is_no_stall():
    # Ticks stopped at 10 s, the clock said "paused" until 100 s, then resumed: at 101 s the
    # run has been without progress for 1 s, not 91 s.
    assert supervise.last_progress(10.0, 5.0, 100.0, 101.0) == 100.0
    assert supervise.last_progress(10.0, 5.0, None, 101.0) == 10.0
    assert supervise.last_progress(None, None, None, 7.0) == 7.0
