"""The sim clock node (``ros2 run gnc_sim sim_clock``): publishes /clock in lockstep, paced or
fast mode, with pause / resume / step services and a status topic, and the ROS 2 standard
``simulation_interfaces`` services /step_simulation, /get_simulation_state and
/set_simulation_state (``gnc_sim.clock.standard``). The ROS shell around ``gnc_sim.clock.core``;
the protocol is in docs/clock-protocol.md.
"""

from __future__ import annotations

import time

from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.exceptions import NameValidationException
from rclpy.node import Node
from rclpy.parameter import Parameter

from gnc_sim import authority, health, lockstep
from gnc_sim.clock import core, standard
from gnc_sim.clock.core import format_time

WATCHDOG_PERIOD_S = 0.05     # timeouts, resends, periodic status, exit [s of wall time]
STATUS_PERIOD_S = 0.5        # ClockStatus at least this often [s]
EXIT_LINGER_S = 1.0          # at the end: wait up to this long for the last messages' acks [s]
FAST_BURST_S = 0.01          # fast mode: publish for this long, then let services run [s]
PACED_MIN_PERIOD_S = 0.001   # paced mode: shortest pump period [s]

PARAMETERS = {
    'mode': ('lockstep', "'lockstep' (wait for every participant's ack), 'paced' (real-time "
                         "factor, no acks) or 'fast' (as fast as possible, no acks)"),
    'step_s': (0.1, 'Sim time between ticks [s]; a whole number of nanoseconds'),
    'start_s': (0.0, 'Sim time of tick 0 [s]'),
    'end_s': (None, 'Sim time of the last tick [s]; required, > start_s, a whole number of '
                    'steps after it'),
    'real_time_factor': (1.0, 'Paced mode: sim seconds per wall second (1 = real time)'),
    'participants': ([], 'Lockstep: names of the participants whose acks each tick waits for'),
    'ack_timeout_s': (10.0, 'Lockstep: wall seconds a participant may take to ack a tick'),
    'startup_timeout_s': (30.0, 'Lockstep: wall seconds the participants may take to ack '
                                'tick 0 (they may still be starting)'),
    'start_paused': (False, 'Start paused: no tick until /clock/resume or /clock/step'),
    'ack_senders': ([], "Lockstep: an ack (or parked note) naming a participant is taken only from "
                        "the node of that name; 'participant=node' names another node (a "
                        "participant renamed by its participant_name), 'participant=*' or '*' "
                        'alone takes them from any sender'),
}


def declare_parameters(node) -> core.ClockConfig:
    """Declare the clock's parameters and check them with the clock's arithmetic (ConfigError
    names a bad one): the node's start-up, and ``check`` offline (docs/architecture.md)."""
    values = {name: lockstep.declare(node, name, default, text)
              for name, (default, text) in PARAMETERS.items()}
    return core.config_from_parameters(values)


def _steady() -> RclpyClock:
    return RclpyClock(clock_type=ClockType.STEADY_TIME)


class _Later:
    """A StepSimulation answer still to come: its response, the steps it waits for, and (once
    the executor has tried to send it) the request's header to send it with."""

    def __init__(self, response, pending: standard.PendingStep) -> None:
        self.response = response
        self.pending = pending
        self.header = None


def _answer_later(service, waiting: list):
    """Let ``service``'s callback answer later by returning a ``_Later``.

    The standard's StepSimulation answers once the steps are done, but a callback must not wait
    (every tick and ack of this clock goes through the same executor), and rclpy's
    EventsExecutor does not run coroutine callbacks. Both executors hand the callback's return
    value to ``service.send_response(response, header)``: a ``_Later`` is parked there with its
    header, and the clock sends the real answer with rclpy's own ``send_response`` when it is
    known (``SimClock._settle_steps``). Returns that ``send_response``.
    """
    send = service.send_response

    def send_or_park(response, header) -> None:
        if isinstance(response, _Later):
            response.header = header
            waiting.append(response)
        else:
            send(response, header)
    service.send_response = send_or_park
    return send


class SimClock(Node):
    """Publishes tick k of /clock at t_k = start + k * step; see the module docstring."""

    DEFAULT_NAME = 'sim_clock'

    def __init__(self, **kwargs) -> None:
        super().__init__(self.DEFAULT_NAME, **kwargs)
        self._own_time_source()     # (before any declaration: that installs the read-only guard)
        self.config = declare_parameters(self)
        self.core = core.ClockCore(self.config)
        self._exit_code: int | None = None
        self._exit_deadline = 0.0
        self._next_status_s = 0.0
        self._unknown_warned: set[str] = set()
        self._future_warned = False
        self._steps_due: list[_Later] = []     # StepSimulation calls not answered yet
        # wrong_sender: an ack or parked note naming a participant, from another node (ignored)
        self.health = health.Health(self, kinds=('wrong_sender',))
        self._make_interfaces()
        self.get_logger().info(self._describe())

    # -- set-up -----------------------------------------------------------------------------

    def _own_time_source(self) -> None:
        """The clock is the source of sim time: it runs on wall time whatever use_sim_time says.

        (With use_sim_time it would subscribe to its own /clock: one wasted callback per tick.
        Called before the first ``lockstep.declare``, whose guard refuses setting a declared
        parameter that is not live: use_sim_time is declared by rclpy with the node.)
        """
        if self.get_parameter('use_sim_time').value:
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])

    def _make_interfaces(self) -> None:
        from gnc_msgs.msg import ClockStatus, TickAck, TickParked
        from gnc_msgs.srv import StepClock
        from rosgraph_msgs.msg import Clock
        from std_srvs.srv import Trigger
        self._tick = Clock()
        self._clock_pub = self.create_publisher(Clock, lockstep.CLOCK_TOPIC, lockstep.CLOCK_QOS)
        self._status_pub = self.create_publisher(ClockStatus, lockstep.STATUS_TOPIC,
                                                 lockstep.STATUS_QOS)
        self._status_type = ClockStatus
        if self.config.lockstep:
            senders = {p: self.config.ack_sender(p) for p in self.config.participants}

            def sender_of(msg) -> str:      # the node that may speak for msg.participant
                return senders.get(msg.participant, msg.participant)
            if all(node == authority.ANY_SENDER for node in senders.values()):
                sender_of = authority.ANY_SENDER     # ack_senders ['*']: plain subscriptions
            self.ack_authority = authority.AuthorizedSubscription(
                self, TickAck, lockstep.ACK_TOPIC, lockstep.ACK_QOS, sender_of,
                self._on_ack_from)
            self.parked_authority = authority.AuthorizedSubscription(
                self, TickParked, lockstep.PARKED_TOPIC, lockstep.ACK_QOS, sender_of,
                self._on_parked_from)
        self.create_service(Trigger, lockstep.PAUSE_SERVICE, self._on_pause)
        self.create_service(Trigger, lockstep.RESUME_SERVICE, self._on_resume)
        self.create_service(StepClock, lockstep.STEP_SERVICE, self._on_step)
        self._make_standard_services()
        self.create_timer(WATCHDOG_PERIOD_S, self._on_watchdog, clock=_steady())
        if not self.config.lockstep:
            self.create_timer(self._pump_period_s(), self._on_pump, clock=_steady())

    def _make_standard_services(self) -> None:
        """The ROS 2 standard simulation_interfaces services (docs/clock-protocol.md)."""
        from simulation_interfaces.srv import (GetSimulationState, SetSimulationState,
                                               StepSimulation)
        step = self.create_service(StepSimulation, standard.STEP_SERVICE,
                                   self._on_step_simulation)
        self._send_step_answer = _answer_later(step, self._steps_due)
        self.create_service(GetSimulationState, standard.GET_STATE_SERVICE,
                            self._on_get_simulation_state)
        self.create_service(SetSimulationState, standard.SET_STATE_SERVICE,
                            self._on_set_simulation_state)

    def _pump_period_s(self) -> float:
        if self.config.mode == 'fast':
            return PACED_MIN_PERIOD_S
        return max(PACED_MIN_PERIOD_S, self.config.tick_wall_s())

    def _describe(self) -> str:
        cfg = self.config
        text = (f'{cfg.mode} clock: t={format_time(cfg.start_ns)}..{format_time(cfg.end_ns)} s '
                f'in steps of {format_time(cfg.step_ns)} s ({cfg.tick_count} ticks)')
        if cfg.lockstep:
            text += (f', participants {list(cfg.participants)}, ack timeout '
                     f'{cfg.ack_timeout_s} s')
        elif cfg.mode == 'paced':
            text += f', real-time factor {cfg.real_time_factor}'
        return text + (', paused' if cfg.start_paused else '')

    # -- ticks ------------------------------------------------------------------------------

    def _publish_ready(self, now_s: float, early_s: float = 0.0) -> None:
        """Publish every tick that may go out now (fast mode: for at most FAST_BURST_S)."""
        burst_end = now_s + FAST_BURST_S
        while self.core.can_publish(now_s, early_s):
            self._send_tick(self.core.publish(now_s))
            if self.core.ended:
                self._finish()
                return
            if self.config.mode == 'fast':
                now_s = time.monotonic()
                if now_s > burst_end:
                    return

    def _send_tick(self, t_ns: int) -> None:
        self.health.on_tick(t_ns)     # /diagnostics if a warning count changed (gnc_sim.health)
        stamp = self._tick.clock
        stamp.sec, stamp.nanosec = divmod(t_ns, core.NS_PER_S)
        self._clock_pub.publish(self._tick)

    def _on_ack_from(self, msg, accepted: bool, sender: str) -> None:
        if accepted:
            self._on_ack(msg)
        else:
            self._wrong_sender('acknowledgement', lockstep.ACK_TOPIC, msg, sender)

    def _on_parked_from(self, msg, accepted: bool, sender: str) -> None:
        if accepted:
            self._on_parked(msg)
        else:
            self._wrong_sender('parked note', lockstep.PARKED_TOPIC, msg, sender)

    def _wrong_sender(self, what: str, topic: str, msg, sender: str) -> None:
        """An ack or parked note naming a participant, sent by another node: counted, logged,
        and nothing else (the clock goes on waiting for the participant itself)."""
        claimed = msg.participant
        expected = self.ack_authority.expected(msg)
        self.health.reject(
            'wrong_sender',
            f'{what} on {topic} of tick t={format_time(lockstep.stamp_to_ns(msg.stamp))} s as '
            f'participant {claimed!r} from {sender!r} rejected: only node {expected!r} speaks for '
            f"{claimed!r} (parameter ack_senders)", f'{sender} as {claimed}')

    def _on_ack(self, msg) -> None:
        stamp, due = msg.stamp, msg.next_due
        result = self.core.acknowledge(msg.participant, stamp.sec * core.NS_PER_S + stamp.nanosec,
                                       due.sec * core.NS_PER_S + due.nanosec)
        if result == core.COMPLETE:
            if self.core.finished:
                self._finish()
            else:
                self._publish_ready(time.monotonic())
            self._settle_steps()
        elif result in (core.UNKNOWN, core.FUTURE):
            self._odd_ack(result, msg)
        elif result == core.BAD_PERIOD:
            self.get_logger().error(self.core.error)
            self._end(lockstep.EXIT_BAD_PARAMETER)

    def _on_parked(self, msg) -> None:
        """A participant parked a tick waiting for an input (names the right culprit)."""
        self.core.note_parked(msg.participant, lockstep.stamp_to_ns(msg.stamp),
                              lockstep.stamp_to_ns(msg.input_stamp), msg.input_topics)

    def _producers_of(self, topic: str) -> list[str]:
        """The participants whose node publishes ``topic`` now (the graph; a participant whose
        sender is '*' cannot be told and is left out), for the timeout's culprit. A name that is
        no valid topic (a participant's bug: the note's text is not checked on arrival) has no
        known producer: the rule falls back as for a note without topics."""
        try:
            endpoints = self.get_publishers_info_by_topic(topic)
        except (ValueError, NameValidationException):
            return []
        nodes = [f"{e.node_namespace.rstrip('/')}/{e.node_name}" for e in endpoints]
        return [p for p in self.config.participants
                if (sender := self.config.ack_sender(p)) != authority.ANY_SENDER
                and any(authority.matches(n, sender) for n in nodes)]

    def _odd_ack(self, result: str, msg) -> None:
        t_ns = lockstep.stamp_to_ns(msg.stamp)
        if result == core.UNKNOWN and msg.participant not in self._unknown_warned:
            self._unknown_warned.add(msg.participant)
            self.get_logger().warn(
                f"ignoring acks from '{msg.participant}': not a declared participant "
                f'(participants: {list(self.config.participants)})')
        elif result == core.FUTURE and not self._future_warned:
            self._future_warned = True
            self.get_logger().warn(
                f"'{msg.participant}' acknowledged t={format_time(t_ns)} s, which this clock "
                'has not published (is another clock running in this ROS domain?)')

    def _on_pump(self) -> None:
        """Paced and fast mode: publish what is due."""
        if self._exit_code is None:
            self._publish_ready(time.monotonic(), early_s=self._pump_period_s() / 2)

    def _on_watchdog(self) -> None:
        now_s = time.monotonic()
        self._settle_steps()       # (paced and fast mode, a failed run: answered from here)
        if self._exit_code is not None:
            self._maybe_exit(now_s)
            return
        if self.config.lockstep:
            error = self.core.check_timeout(now_s, self._producers_of)
            if error:
                self.get_logger().error(error)
                self._end(lockstep.EXIT_ACK_TIMEOUT)
                return
            if self.core.should_resend(now_s):
                self._send_tick(self.core.last_ns)
            self._publish_ready(now_s)
        if now_s >= self._next_status_s:
            self._publish_status()

    # -- status and the end -----------------------------------------------------------------

    def _publish_status(self) -> None:
        msg = self._status_type()
        lockstep.time_msg(self.core.stamp_ns, msg.stamp)
        lockstep.time_msg(self.config.end_ns, msg.end)
        msg.ticks = self.core.ticks_published
        msg.mode = self.config.mode
        msg.paused = self.core.paused
        msg.finished = self.core.finished
        msg.waiting_for = self.core.waiting_for()
        msg.late = list(self.core.late)
        msg.error = self.core.error
        self._status_pub.publish(msg)
        self._next_status_s = time.monotonic() + STATUS_PERIOD_S

    def _finish(self) -> None:
        now_s = time.monotonic()
        ticks = self.core.ticks_published
        wall_s = now_s - (self.core.first_sent_s or now_s)
        rate = self.core.rate_after_first(now_s)
        pace = '' if rate is None else f', {rate:.0f} ticks/s after tick 0'
        if self.config.lockstep:
            pace += f' ({self.core.resends} resends)'
        self.get_logger().info(
            f'finished at t={format_time(self.core.stamp_ns)} s: {ticks} ticks in {wall_s:.3f} s '
            f'wall{pace}')
        self._end(lockstep.EXIT_OK)

    def _end(self, code: int) -> None:
        """Final status now; exit once it (and the last tick) is acknowledged, or after 1 s."""
        self._publish_status()
        self._exit_code = code
        self._exit_deadline = time.monotonic() + EXIT_LINGER_S

    def _maybe_exit(self, now_s: float) -> None:
        zero = Duration(seconds=0)
        delivered = self._status_pub.wait_for_all_acked(zero) and \
            self._clock_pub.wait_for_all_acked(zero)
        if delivered or now_s > self._exit_deadline:
            reason = self.core.error or ('the run finished' if self.core.finished else None)
            lockstep.request_exit(self, self._exit_code, reason)

    # -- services ---------------------------------------------------------------------------

    def _on_pause(self, _request, response):
        response.success, response.message = self.core.pause()
        self._log_service('pause', response)
        return response

    def _on_resume(self, _request, response):
        response.success, response.message = self.core.resume(time.monotonic())
        self._log_service('resume', response)
        if response.success:
            self._publish_ready(time.monotonic())
        return response

    def _on_step(self, request, response):
        response.success, response.message, target_ns = self.core.step(int(request.ticks))
        lockstep.time_msg(target_ns, response.stamp)
        self._log_service('step', response)
        if response.success:
            self._publish_ready(time.monotonic())
        return response

    def _log_service(self, what: str, response) -> None:
        self._log_answer(what, response.success, response.message)

    def _log_answer(self, what: str, ok: bool, message: str) -> None:
        # (rclpy wants one severity per call site.)
        if ok:
            self.get_logger().info(f'{what}: {message}')
        else:
            self.get_logger().warn(f'{what} refused: {message}')
        if self._exit_code is None:
            self._publish_status()

    # -- the standard's services (simulation_interfaces) --------------------------------------

    def _on_step_simulation(self, request, response):
        code, message, pending = standard.begin_step(self.core, int(request.steps))
        self._log_answer('step_simulation', code == standard.OK, message)
        if pending is None:
            return self._result(response, code, message)
        self._publish_ready(time.monotonic())
        return _Later(response, pending)     # answered by _settle_steps once the steps are done

    def _settle_steps(self) -> None:
        """Answer every StepSimulation call whose steps are done (or cannot be any more)."""
        for later in list(self._steps_due):
            outcome = standard.step_outcome(self.core, later.pending)
            if outcome is None:
                continue
            self._steps_due.remove(later)
            self._result(later.response, *outcome)
            self._send_step_answer(later.response, later.header)
            if outcome[0] != standard.OK:
                self.get_logger().warn(f'step_simulation: {outcome[1]}')

    def _on_get_simulation_state(self, _request, response):
        response.state.state, message = standard.current_state(self.core)
        return self._result(response, standard.OK, message)

    def _on_set_simulation_state(self, request, response):
        before = self.core.paused
        code, message = standard.set_state(self.core, int(request.state.state), time.monotonic())
        self._log_answer(f'set_simulation_state {standard.state_name(request.state.state)}',
                         code == standard.OK, message)
        if before and not self.core.paused:
            self._publish_ready(time.monotonic())
        return self._result(response, code, message)

    @staticmethod
    def _result(response, code: int, message: str):
        response.result.result = code
        response.result.error_message = '' if code == standard.OK else message
        return response


NODE_CLASS = SimClock


def main(args=None) -> None:
    lockstep.run_node(SimClock, args, interrupted_code=lockstep.EXIT_INTERRUPTED)


if __name__ == '__main__':
    main()
