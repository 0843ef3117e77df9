"""The sim clock's functional core: configuration, tick arithmetic, acknowledgements, pacing.

No ROS here. The node (``gnc_sim.clock.node``) feeds the core wall times (monotonic seconds) and
acknowledgements and publishes the ticks it hands out. Sim time is integer nanoseconds
throughout: tick k is at ``start_ns + k * step_ns`` (no float accumulation), tick 0 is the start
time and the last tick is the one at the end time, so a run publishes N + 1 ticks for N steps.

Lockstep with participant periods: each acknowledgement says when its participant must next be
waited for (``TickAck.next_due``, from its ``lockstep_period_s``); at each tick the clock waits
only for the participants due at it (every one at tick 0), and a tick nobody is due at goes out
at once. Which participants are waited for at which tick is a pure function of the periods
(:func:`due_participants`). A *follower* (``next_due`` = :data:`FOLLOW_NS`: the recorder) is due
at every tick that goes out, and a running lockstep clock does not publish the ticks at which
only followers would be due: it goes on to the earliest tick another participant is due at (the
last tick always goes out), so a graph whose loops are all at 1 s pays for 1 s ticks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from typing import Any, Callable, Iterable, Mapping, NamedTuple

from gnc_sim.authority import ANY_SENDER   # the commander value 'any sender' (no ROS import)

NS_PER_S = 1_000_000_000
MODES = ('lockstep', 'paced', 'fast')
# builtin_interfaces/Time.sec is an int32.
MAX_TIME_NS = (2 ** 31 - 1) * NS_PER_S
# Lockstep: a tick still waiting for acknowledgements is published again after this much wall
# time, so a participant that joined late (or whose ack was lost before discovery finished)
# gets it; participants ignore the repeat, or acknowledge again if they had finished it [s].
RESEND_AFTER_S = 0.2
# Paced mode: when the clock falls this far behind real time (a stalled machine), it re-bases
# instead of publishing the backlog in a burst [s of wall time].
PACED_MAX_LAG_S = 1.0

# Results of ClockCore.acknowledge().
ACCEPTED = 'accepted'        # counted; others still owe this tick
COMPLETE = 'complete'        # the last outstanding acknowledgement of this tick
DUPLICATE = 'duplicate'      # this participant had already acknowledged this tick
STALE = 'stale'              # for an older tick (e.g. a repeat after a resend)
FUTURE = 'future'            # for a tick not published yet (another clock in the domain?)
UNKNOWN = 'unknown'          # not a declared participant
IGNORED = 'ignored'          # paced and fast mode take no acknowledgements
BAD_PERIOD = 'bad_period'    # its next_due is not a tick: its lockstep_period_s is bad (run ends)

# TickAck.next_due of a follower: due at whichever tick goes out next (the latest Time there is).
FOLLOW_NS = MAX_TIME_NS + NS_PER_S - 1

# The participants' parameter that sets their period (declared by gnc_sim.lockstep).
PERIOD_PARAMETER = 'lockstep_period_s'


class ConfigError(ValueError):
    """A bad clock parameter; the message names it."""

    def __init__(self, parameter: str, problem: str) -> None:
        self.parameter = parameter
        super().__init__(f"parameter '{parameter}': {problem}")


def format_time(t_ns: int) -> str:
    """Integer nanoseconds -> '12.300000000' (seconds, exact, nine decimals)."""
    sign = '-' if t_ns < 0 else ''
    sec, nsec = divmod(abs(int(t_ns)), NS_PER_S)
    return f'{sign}{sec}.{nsec:09d}'


def finite_float(name: str, value: Any) -> float:
    """``value`` as a float; ConfigError for NaN, infinities, booleans and non-numbers."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(name, f'must be a number, got {type(value).__name__} {value!r}')
    result = float(value)
    if not math.isfinite(result):
        raise ConfigError(name, f'must be a finite number, got {result!r}')
    return result


def seconds_to_ns(name: str, seconds: Any) -> int:
    """Seconds (as written, e.g. 0.1) -> exact integer nanoseconds; ConfigError if not whole.

    The float's shortest decimal form is what the user wrote, so 0.1 becomes exactly
    100000000 ns; 1e-10 s is refused (not a whole number of nanoseconds).
    """
    value = finite_float(name, seconds)
    try:
        exact = Decimal(repr(value)) * NS_PER_S
    except InvalidOperation:  # pragma: no cover - repr of a finite float always parses
        raise ConfigError(name, f'cannot convert {value!r} s to nanoseconds') from None
    if exact != exact.to_integral_value():
        raise ConfigError(name, f'{value!r} s is not a whole number of nanoseconds')
    return int(exact)


def _positive_float(name: str, value: Any) -> float:
    result = finite_float(name, value)
    if result <= 0.0:
        raise ConfigError(name, f'must be > 0, got {result!r}')
    return result


def _participants(value: Any, mode: str) -> tuple[str, ...]:
    name = 'participants'
    if value is None:
        value = []
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise ConfigError(name, f'must be a list of participant names (strings), got {value!r}')
    names = tuple(value)
    if any(not n.strip() for n in names):
        raise ConfigError(name, f'contains an empty name: {list(names)!r}')
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ConfigError(name, f'names {", ".join(map(repr, duplicates))} more than once')
    if mode == 'lockstep' and not names:
        raise ConfigError(name, 'must name at least one participant in lockstep mode (the '
                                'nodes whose acknowledgements the clock waits for)')
    return names


def _ack_senders(value: Any, participants: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
    """``ack_senders``: ``participant=node`` entries (the node that acknowledges as a participant
    renamed by its ``participant_name``; ``node`` may be ``'*'``, any sender), or ``'*'`` alone
    (any sender for every participant). -> ((participant, node), ...) for the named ones."""
    name = 'ack_senders'
    if value is None:
        value = []
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise ConfigError(name, f"must be a list of 'participant=node' strings, got {value!r}")
    if list(value) == [ANY_SENDER]:
        return tuple((p, ANY_SENDER) for p in participants)
    pairs: dict[str, str] = {}
    for entry in value:
        participant, sep, node = (part.strip() for part in entry.partition('='))
        if not sep or not participant or not node:
            raise ConfigError(name, f"entry {entry!r} is not 'participant=node' (or '*' alone: "
                                    'acknowledgements from any sender)')
        if participant not in participants:
            raise ConfigError(name, f'entry {entry!r} names {participant!r}, which is not among '
                                    f'the participants {list(participants)}')
        if participant in pairs:
            raise ConfigError(name, f'names participant {participant!r} twice')
        pairs[participant] = node
    return tuple(pairs.items())


@dataclass(frozen=True)
class ClockConfig:
    """Validated clock parameters; times in integer nanoseconds, timeouts in wall seconds."""

    mode: str
    step_ns: int
    start_ns: int
    end_ns: int
    real_time_factor: float
    participants: tuple[str, ...]
    ack_timeout_s: float
    startup_timeout_s: float
    start_paused: bool
    # (participant, node) where the node acknowledging as a participant is not of its name
    ack_senders: tuple[tuple[str, str], ...] = ()

    def ack_sender(self, participant: str) -> str:
        """The node whose acknowledgements (and parked notes) may name ``participant``: its
        ``ack_senders`` entry, else the participant's own name ('*': any sender)."""
        for name, node in self.ack_senders:
            if name == participant:
                return node
        return participant

    @property
    def last_index(self) -> int:
        """Index of the last tick (the one at ``end_ns``): N for N steps."""
        return (self.end_ns - self.start_ns) // self.step_ns

    @property
    def tick_count(self) -> int:
        """Ticks a whole run publishes: N + 1."""
        return self.last_index + 1

    @property
    def lockstep(self) -> bool:
        return self.mode == 'lockstep'

    def time_ns(self, index: int) -> int:
        """Sim time of tick ``index`` [ns]."""
        return self.start_ns + index * self.step_ns

    def tick_wall_s(self) -> float:
        """Paced mode: wall seconds between ticks."""
        return self.step_ns / NS_PER_S / self.real_time_factor


def config_from_parameters(values: Mapping[str, Any]) -> ClockConfig:
    """The parameters as declared by the node (name -> value) -> ClockConfig, or ConfigError.

    ``end_s`` has no default (None means: not given).
    """
    mode = values.get('mode', 'lockstep')
    if mode not in MODES:
        raise ConfigError('mode', f'unknown mode {mode!r} (one of: {", ".join(MODES)})')
    step_ns = seconds_to_ns('step_s', values.get('step_s', 0.1))
    if step_ns <= 0:
        raise ConfigError('step_s', f'must be > 0, got {step_ns / NS_PER_S!r}')
    start_ns = seconds_to_ns('start_s', values.get('start_s', 0.0))
    if start_ns < 0:
        raise ConfigError('start_s', 'must be >= 0 (builtin_interfaces/Time holds no negative '
                                     f'times), got {start_ns / NS_PER_S!r}')
    end_ns = _end_ns(values.get('end_s'), start_ns, step_ns)
    participants = _participants(values.get('participants'), mode)
    start_paused = values.get('start_paused', False)
    if not isinstance(start_paused, bool):
        raise ConfigError('start_paused', f'must be true or false, got {start_paused!r}')
    return ClockConfig(
        mode=mode, step_ns=step_ns, start_ns=start_ns, end_ns=end_ns,
        real_time_factor=_positive_float('real_time_factor',
                                         values.get('real_time_factor', 1.0)),
        participants=participants,
        ack_timeout_s=_positive_float('ack_timeout_s', values.get('ack_timeout_s', 10.0)),
        startup_timeout_s=_positive_float('startup_timeout_s',
                                          values.get('startup_timeout_s', 30.0)),
        start_paused=start_paused,
        ack_senders=_ack_senders(values.get('ack_senders'), participants))


def _end_ns(value: Any, start_ns: int, step_ns: int) -> int:
    if value is None:
        raise ConfigError('end_s', 'is required: the sim time of the last tick [s]')
    end_ns = seconds_to_ns('end_s', value)
    if end_ns <= start_ns:
        raise ConfigError('end_s', f'must be > start_s ({format_time(start_ns)} s), '
                                   f'got {format_time(end_ns)} s')
    if end_ns > MAX_TIME_NS:
        raise ConfigError('end_s', f'must be <= {MAX_TIME_NS // NS_PER_S} s '
                                   '(builtin_interfaces/Time.sec is an int32)')
    span = end_ns - start_ns
    if span % step_ns:
        below = start_ns + span // step_ns * step_ns
        raise ConfigError('end_s', f'end_s - start_s = {format_time(span)} s is not a whole '
                                   f'number of steps of step_s = {format_time(step_ns)} s '
                                   f'(e.g. end_s = {format_time(below)} or '
                                   f'{format_time(below + step_ns)})')
    return end_ns


def period_ns_from_seconds(value: Any) -> int:
    """``lockstep_period_s`` (s, >= 0, a whole number of ns) -> integer ns; ConfigError if bad.

    0 means every tick. Whether a period > 0 is a whole multiple of the clock's step is checked
    against the clock (:func:`check_period`, or the clock when the participant's acks arrive).
    """
    period_ns = seconds_to_ns(PERIOD_PARAMETER, value)
    if period_ns < 0:
        raise ConfigError(PERIOD_PARAMETER, f'must be >= 0 (0 = every tick), got {value!r}')
    return period_ns


def next_due_ns(t_ns: int, period_ns: int) -> int:
    """Sim time [ns] of the next tick after ``t_ns`` that a participant of period ``period_ns``
    must be waited for: the next multiple of the period; 0 (= the next tick) for period 0."""
    if period_ns <= 0:
        return 0
    return (t_ns // period_ns + 1) * period_ns


def is_due(t_ns: int, period_ns: int, first: bool = False) -> bool:
    """True if a participant of period ``period_ns`` works on the tick at ``t_ns``: every tick
    for period 0; otherwise the first tick (tick 0) and the ticks with t_ns % period_ns == 0."""
    return period_ns <= 0 or first or t_ns % period_ns == 0


def period_problem(period_ns: int, step_ns: int, start_ns: int = 0) -> str | None:
    """Why ``period_ns`` cannot be a participant's period on this clock (None if it can): > 0
    periods must be whole multiples of the step, and their multiples must fall on ticks."""
    if period_ns <= 0:
        return None
    if period_ns % step_ns:
        return (f'must be 0 (every tick) or a whole multiple of the clock\'s step_s = '
                f'{format_time(step_ns)} s, got {format_time(period_ns)} s')
    if start_ns % step_ns:
        return (f'a period > 0 needs start_s ({format_time(start_ns)} s) to be a whole number '
                f'of steps of {format_time(step_ns)} s (its due times t = k * period must be ticks)')
    return None


def check_period(participant: str, period_s: Any, config: 'ClockConfig') -> int:
    """A participant's ``lockstep_period_s`` -> ns, checked against the clock; ConfigError naming
    the parameter and the participant if it is bad (static check, e.g. of a scenario file)."""
    try:
        period_ns = period_ns_from_seconds(period_s)
        problem = period_problem(period_ns, config.step_ns, config.start_ns)
    except ConfigError as exc:
        problem = str(exc).split(': ', 1)[1]
    if problem:
        raise ConfigError(PERIOD_PARAMETER, f"{problem} (participant '{participant}')")
    return period_ns


def due_participants(t_ns: int, start_ns: int, periods: Mapping[str, int]) -> list[str]:
    """The participants (name -> period [ns], 0 = every tick) the clock waits for at the tick at
    ``t_ns`` of a run that starts at ``start_ns``: a pure function of the periods."""
    return sorted(name for name, period in periods.items()
                  if is_due(t_ns, period, first=t_ns == start_ns))


class ParkedNote(NamedTuple):
    """A participant's newest ``TickParked``: the tick it parked, the stamp of the input it waits
    for [ns] and the topics it waits on (resolved names; empty: not said)."""

    tick_ns: int
    input_ns: int
    topics: tuple[str, ...] = ()


def _quoted(names: list[str]) -> str:
    return ', '.join(f"'{n}'" for n in names)


def describe_timeout(waiting: list[str], t_ns: int, timeout_s: float,
                     excused: Mapping[str, int] | None = None) -> str:
    """"participant 'controller' did not acknowledge tick t=12.300000000 s within 10.0 s".

    ``waiting`` are the participants named as late; ``excused`` (name -> stamp of the input it
    is parked on) those also overdue but parked waiting for the data of the late ones, said after.
    """
    who = f'participant {_quoted(waiting)}' if len(waiting) == 1 else \
        f'participants {_quoted(waiting)}'
    text = f'{who} did not acknowledge tick t={format_time(t_ns)} s within {timeout_s:.1f} s'
    if excused:
        parked = ', '.join(f"'{n}' (an input stamped t={format_time(s)} s)"
                           for n, s in sorted(excused.items()))
        verb = 'waits' if len(excused) == 1 else 'wait'
        text += f'; {parked} {verb} for it, parked'
    return text


def late_participants(waiting: set[str] | list[str], t_ns: int,
                      parked: Mapping[str, ParkedNote],
                      producers: Callable[[str], Iterable[str] | None] | None = None,
                      ) -> tuple[list[str], dict[str, int]]:
    """Who is actually late at the tick ``t_ns``: (late, excused), from the overdue ``waiting``.

    ``parked``: participant -> its last parked note (``TickParked``): it received that tick and
    waits for an input stamped so, on the topics it names. A participant parked at this tick on an
    input of this tick waits for the work of another participant due at it, and is excused while
    that work is not done: while a participant publishing one of its topics (``producers(topic)``:
    the participants that publish it, None or empty when unknown) is itself overdue, or, when no
    producer is known, while someone overdue is not excused. One whose producers have all finished
    the tick is late: its input was sent and it is not processing it (stopped after parking).
    A participant not parked (busy, stopped, crashed, or the tick never reached it) is late, and
    so is one parked on an input of an earlier tick: every participant has finished that tick, so
    the input was sent. When every overdue participant is excused (a cycle, or a node stuck after
    its input came with no producer known) all of them are named: nobody is singled out on a guess.
    """
    overdue = set(waiting)
    late, excused = [], {}
    for name in sorted(overdue):
        note = parked.get(name)
        if note is None or note.tick_ns != t_ns or note.input_ns < t_ns:
            late.append(name)
            continue
        topics = note.topics if producers is not None else ()
        known = {p for topic in topics for p in (producers(topic) or ())} - {name}
        if known and not known & overdue:
            late.append(name)        # what it waits for was published: it is stuck itself
        else:
            excused[name] = note.input_ns
    if not late:
        return sorted(excused), {}
    return late, excused


class ClockCore:
    """What the clock does next, from wall time and acknowledgements (one instance per run).

    ``now_s`` arguments are monotonic wall seconds. The node asks ``can_publish(now)`` and, while
    true, calls ``publish(now)`` and sends the tick it returns.
    """

    def __init__(self, config: ClockConfig) -> None:
        self.config = config
        self.next_index = 0          # index of the next tick to publish
        self.paused = config.start_paused
        self.step_budget = 0         # ticks still to publish while paused (StepClock)
        self.finished = False
        self.error = ''
        self.waiting: set[str] = set()
        # lockstep: participant -> its newest parked note (TickParked)
        self.parked: dict[str, ParkedNote] = {}
        self.late: list[str] = []    # once timed out: the participants named as late
        # lockstep: sim time [ns] of the next tick each participant must be waited for (from its
        # last acknowledgement's next_due; every participant is due at tick 0)
        self.next_due: dict[str, int] = {p: config.start_ns for p in config.participants}
        self.followers: set[str] = set()   # acknowledged with next_due = FOLLOW_NS
        self.published = 0           # ticks sent (skipped ones not counted)
        self.skipped = 0             # lockstep ticks not sent: only followers were due at them
        self.sent_at_s: float | None = None     # wall time the waiting tick was first sent
        self.resent_at_s: float | None = None
        self.resends = 0             # repeats of a waiting tick (start-up, lost acks)
        self.first_sent_s: float | None = None  # wall time tick 0 went out
        self.second_sent_s: float | None = None  # tick 1: every participant had done tick 0
        self._pace_index = 0         # paced mode: tick _pace_index is due at _pace_wall_s
        self._pace_wall_s: float | None = None   # set when the first tick may go out

    # -- state ------------------------------------------------------------------------------

    @property
    def ticks_published(self) -> int:
        return self.published

    @property
    def last_ns(self) -> int | None:
        """Sim time of the last tick published, None before the first."""
        return self.config.time_ns(self.next_index - 1) if self.next_index else None

    @property
    def stamp_ns(self) -> int:
        """ClockStatus.stamp: the last tick published (the start time before any)."""
        last = self.last_ns
        return self.config.start_ns if last is None else last

    @property
    def all_published(self) -> bool:
        return self.next_index > self.config.last_index

    @property
    def ended(self) -> bool:
        return self.finished or bool(self.error)

    def waiting_for(self) -> list[str]:
        return sorted(self.waiting)

    def rate_after_first(self, now_s: float) -> float | None:
        """Ticks per wall second since tick 1 went out (start-up excluded); None if < 2 ticks."""
        if self.second_sent_s is None or now_s <= self.second_sent_s:
            return None
        return (self.published - 1) / (now_s - self.second_sent_s)

    # -- publishing -------------------------------------------------------------------------

    def due_s(self, index: int) -> float:
        """Paced mode: wall time at which tick ``index`` is due."""
        offset_ns = (index - self._pace_index) * self.config.step_ns
        return self._pace_wall_s + offset_ns / NS_PER_S / self.config.real_time_factor

    def can_publish(self, now_s: float, early_s: float = 0.0) -> bool:
        """True when the next tick may go out now (``early_s``: paced-mode tolerance)."""
        if self.ended or self.all_published or self.waiting:
            return False
        if self.paused:
            return self.step_budget > 0   # stepping ignores pacing
        if self.config.mode == 'paced':
            if self._pace_wall_s is None or \
                    now_s - self.due_s(self.next_index) > PACED_MAX_LAG_S:
                self.rebase(now_s)
            return now_s + early_s >= self.due_s(self.next_index)
        return True

    def publish(self, now_s: float) -> int:
        """Hand out the next tick (call only when ``can_publish``); returns its time [ns]."""
        if self.config.lockstep and not self.paused:
            self._skip_follower_only_ticks()
        t_ns = self.config.time_ns(self.next_index)
        self.next_index += 1
        self.published += 1
        if self.paused:
            self.step_budget -= 1
        if self.published == 1:
            self.first_sent_s = now_s
        elif self.published == 2:
            self.second_sent_s = now_s
        if self.config.lockstep:
            self.waiting = self.due_at(t_ns)
            self.sent_at_s = self.resent_at_s = now_s
        if not self.waiting and self.all_published:
            self.finished = True     # (lockstep: nobody is due at the last tick)
        return t_ns

    def _skip_follower_only_ticks(self) -> None:
        """Move ``next_index`` to the earliest tick a participant other than the followers is
        due at (never past the last tick; no move while stepping, where a step is one tick)."""
        leaders = [due for p, due in self.next_due.items() if p not in self.followers]
        if not leaders or self.next_index == 0:
            return
        cfg = self.config
        earliest = -(-(min(leaders) - cfg.start_ns) // cfg.step_ns)     # ceil: the tick index
        target = min(max(self.next_index, earliest), cfg.last_index)
        self.skipped += target - self.next_index
        self.next_index = target

    def due_at(self, t_ns: int) -> set[str]:
        """Lockstep: the participants that must acknowledge the tick at ``t_ns``."""
        return {p for p, due in self.next_due.items() if due <= t_ns}

    def rebase(self, now_s: float) -> None:
        """Paced mode: the next tick is due now (after a resume or a stall)."""
        self._pace_index = self.next_index
        self._pace_wall_s = now_s

    # -- acknowledgements -------------------------------------------------------------------

    def acknowledge(self, participant: str, t_ns: int, next_due_ns: int = 0) -> str:
        """Count ``participant``'s acknowledgement of tick ``t_ns``; one of the results above.

        ``next_due_ns``: the next tick it must be waited for (TickAck.next_due); <= t_ns (0, the
        default) means the next tick. One that is not a tick ends the run (BAD_PERIOD, ``error``).
        """
        if not self.config.lockstep or self.ended:
            return IGNORED
        if participant not in self.config.participants:
            return UNKNOWN
        last = self.last_ns
        if last is None or t_ns > last:
            return FUTURE
        if t_ns < last:
            return STALE
        if participant not in self.waiting:
            return DUPLICATE      # already counted, or not due at this tick
        problem = self._set_next_due(participant, t_ns, next_due_ns)
        if problem:
            self.error = problem
            return BAD_PERIOD
        self.waiting.discard(participant)
        if self.waiting:
            return ACCEPTED
        if self.all_published:
            self.finished = True
        return COMPLETE

    def _set_next_due(self, participant: str, t_ns: int, next_due_ns: int) -> str | None:
        """Note when ``participant`` is next due; the error text if that is not a tick."""
        step, start = self.config.step_ns, self.config.start_ns
        if next_due_ns == FOLLOW_NS:
            self.followers.add(participant)
            self.next_due[participant] = t_ns + step
            return None
        self.followers.discard(participant)
        if next_due_ns <= t_ns:
            self.next_due[participant] = t_ns + step
            return None
        if (next_due_ns - start) % step:
            return (f"participant '{participant}': parameter '{PERIOD_PARAMETER}' must be 0 "
                    f'or a whole multiple of the clock\'s step_s = {format_time(step)} s '
                    f'(ticks at t = {format_time(start)} + k * {format_time(step)} s): it asks '
                    f'to be waited for next at t={format_time(next_due_ns)} s, which is no tick')
        self.next_due[participant] = next_due_ns
        return None

    def should_resend(self, now_s: float) -> bool:
        """Lockstep: True (and noted) when the waiting tick is due for a repeat."""
        if self.ended or not self.waiting or self.resent_at_s is None:
            return False
        if now_s - self.resent_at_s < RESEND_AFTER_S:
            return False
        self.resent_at_s = now_s
        self.resends += 1
        return True

    def check_timeout(self, now_s: float,
                      producers: Callable[[str], Iterable[str] | None] | None = None) -> str | None:
        """Lockstep: the error (and the run ends) once a participant is overdue, else None.

        Tick 0 gets ``startup_timeout_s`` (participants may still be starting); every later tick
        ``ack_timeout_s``. ``producers(topic)``: the participants publishing a topic a parked
        participant waits on (the node asks the graph), to name the late one
        (:func:`late_participants`); asked only when the tick has timed out.
        """
        if self.ended or not self.waiting or self.sent_at_s is None:
            return None
        limit = self.config.startup_timeout_s if self.next_index == 1 else \
            self.config.ack_timeout_s
        if now_s - self.sent_at_s <= limit:
            return None
        self.late, excused = late_participants(self.waiting, self.last_ns, self.parked, producers)
        self.error = describe_timeout(self.late, self.last_ns, limit, excused)
        return self.error

    def note_parked(self, participant: str, t_ns: int, input_ns: int,
                    topics: Iterable[str] = ()) -> bool:
        """A participant says it received the tick ``t_ns`` and is parked waiting for an input
        stamped ``input_ns`` on ``topics`` (resolved names; empty: not said); False (ignored) for
        a name not declared or a tick not published. A newer note of the same tick replaces it."""
        last = self.last_ns
        if participant not in self.config.participants or last is None or t_ns > last:
            return False
        previous = self.parked.get(participant)
        if previous is None or previous.tick_ns <= t_ns:
            self.parked[participant] = ParkedNote(t_ns, input_ns, tuple(topics))
        return True

    # -- pause, resume, step ----------------------------------------------------------------

    def pause(self) -> tuple[bool, str]:
        if self.ended:
            return False, 'the run has ended'
        if self.paused:
            return True, f'already paused at t={format_time(self.stamp_ns)} s'
        self.paused = True
        self.step_budget = 0
        return True, f'paused at t={format_time(self.stamp_ns)} s'

    def resume(self, now_s: float) -> tuple[bool, str]:
        if self.ended:
            return False, 'the run has ended'
        if not self.paused:
            return True, 'already running'
        self.paused = False
        self.step_budget = 0
        self.rebase(now_s)
        return True, f'resumed at t={format_time(self.stamp_ns)} s'

    def step(self, ticks: int) -> tuple[bool, str, int]:
        """Queue ``ticks`` more ticks while paused; (ok, message, sim time after them [ns])."""
        if self.ended:
            return False, 'the run has ended', self.stamp_ns
        if not self.paused:
            return False, 'the clock is running: pause it first (/clock/pause)', self.stamp_ns
        if ticks < 1:
            return False, f'ticks must be >= 1, got {ticks}', self.stamp_ns
        left = self.config.tick_count - self.next_index - self.step_budget
        if left <= 0:
            return False, 'no ticks left before the end', self.stamp_ns
        granted = min(ticks, left)
        self.step_budget += granted
        target_ns = self.config.time_ns(self.next_index + self.step_budget - 1)
        note = '' if granted == ticks else f' (only {granted} left before the end)'
        return True, f'stepping {granted} ticks to t={format_time(target_ns)} s{note}', target_ns
