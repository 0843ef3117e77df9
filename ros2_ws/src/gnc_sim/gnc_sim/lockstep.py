"""The participant side of the lockstep protocol, and the shell every gnc_sim node runs in.

A lockstep participant sees every tick of ``/clock`` (its own RELIABLE subscription; rclpy's time
source takes ``/clock`` best-effort with depth 1 and may skip ticks) and tells the sim clock on
``/clock/ack`` when it has finished a tick; the clock publishes tick k+1 only when every declared
participant due at tick k acknowledged it. A participant with ``lockstep_period_s`` P > 0 works
only on the ticks at multiples of P (and the first); each ack tells the clock the next one
(``TickAck.next_due``). See docs/clock-protocol.md.

Typical use, in a node's constructor::

    self.participant = LockstepParticipant(self, self.on_tick)

    def on_tick(self, t_ns: int) -> bool:
        ...            # do the tick's work, stamped t_ns
        return True    # done, the helper acks; False: call self.participant.ack(t_ns) later

A node whose tick needs an input that may not have arrived yet returns False (the tick is
*parked*) and calls ``ack`` from the input's callback. It never waits inside a callback.

The module also holds the node shell: QoS profiles of the protocol, parameter declaration,
``request_exit`` and ``run_node`` (the ``main`` of every node: lean executor loop, exit codes).
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from gnc_sim.clock import core as clock_core
from gnc_sim.clock.core import NS_PER_S, format_time  # noqa: F401  (re-exported for nodes)
CLOCK_TOPIC = '/clock'
ACK_TOPIC = '/clock/ack'
PARKED_TOPIC = '/clock/parked'
STATUS_TOPIC = '/clock/status'
PAUSE_SERVICE = '/clock/pause'
RESUME_SERVICE = '/clock/resume'
STEP_SERVICE = '/clock/step'
# Exit codes of gnc_sim nodes (docs/clock-protocol.md).
EXIT_OK = 0
EXIT_ERROR = 1
EXIT_BAD_PARAMETER = 2
EXIT_ACK_TIMEOUT = 3
EXIT_FAULT_CRASH = 7
EXIT_INTERRUPTED = 130

# /clock as the clock publishes it and participants take it: every tick, in order. (Lockstep
# never has more than one tick in flight per participant; the depth covers paced/fast bursts.)
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
ACK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
# /clock/status: the latest status is kept for late joiners.
STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Data a participant parks on (states, commands), for publishers and subscribers alike:
# reliable, and transient-local so that a message published before the subscriber had been
# discovered (the first tick of a run) is still delivered. Volatile subscribers
# (`ros2 topic echo`, a plain recorder) are compatible with these publishers.
DATA_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class ParameterError(ValueError):
    """A bad node parameter; the message names it. ``run_node`` turns it into exit code 2."""

    def __init__(self, parameter: str, problem: str) -> None:
        self.parameter = parameter
        super().__init__(f"parameter '{parameter}': {problem}")


STRUCTURAL = 'structural: set it in the scenario and restart'
LIVE = 'live: ros2 param set applies it from the next tick (validated as at start-up)'
class UnknownParameterError(ParameterError):
    """A parameter override (``-p name:=value``, a params file) the node never declared: rclpy
    would ignore it and the default would be used; the node refuses it instead."""

    def __init__(self, parameter: str, message: str) -> None:
        ValueError.__init__(self, message)
        self.parameter = parameter


def refuse_undeclared(node: Node, executable: str | None = None) -> None:
    """Raise UnknownParameterError for the first parameter override ``node`` did not declare.

    Call once the node has declared everything (``run_node`` and the orchestrator's in-process
    host do, after construction). The message names the nearest declared name.
    """
    from gnc_sim.offline_params import unknown_parameter
    declared = set(node._parameters)
    unknown = sorted(set(node._parameter_overrides) - declared)
    if unknown:
        executable = executable or os.path.basename(sys.argv[0] or '') or type(node).__name__
        raise UnknownParameterError(unknown[0], unknown_parameter(
            unknown[0], node.get_name(), executable, declared))


def declare(node: Node, name: str, default: Any, description: str) -> Any:
    """Declare a parameter with a description; returns its value (None if unset).

    Typing is dynamic so that ``end_s:=60`` works as well as ``60.0``; the caller validates.
    A running node refuses ``ros2 param set`` of it as structural (STRUCTURAL) unless the
    node's class lists it in ``LIVE_PARAMETERS`` (``gnc_sim.live_params``): the descriptor's
    additional constraints say which.
    """
    from rcl_interfaces.msg import ParameterDescriptor
    live = name in getattr(node, 'LIVE_PARAMETERS', ())
    descriptor = ParameterDescriptor(description=description, dynamic_typing=True,
                                     additional_constraints=LIVE if live else STRUCTURAL)
    if isinstance(node, Node):
        _guard_structural(node)
    value = node.declare_parameter(name, default, descriptor).value
    is_array = isinstance(value, tuple) or type(value).__name__ == 'array'   # array.array('d')
    return list(value) if is_array else value


def _guard_structural(node: Node) -> None:
    """Once per node: refuse setting any declared parameter its class does not list as live
    (``gnc_sim.live_params`` validates and schedules the live ones). rclpy calls the callback
    for declarations too: a name not declared yet passes."""
    if getattr(node, '_gnc_structural_guard', False):
        return
    node._gnc_structural_guard = True
    from rcl_interfaces.msg import SetParametersResult
    live = frozenset(getattr(node, 'LIVE_PARAMETERS', ()))

    def refuse_structural(parameters) -> SetParametersResult:
        for parameter in parameters:
            if node.has_parameter(parameter.name) and parameter.name not in live:
                node.get_logger().warn(
                    f"refused setting parameter '{parameter.name}' to {parameter.value!r}: "
                    f'{STRUCTURAL}')
                return SetParametersResult(successful=False,
                                           reason=f"parameter '{parameter.name}' is {STRUCTURAL}")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(refuse_structural)


def number(name: str, value: Any, minimum: float | None = None,
           strictly_above: float | None = None) -> float:
    """A finite float parameter (ints accepted), optionally bounded; ParameterError if not."""
    import math
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, f'must be a number, got {type(value).__name__} {value!r}')
    result = float(value)
    if not math.isfinite(result):
        raise ParameterError(name, f'must be a finite number, got {result!r}')
    if minimum is not None and result < minimum:
        raise ParameterError(name, f'must be >= {minimum!r}, got {result!r}')
    if strictly_above is not None and result <= strictly_above:
        raise ParameterError(name, f'must be > {strictly_above!r}, got {result!r}')
    return result


def vector3(name: str, value: Any) -> tuple[float, float, float]:
    """Three finite numbers (a list parameter); ParameterError if not."""
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ParameterError(name, f'must be a list of 3 numbers, got {value!r}')
    x, y, z = (number(f'{name}[{i}]', v) for i, v in enumerate(value))
    return x, y, z


def string(name: str, value: Any, choices: Iterable[str] | None = None,
           non_empty: bool = False) -> str:
    """A string parameter, optionally one of ``choices`` or non-empty; ParameterError if not."""
    if not isinstance(value, str) or (non_empty and not value):
        kind = 'a non-empty string' if non_empty else 'a string'
        raise ParameterError(name, f'must be {kind}, got {value!r}')
    if choices is not None and value not in choices:
        raise ParameterError(name, f'must be one of {", ".join(choices)}, got {value!r}')
    return value


def boolean(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(name, f'must be true or false, got {value!r}')
    return value


def integer(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(name, f'must be an integer, got {type(value).__name__} {value!r}')
    return value


def stamp_to_ns(stamp) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def time_msg(t_ns: int, msg=None):
    """Integer nanoseconds -> ``builtin_interfaces/Time`` (filled into ``msg`` if given)."""
    from builtin_interfaces.msg import Time
    msg = Time() if msg is None else msg
    msg.sec, msg.nanosec = divmod(int(t_ns), NS_PER_S)
    return msg


def exit_reason_line(code: int, reason: str) -> str:
    """The one line a node logs as it exits after a fault, ``exiting with code N: <why>``
    (:func:`exit_line` with the reason on one line): the orchestrator appends ``<why>`` to the
    run's failure reason. ``request_exit(node, code, reason)`` has ``run_node`` log it."""
    return exit_line(code, ' '.join(str(reason).split()))


def request_exit(node: Node, code: int, reason: str | None = None) -> None:
    """End ``node``'s process with ``code`` after the current callback returns.

    Under ``spin_node`` (one node per process) the loop notices and ``run_node`` logs one line
    saying why (``reason``, else what the code means) and exits. A node built by someone else
    (the orchestrator's ``--in-process`` mode) gets ``SystemExit(code)`` raised from the
    callback, which that executor's caller handles.
    """
    node._gnc_exit_code = code
    if reason:
        node._gnc_exit_reason = reason
    done = getattr(node, '_gnc_exit_future', None)
    if done is None:
        if reason:        # no run_node to log the exit line: say why here
            node.get_logger().error(exit_reason_line(code, reason))
        raise SystemExit(code)
    if not done.done():
        done.set_result(code)


DELIVERY_TIMEOUT_S = 10.0      # wall time an event message may take to reach every subscriber


def publish_delivered(node: Node, publisher, msg, what: str) -> bool:
    """Publish ``msg`` and block until every matched reader holds it (reliable QoS), so that it
    is in the consumers' caches before this node acknowledges its tick: for event messages a
    consumer acts on at a later tick without parking on them (a phase change), whose delivery
    across processes nothing else orders against /clock. False (logged as an error naming
    ``what``) if that took longer than DELIVERY_TIMEOUT_S of wall time. It costs wall time: the
    readers acknowledge at the writer's next heartbeat, ~3 s with Fast DDS's default period;
    the run's profile (gnc_sim.fastdds_profile) sets 10 ms on the topics node modules name in
    ``delivered_topics(config)``, which makes it ~10 ms (measured), so it is for rare messages
    (the phase changes, guidance's impulse commands)."""
    from rclpy.duration import Duration
    publisher.publish(msg)
    if publisher.wait_for_all_acked(Duration(seconds=DELIVERY_TIMEOUT_S)):
        return True
    node.get_logger().error(
        f'{what} on {publisher.topic_name} not acknowledged by every subscriber within '
        f'{DELIVERY_TIMEOUT_S:g} s of wall time: a consumer may act on it late (the run may not be '
        'reproducible)')
    return False


def _take_over_time_source(node: Node):
    """The node's rclpy TimeSource, now fed by the participant; None without use_sim_time.

    With use_sim_time rclpy's TimeSource keeps a subscription of its own to /clock (best effort,
    depth 1) to set the node's ROS clock: every tick reached the process twice, one reader more
    per node for the clock to write to and one more callback per tick. The participant receives
    every tick anyway (reliable, in order), so it hands each new one to the TimeSource
    (``clock_callback``, what that subscription called) and the TimeSource's own subscription is
    destroyed. ``node.get_clock().now()`` is then the newest tick, skipping none. use_sim_time
    cannot be switched later (the structural guard), which would re-create the subscription.
    (rclpy 7.1's attributes ``Node._time_source`` and ``TimeSource._clock_sub``;
    tests/test_lockstep.py checks one /clock reader per participant and the clock's time.)"""
    source = getattr(node, '_time_source', None)
    subscription = getattr(source, '_clock_sub', None)
    if subscription is None:
        return None
    node.destroy_subscription(subscription)
    source._clock_sub = None
    return source


class LockstepParticipant:
    """Lockstep protocol for one node: every tick of /clock in order, acknowledgements, faults.

    :param node: the node (any ``rclpy.node.Node``).
    :param on_tick: ``on_tick(t_ns) -> bool`` called once per new tick (integer ns). True: the
        tick is done and acknowledged now. False: deferred; the node calls ``ack(t_ns)`` later.
    :param name: participant name the clock knows; default the ``participant_name`` parameter,
        which defaults to the node's name.
    :param inputs: the topics a parked tick waits on unless ``parked_on`` says otherwise (the
        node's input subscriptions; names resolved as the node resolves them). The clock uses
        them to tell a participant still waiting for its input from one whose input was sent
        (docs/clock-protocol.md, "Who is late").

    Period: the parameter ``lockstep_period_s`` (declared here on every participant, default 0 =
    every tick). With P > 0 (a whole multiple of the clock's step) ``on_tick`` is called only for
    the ticks with t % P == 0 and the first one (tick 0); the others are received and dropped,
    and the clock does not wait for this node at them (each ack carries the next due time).

    ``follow=True`` (the recorder): due at every tick that goes out, and never a reason for the
    clock to publish a tick (its acks say ``next_due`` = ``clock_core.FOLLOW_NS``): the clock skips
    the ticks at which only followers would be due.

    Ticks repeated by the clock (a resend) are not passed on; if the tick had been acknowledged
    the acknowledgement is sent again. A tick older than the last one (a restarted clock) is
    refused with an error naming both times; the node's state is never taken backwards.

    Fault injection, on any participant (tests): ``fault_slowdown_s`` sleeps that long before
    each acknowledgement; ``fault_stall_at_s`` stops acknowledging from that sim time on;
    ``fault_crash_at_s`` ends the process with exit code 7 at that sim time.
    """

    def __init__(self, node: Node, on_tick: Callable[[int], bool],
                 name: str | None = None, follow: bool = False,
                 inputs: Iterable[str] = ()) -> None:
        from gnc_msgs.msg import TickAck, TickParked
        from rosgraph_msgs.msg import Clock
        self.node = node
        self.on_tick = on_tick
        settings = participant_parameters(node)
        self.name = name or settings.name
        self.period_ns = settings.period_ns
        self.fault_slowdown_s = settings.fault_slowdown_s
        self.fault_stall_at_ns = settings.fault_stall_at_ns
        self.fault_crash_at_ns = settings.fault_crash_at_ns
        self._switch: tuple[int, int] | None = None   # (from t [ns], period [ns]): set_period
        self.follow = follow
        self.last_tick_ns: int | None = None   # newest tick passed to on_tick
        self.pending_ns: int | None = None     # that tick, while not yet acknowledged
        self.acked_ns: int | None = None       # newest tick acknowledged
        self.ticks = 0
        self.not_due = 0                       # new ticks dropped: not due for this period
        self.refused = 0                       # ticks refused (clock went backwards)
        self._refusing = False                 # in a run of refused ticks (log its first)
        self._ack = TickAck(participant=self.name)
        self._parked = TickParked(participant=self.name)
        self._input_ns: int | None = None      # parked_on() of the tick in on_tick
        self._resolved: dict[str, str] = {}    # topic name -> as the node resolves it
        self.inputs = self._resolve(inputs)
        self._input_topics: list[str] | None = None   # parked_on() topics of that tick
        self._warned_overrun = False
        self._stall_logged = False
        self._ack_pub = node.create_publisher(TickAck, ACK_TOPIC, ACK_QOS)
        self._parked_pub = node.create_publisher(TickParked, PARKED_TOPIC, ACK_QOS)
        self._clock_sub = node.create_subscription(Clock, CLOCK_TOPIC, self._on_clock, CLOCK_QOS)
        self._time_source = _take_over_time_source(node)

    def _on_clock(self, msg) -> None:
        stamp = msg.clock
        t_ns = stamp.sec * NS_PER_S + stamp.nanosec
        last = self.last_tick_ns
        if last is not None and t_ns <= last:
            if t_ns == last:
                if self.acked_ns == t_ns:
                    self._send(t_ns)        # a resend: our ack may have been lost
            else:
                self._refuse(t_ns, last)
            return
        if self._time_source is not None:
            self._time_source.clock_callback(msg)   # the node's ROS clock: this tick
        health = getattr(self.node, '_gnc_health', None)
        if health is not None:
            health.on_tick(t_ns)         # /diagnostics when a warning count changed (gnc_sim.health)
        if not clock_core.is_due(t_ns, self.period_at(t_ns), first=last is None):
            self.not_due += 1            # the clock does not wait for us at this tick
            return
        if self.pending_ns is not None:
            self._overrun(t_ns)
        if self.fault_crash_at_ns is not None and t_ns >= self.fault_crash_at_ns:
            self.node.get_logger().error(
                f'fault injection: crashing at t={format_time(t_ns)} s (exit code '
                f'{EXIT_FAULT_CRASH})')
            request_exit(self.node, EXIT_FAULT_CRASH,
                         f'fault injection: fault_crash_at_s reached at t={format_time(t_ns)} s')
            return
        self.last_tick_ns = t_ns
        self.ticks += 1
        self._refusing = False
        self._input_ns = self._input_topics = None
        if self.on_tick(t_ns):
            self._finish(t_ns)
        elif self.last_tick_ns == t_ns and self.acked_ns != t_ns:
            self.pending_ns = t_ns
            self._send_parked(t_ns)

    def parked_on(self, input_ns: int, topics: Iterable[str] | None = None) -> None:
        """Called by ``on_tick`` before it returns False: the parked tick waits for an input
        stamped ``input_ns`` (default: the tick itself, e.g. a controller waiting for the state of
        this tick; a plant waiting for the previous tick's command says that tick) on ``topics``
        (default: the participant's ``inputs``). The clock uses it to name the participant that
        is actually late (docs/clock-protocol.md). Called again while the tick is parked (an
        input came, another is still missing), it sends the clock the new note."""
        self._input_ns = int(input_ns)
        self._input_topics = None if topics is None else self._resolve(topics)
        if self.pending_ns is not None and self.pending_ns == self.last_tick_ns:
            self._send_parked(self.pending_ns)

    def _resolve(self, topics: Iterable[str]) -> list[str]:
        """Resolved names, each looked up once (parked_on may name the same topic every tick)."""
        names = []
        for topic in topics:
            if topic not in self._resolved:
                self._resolved[topic] = self.node.resolve_topic_name(topic)
            names.append(self._resolved[topic])
        return names

    def _send_parked(self, t_ns: int) -> None:
        """Tell the clock this tick is parked waiting for an input (TickParked)."""
        msg = self._parked
        msg.stamp.sec, msg.stamp.nanosec = divmod(t_ns, NS_PER_S)
        input_ns = t_ns if self._input_ns is None else self._input_ns
        msg.input_stamp.sec, msg.input_stamp.nanosec = divmod(input_ns, NS_PER_S)
        msg.input_topics = self.inputs if self._input_topics is None else self._input_topics
        self._parked_pub.publish(msg)

    def ack(self, t_ns: int) -> bool:
        """Acknowledge a deferred tick; False (and nothing sent) if ``t_ns`` is not the newest."""
        if t_ns != self.last_tick_ns:
            self.node.get_logger().warn(
                f'ignoring ack({format_time(t_ns)}): the newest tick is '
                f"{'none' if self.last_tick_ns is None else format_time(self.last_tick_ns)}")
            return False
        if self.acked_ns != t_ns:
            self._finish(t_ns)
        return True

    def _finish(self, t_ns: int) -> None:
        self.pending_ns = None
        if self.fault_stall_at_ns is not None and t_ns >= self.fault_stall_at_ns:
            if not self._stall_logged:
                self._stall_logged = True
                self.node.get_logger().warn(
                    f'fault injection: not acknowledging ticks from t={format_time(t_ns)} s on')
            return
        if self.fault_slowdown_s > 0.0:
            time.sleep(self.fault_slowdown_s)   # deliberate: a slow participant
        self.acked_ns = t_ns
        self._send(t_ns)

    def set_period(self, period_ns: int, from_ns: int) -> None:
        """Work on (and be waited for at) the ticks at multiples of ``period_ns`` from the tick
        at ``from_ns`` on (a mode change, decided by the node at a tick before ``from_ns``; the
        acknowledgements before it announce ``from_ns`` at the latest, so the clock waits there)."""
        if self.last_tick_ns is not None and from_ns <= self.last_tick_ns:
            raise ValueError(f'a period change from t={format_time(from_ns)} s is in the past '
                             f'(the newest tick is t={format_time(self.last_tick_ns)} s)')
        self._switch = (from_ns, period_ns)

    def period_at(self, t_ns: int) -> int:
        """The lockstep period in force at ``t_ns`` [ns] (0 = every tick)."""
        if self._switch is not None and t_ns >= self._switch[0]:
            return self._switch[1]
        return self.period_ns

    def next_due_ns(self, t_ns: int) -> int:
        """The next tick after ``t_ns`` this node works on [ns]; 0 = the next one (period 0)."""
        if self.follow:
            return clock_core.FOLLOW_NS
        due = clock_core.next_due_ns(t_ns, self.period_at(t_ns))
        if self._switch is not None and t_ns < self._switch[0] and due > self._switch[0]:
            return self._switch[0]
        return due

    def _send(self, t_ns: int) -> None:
        stamp, due = self._ack.stamp, self._ack.next_due
        stamp.sec, stamp.nanosec = divmod(t_ns, NS_PER_S)
        due.sec, due.nanosec = divmod(self.next_due_ns(t_ns), NS_PER_S)
        self._ack_pub.publish(self._ack)

    def _refuse(self, t_ns: int, last: int) -> None:
        self.refused += 1
        first, self._refusing = not self._refusing, True
        if first or self.refused % 100 == 0:
            self.node.get_logger().error(
                f'clock jumped backwards from t={format_time(last)} s to t={format_time(t_ns)} s'
                f' (a restarted clock?): refusing it; this node stays at t={format_time(last)} s'
                f' and ignores ticks until the clock passes it ({self.refused} refused)')

    def _overrun(self, t_ns: int) -> None:
        if not self._warned_overrun:
            self._warned_overrun = True
            self.node.get_logger().warn(
                f'tick t={format_time(t_ns)} s arrived before t={format_time(self.pending_ns)} s'
                ' was acknowledged: the clock is not waiting for this node (paced or fast mode,'
                f" or '{self.name}' is not among its participants)")
        self.pending_ns = None


@dataclass(frozen=True)
class ParticipantParameters:
    """The parameters every lockstep participant declares (``participant_parameters``)."""

    name: str
    period_ns: int
    fault_slowdown_s: float
    fault_stall_at_ns: int | None
    fault_crash_at_ns: int | None


def participant_parameters(node) -> ParticipantParameters:
    """Declare and validate a participant's own parameters (ParameterError names a bad one).

    Called by ``LockstepParticipant``, and on ``gnc_sim.offline_params.OfflineParameters`` by a
    node module's ``declare_parameters`` (the scenario check).
    """
    name = declare(node, 'participant_name', node.get_name(),
                   'Name this node acknowledges ticks under (as listed in the sim '
                   "clock's participants)")
    if not isinstance(name, str) or not name:
        raise ParameterError('participant_name', f'must be a non-empty string, got {name!r}')
    period_ns = _period_ns(declare(
        node, clock_core.PERIOD_PARAMETER, 0.0,
        'Lockstep: this node works on (and the clock waits for it at) the ticks at '
        't = k * period only, and the first tick [s]; 0 = every tick; > 0 must be a whole '
        "multiple of the clock's step_s"))
    slowdown = number('fault_slowdown_s', declare(
        node, 'fault_slowdown_s', 0.0,
        'Fault injection: wall seconds to sleep before each acknowledgement [s]'),
        minimum=0.0)
    stall = _fault_time_ns('fault_stall_at_s', declare(
        node, 'fault_stall_at_s', -1.0,
        'Fault injection: stop acknowledging from this sim time on [s]; negative = off'))
    crash = _fault_time_ns('fault_crash_at_s', declare(
        node, 'fault_crash_at_s', -1.0,
        'Fault injection: exit with code 7 at this sim time [s]; negative = off'))
    return ParticipantParameters(name, period_ns, slowdown, stall, crash)


def _period_ns(value: Any) -> int:
    """``lockstep_period_s`` -> integer ns (>= 0, whole ns); ParameterError if bad."""
    try:
        return clock_core.period_ns_from_seconds(value)
    except clock_core.ConfigError as exc:
        problem = str(exc).split(': ', 1)[1]
        raise ParameterError(clock_core.PERIOD_PARAMETER, problem) from None


def _fault_time_ns(name: str, value: Any) -> int | None:
    seconds = number(name, value)
    return None if seconds < 0.0 else round(seconds * NS_PER_S)


# -- the shell of a node process -----------------------------------------------------------

EXECUTOR_ENV = 'GNC_EXECUTOR'   # 'events' (default) or 'single' (rclpy's SingleThreadedExecutor)
SPIN_TIMEOUT_S = 0.5            # longest wait of one executor turn (exits are checked between)


def make_executor(context=None, kind: str | None = None):
    """rclpy's EventsExecutor (C++, several times faster here) or its SingleThreadedExecutor.

    The EventsExecutor of rclpy 7.1 busy-hangs in ``spin()`` and ``spin_once()`` without a
    timeout; ``spin_node`` therefore always passes one.
    """
    kind = kind or os.environ.get(EXECUTOR_ENV, 'events')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == 'single':
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    raise ValueError(f"{EXECUTOR_ENV}={kind!r}: expected 'events' or 'single'")


def spin_node(node: Node, executor=None, interrupted_code: int = EXIT_OK) -> int:
    """Spin ``node`` until it calls ``request_exit`` or the process is interrupted; exit code."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.task import Future
    executor = executor or make_executor(node.context)
    executor.add_node(node)
    done = Future()
    node._gnc_exit_future = done
    try:
        while not done.done() and rclpy.ok(context=node.context):
            executor.spin_until_future_complete(done, timeout_sec=SPIN_TIMEOUT_S)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else EXIT_ERROR
    except KeyboardInterrupt:
        node._gnc_exit_reason = 'stopped by SIGINT (Ctrl-C)'
        return interrupted_code
    except ExternalShutdownException:
        node._gnc_exit_reason = 'stopped by SIGTERM or SIGINT (ROS shut down)'
        return interrupted_code
    if done.done():
        return done.result()
    node._gnc_exit_reason = 'stopped: ROS shut down (SIGINT or SIGTERM)'
    return interrupted_code


# What an exit code means, for the one line a node logs as it exits (docs/clock-protocol.md).
EXIT_MEANINGS = {
    EXIT_OK: 'done',
    EXIT_ERROR: 'an unexpected error (traceback above)',
    EXIT_BAD_PARAMETER: 'a bad parameter',
    EXIT_ACK_TIMEOUT: 'a lockstep acknowledgement timeout',
    EXIT_FAULT_CRASH: 'fault injection (fault_crash_at_s)',
    EXIT_INTERRUPTED: 'interrupted before the end (SIGINT or SIGTERM)',
}


def exit_line(code: int, reason: str | None) -> str:
    """The one line a node logs as it exits: ``exiting with code 3: <why>``."""
    return f'exiting with code {code}: {reason or EXIT_MEANINGS.get(code, "see above")}'


def _quiet_stop_signals() -> None:
    """From here on SIGINT and SIGTERM are ignored: the process is already ending, and one
    arriving during the clean-up (the orchestrator stops every node as soon as a run fails, maybe
    while this one is ending by itself) would end it in a KeyboardInterrupt traceback instead."""
    import signal
    for signum in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(signum, signal.SIG_IGN)
        except (ValueError, OSError):   # not the main thread
            pass


def run_node(node_class: type, args: Iterable[str] | None = None,
             interrupted_code: int = EXIT_OK) -> None:
    """``main`` of a node process: init, build ``node_class()``, spin, exit with its code.

    A ``ParameterError`` (or the clock's ``ConfigError``) at construction is printed as
    ``<node>: error: parameter 'x': ...`` and exits 2; so is a parameter given (``-p``, a params
    file) that the node does not declare (``refuse_undeclared``: rclpy alone would ignore it).
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    # No rclpy signal handlers: SIGINT / SIGTERM end the spin (node_started's handler) with the
    # context still up, so that the node can publish its final health counts before it exits.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    code = EXIT_ERROR
    try:
        _install_stop_signals(interrupted_code)
        try:
            node = node_class()
            refuse_undeclared(node)
        except ValueError as exc:
            if not hasattr(exc, 'parameter'):
                raise
            name = _node_name(node_class, sys.argv if args is None else list(args))
            print(f'{name}: error: {exc}', file=sys.stderr, flush=True)   # its one line saying why
            code = EXIT_BAD_PARAMETER
            if node is not None:      # built, then refused (refuse_undeclared): as if never built
                node.destroy_node()
                node = None
        else:
            _STOP_NODE[:] = [node]
            node_started(node)
            code = spin_node(node, interrupted_code=interrupted_code)
    except KeyboardInterrupt:
        code = interrupted_code
        if node is not None:
            node._gnc_exit_reason = 'stopped by SIGINT (Ctrl-C)'
    finally:
        _quiet_stop_signals()
        if node is not None:
            _finish_quietly(node)
            _log_exit(node, code)
            node.destroy_node()
        from gnc_sim import authority
        authority.release()          # its private readers (of a node built or half built)
        rclpy.try_shutdown()
    sys.exit(code)


_STOP_NODE: list = []    # the node of this process, for the stop signals' handler


def _install_stop_signals(interrupted_code: int) -> None:
    """SIGINT / SIGTERM: the first ends the node's spin (as ``request_exit`` would, with
    ``interrupted_code``), a second one raises KeyboardInterrupt (a node stuck in a callback)."""
    import signal
    import threading
    if threading.current_thread() is not threading.main_thread():
        return

    def handler(signum, _frame):
        node = _STOP_NODE[0] if _STOP_NODE else None
        done = getattr(node, '_gnc_exit_future', None)
        if done is None or done.done():
            raise KeyboardInterrupt
        node._gnc_exit_code = interrupted_code
        node._gnc_exit_reason = f'stopped by {signal.Signals(signum).name}'
        done.set_result(interrupted_code)

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, handler)


def node_started(node: Node) -> None:
    """After construction: the node's effective configuration, one block (``run_node`` and the
    orchestrator's in-process host call it)."""
    from gnc_sim import health
    health.log_configuration(node)


def node_finished(node: Node) -> None:
    """At the end: the node's final health counts published (gnc_sim.health) and logged."""
    health = getattr(node, '_gnc_health', None)
    if health is not None:
        health.final()


def _finish_quietly(node: Node) -> None:
    try:
        node_finished(node)
    except Exception as exc:  # noqa: BLE001 - the exit code stands; say why the counts are missing
        print(f'{node.get_name()}: final health counts failed: {exc!r}', file=sys.stderr, flush=True)
def _log_exit(node: Node, code: int) -> None:
    """One line saying why the node exits (an error for a failure code, info otherwise)."""
    line = exit_line(code, getattr(node, '_gnc_exit_reason', None))
    try:
        if code in (EXIT_OK, EXIT_INTERRUPTED):
            node.get_logger().info(line)
        else:
            node.get_logger().error(line)
    except Exception:  # noqa: BLE001  (logging after a shutdown must not hide the exit)
        print(f'[{node.get_name()}]: {line}', file=sys.stderr, flush=True)


def _node_name(node_class: type, argv: list[str]) -> str:
    """The node's name as remapped on the command line (``-r __node:=x``), else its default."""
    for arg in reversed(argv):
        for prefix in ('__node:=', '__name:='):
            if arg.startswith(prefix):
                return arg[len(prefix):]
    return getattr(node_class, 'DEFAULT_NAME', node_class.__name__)
