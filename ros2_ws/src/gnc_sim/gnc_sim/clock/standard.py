"""The ROS 2 standard ``simulation_interfaces`` on the sim clock: what each call does (no ROS here).

The clock node serves ``/step_simulation``, ``/get_simulation_state`` and
``/set_simulation_state`` with the standard's types; this module maps their requests onto
:class:`gnc_sim.clock.core.ClockCore` and gives the answer as (code, message), with the codes
of the standard's ``Result`` and ``SetSimulationState`` (numbers copied here so that the mapping
is testable without ROS; ``tests/test_simulation_interfaces.py`` checks them against the
generated messages). The semantics are in docs/clock-protocol.md ("Standard simulation control").

States: a paused clock (also before tick 0) is PAUSED, a running one PLAYING, and a clock whose
run has ended (finished or failed) is QUITTING: it publishes no more ticks and exits within a
second, and its services go with it, which is the standard's QUITTING. STOPPED means "paused
and reset to the start, can be played again"; the clock cannot reset a run, so it is never
STOPPED, and asking for STOPPED (or QUITTING) is refused as FEATURE_UNSUPPORTED.
"""

from __future__ import annotations

from dataclasses import dataclass

from .core import ClockCore, format_time

# Absolute names, like the clock's own services; the ones clients of other simulators call.
STEP_SERVICE = '/step_simulation'
GET_STATE_SERVICE = '/get_simulation_state'
SET_STATE_SERVICE = '/set_simulation_state'

# simulation_interfaces/msg/SimulationState
STATE_STOPPED, STATE_PLAYING, STATE_PAUSED, STATE_QUITTING, STATE_NO_WORLD, \
    STATE_LOADING_WORLD = range(6)
STATE_NAMES = ('STATE_STOPPED', 'STATE_PLAYING', 'STATE_PAUSED', 'STATE_QUITTING',
               'STATE_NO_WORLD', 'STATE_LOADING_WORLD')
# simulation_interfaces/msg/Result
FEATURE_UNSUPPORTED, OK, NOT_FOUND, INCORRECT_STATE, OPERATION_FAILED = range(5)
# simulation_interfaces/srv/SetSimulationState (Response)
ALREADY_IN_TARGET_STATE, STATE_TRANSITION_ERROR, INCORRECT_TRANSITION = 101, 102, 103


def state_name(state: int) -> str:
    return STATE_NAMES[state] if 0 <= state < len(STATE_NAMES) else f'state {state}'


def current_state(core: ClockCore) -> tuple[int, str]:
    """GetSimulationState: (state, a line saying where the clock is)."""
    where = f'{core.ticks_published} of {core.config.tick_count} ticks, t={format_time(core.stamp_ns)} s'
    if core.skipped:
        where += f' ({core.skipped} ticks skipped: only the recorder was due at them)'
    if core.ended:
        why = core.error or 'the run finished'
        return STATE_QUITTING, f'{why} ({where}); the clock exits'
    if core.paused:
        return STATE_PAUSED, f'paused ({where})'
    return STATE_PLAYING, f'playing ({where})'


def set_state(core: ClockCore, target: int, now_s: float) -> tuple[int, str]:
    """SetSimulationState: play = /clock/resume, pause = /clock/pause, the rest refused."""
    state, _ = current_state(core)
    if target == state:
        return ALREADY_IN_TARGET_STATE, f'already {state_name(state)}'
    if target in (STATE_STOPPED, STATE_QUITTING, STATE_NO_WORLD, STATE_LOADING_WORLD) or \
            not 0 <= target < len(STATE_NAMES):
        return FEATURE_UNSUPPORTED, _unsupported(target)
    if state == STATE_QUITTING:
        return INCORRECT_TRANSITION, (f'cannot go to {state_name(target)}: the run has ended '
                                      f'({core.error or "finished"})')
    ok, message = core.pause() if target == STATE_PAUSED else core.resume(now_s)
    return (OK if ok else STATE_TRANSITION_ERROR), message


def _unsupported(target: int) -> str:
    if target == STATE_STOPPED:
        return ('STATE_STOPPED (pause and reset to the start) is not supported: the sim clock '
                'cannot reset a run; pause with STATE_PAUSED (a run ends by itself at end_s)')
    if target == STATE_QUITTING:
        return ('STATE_QUITTING is not supported: a run ends by itself at end_s, or when its '
                'orchestrator is interrupted (Ctrl-C on ./gnc run)')
    return f'{state_name(target)} is not supported: the sim clock has no worlds'


@dataclass
class PendingStep:
    """A StepSimulation call being carried out: ticks [first, target) by index."""

    first: int
    target: int

    @property
    def steps(self) -> int:
        return self.target - self.first


def begin_step(core: ClockCore, steps: int) -> tuple[int, str, PendingStep | None]:
    """StepSimulation: queue the steps; (code, message, the step to wait for, None if no wait).

    Only while paused (the standard's StepSimulation: OPERATION_FAILED otherwise). Unlike
    /clock/step, more steps than are left is refused rather than cut short: a standard client
    expects the steps it asked for when the call returns OK.
    """
    if core.ended:
        return OPERATION_FAILED, f'the run has ended ({core.error or "finished"})', None
    if not core.paused:
        return OPERATION_FAILED, ('the simulation is playing: pause it first '
                                  f'({SET_STATE_SERVICE} STATE_PAUSED, or /clock/pause)'), None
    if steps == 0:
        return OK, '0 steps: nothing to do', None
    left = core.config.tick_count - core.next_index - core.step_budget
    if steps > left:
        return OPERATION_FAILED, (f'only {left} steps are left before the end '
                                  f't={format_time(core.config.end_ns)} s, asked for {steps}'), None
    first = core.next_index + core.step_budget
    ok, message, _ = core.step(steps)
    if not ok:    # (not reached: the checks above are core.step's)
        return OPERATION_FAILED, message, None
    return OK, message, PendingStep(first, first + steps)


def step_outcome(core: ClockCore, pending: PendingStep) -> tuple[int, str] | None:
    """StepSimulation's answer once its last tick is published and (lockstep) acknowledged by
    every participant due at it; None while it is still going."""
    reached = core.next_index > pending.target or \
        (core.next_index == pending.target and not core.waiting)
    if reached:
        return OK, f'stepped {pending.steps} ticks to t={format_time(core.stamp_ns)} s'
    if core.error:
        return OPERATION_FAILED, f'stepping failed: {core.error}'
    if core.paused and core.step_budget == 0 and not core.waiting:
        done = max(0, core.next_index - pending.first)
        return OPERATION_FAILED, (f'stepping was cancelled after {done} of {pending.steps} '
                                  'ticks: the clock was resumed and paused again')
    return None
