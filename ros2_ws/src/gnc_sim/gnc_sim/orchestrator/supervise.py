"""Deciding how a run ends, from what the orchestrator observes (functional core, no rclpy).

The orchestrator's loop gathers an :class:`Observation` every turn and asks :func:`verdict`;
``None`` means: keep going. The first failure wins, in this order: an interrupt (Ctrl-C or
SIGTERM), a node that exited early, the clock's own report of a lockstep timeout, the clock
exiting with an error, then a run that stopped making progress.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

# Failure kinds, as written to results.json (failure.kind).
INTERRUPTED = 'interrupted'
NODE_EXIT = 'node_exit'
ACK_TIMEOUT = 'ack_timeout'
CLOCK_ERROR = 'clock_error'
STALL = 'stall'
STARTUP = 'startup'
NODE_ERROR = 'node_error'
FIGURES = 'figures'
# The clock's exit code for a lockstep acknowledgement timeout (docs/clock-protocol.md).
CLOCK_TIMEOUT_EXIT = 3
# The clock publishes its status about every 0.5 s; older than this, the clock itself is stuck.
STATUS_STALE_S = 1.2


@dataclass(frozen=True)
class Outcome:
    """How a run ended; ``culprit`` names a node, several (comma-separated) or a signal."""

    ok: bool
    culprit: str = ''
    reason: str = ''
    kind: str = ''
    log_node: str | None = None

    @staticmethod
    def success() -> 'Outcome':
        return Outcome(ok=True)


@dataclass
class Observation:
    """One look at the run; times are monotonic wall seconds."""

    now: float
    clock: str
    sim_time_s: float | None
    exits: list[tuple[str, str]] = field(default_factory=list)  # (node, 'code 7'), in order
    clock_exit: str | None = None       # 'code 3' once the clock process ended
    clock_exit_code: int | None = None
    status: dict[str, Any] | None = None  # latest ClockStatus as plain data
    interrupted: str | None = None        # 'SIGINT' / 'SIGTERM'
    last_progress: float = 0.0            # when the last tick (or the clock's start) was seen
    stall_timeout_s: float = 15.0
    status_grace_over: bool = True        # the clock ended long enough ago for its last status
    status_age_s: float | None = None     # wall seconds since the last status arrived


def at_sim_time(sim_time_s: float | None) -> str:
    return 'before the first tick' if sim_time_s is None else f'at sim time {sim_time_s:.3f} s'


def verdict(obs: Observation) -> Outcome | None:
    """The run's outcome, or None while it should go on."""
    when = at_sim_time(obs.sim_time_s)
    if obs.interrupted:
        return Outcome(False, obs.interrupted, f'interrupted by {obs.interrupted} {when}',
                       INTERRUPTED)
    if obs.exits:
        node, how = obs.exits[0]
        return Outcome(False, node, f"node '{node}' exited with {how} {when}", NODE_EXIT, node)
    reported = _clock_report(obs, when)
    if reported is not None:
        return reported
    status = obs.status or {}
    if status.get('finished'):
        return Outcome.success()
    if obs.clock_exit is not None:
        if obs.clock_exit_code == 0:
            return Outcome.success()
        if not obs.status_grace_over:
            return None
        return Outcome(False, obs.clock, f"node '{obs.clock}' exited with {obs.clock_exit} "
                       f'{when}', CLOCK_ERROR, obs.clock)
    return _stall(obs, status, when)


def _clock_report(obs: Observation, when: str) -> Outcome | None:
    """The clock's final status carries the error (e.g. a participant that did not ack)."""
    status = obs.status or {}
    error = status.get('error') or ''
    # The clock names the late ones (not those parked waiting for their data) in ``late``.
    waiting = [w for w in status.get('late') or status.get('waiting_for') or [] if w]
    timed_out = obs.clock_exit_code == CLOCK_TIMEOUT_EXIT
    if not error and not (timed_out and obs.status_grace_over):
        return None
    if not error:
        error = f"clock exited with code {CLOCK_TIMEOUT_EXIT} (lockstep acknowledgement timeout)"
    culprit = ', '.join(waiting) if waiting else obs.clock
    kind = ACK_TIMEOUT if waiting or timed_out else CLOCK_ERROR
    return Outcome(False, culprit, f'{error} ({when})', kind, waiting[0] if waiting else obs.clock)


def _stall(obs: Observation, status: dict[str, Any], when: str) -> Outcome | None:
    if status.get('paused'):
        return None
    idle_s = obs.now - obs.last_progress
    if idle_s <= obs.stall_timeout_s:
        return None
    waiting = [w for w in status.get('waiting_for') or [] if w]
    if obs.status_age_s is None or obs.status_age_s > STATUS_STALE_S:
        detail = ('; the clock sent no status' if obs.status_age_s is None else
                  f'; the clock sent no status for {obs.status_age_s:.1f} s')
        return Outcome(False, obs.clock, f'the run made no progress for {idle_s:.1f} s {when}'
                       f'{detail}', STALL, obs.clock)
    culprit = ', '.join(waiting) if waiting else obs.clock
    detail = f" (clock waiting for: {', '.join(waiting)})" if waiting else ''
    return Outcome(False, culprit, f'the run made no progress for {idle_s:.1f} s {when}{detail}',
                   STALL, waiting[0] if waiting else obs.clock)


def last_progress(last_tick: float | None, clock_started: float | None,
                  paused_seen: float | None, now: float) -> float:
    """When the run last made progress, for the stall check: the newest of the last tick, the
    clock's start and the last status that said "paused" (``now`` if none of them yet).

    A paused clock is not a stall, and nor is the moment after a resume: the status saying
    "running" can arrive before the next tick (two topics, no order between them), and the
    time spent paused must not count as time without progress.
    """
    times = [t for t in (last_tick, clock_started, paused_seen) if t is not None]
    return max(times) if times else now


def exit_reason(log_lines, code: int) -> str | None:
    """The reason a node gave for exiting with ``code``: the text after the last
    ``exiting with code <code>: `` in its log lines (``gnc_sim.lockstep.exit_reason_line``), or None."""
    marker = f'exiting with code {int(code)}: '
    for line in reversed(list(log_lines)):
        where = line.find(marker)
        if where >= 0:
            return line[where + len(marker):].strip() or None
    return None


def with_exit_reason(outcome: Outcome, log_lines, code: int | None) -> Outcome:
    """A node-exit outcome with the node's own one-line reason appended (unchanged if it gave none)."""
    if outcome.ok or outcome.kind != NODE_EXIT or code is None:
        return outcome
    why = exit_reason(log_lines, code)
    if not why:
        return outcome
    return Outcome(outcome.ok, outcome.culprit, f'{outcome.reason}: {why}', outcome.kind, outcome.log_node)


def exit_code(outcome: Outcome) -> int:
    """0 ok; 130 / 143 interrupted by SIGINT / SIGTERM; 1 any other failure."""
    if outcome.ok:
        return 0
    if outcome.kind == INTERRUPTED:
        return {'SIGINT': 130, 'SIGTERM': 143}.get(outcome.culprit, 1)
    return 1
