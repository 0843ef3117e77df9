"""Mission manager (``ros2 run gnc_mission mission_manager``, node ``mission_manager``): the mission's phases.

Flight software: it decides the phase (detumble -> rendezvous -> hold, or failed) from what the
spacecraft knows, and publishes it on ``/mission/phase`` (gnc_msgs/MissionPhase, reliable,
transient-local: a late subscriber, ``ros2 topic echo`` included, gets the current phase at once).
The logic is :mod:`gnc_mission.phases`.

Inputs:
- ``/attitude/state`` (gnc_msgs/AttitudeState, frame 'body'): |omega| of each state. As a lockstep
  participant the manager parks every tick until the state stamped at that tick has arrived, so the
  detumble -> rendezvous change is decided at a tick that does not depend on the machine: the
  change is published before the tick is acknowledged, stamped with that tick;
- ``/guidance/status`` (gnc_msgs/GuidanceStatus): the velocity-matching impulse (kind 'match') starts
  the hold; a failed online design (kind 'design', fallback) fails the mission. These changes are
  stamped with the status's own stamp.

Bad input: a state in another frame than 'body' or with NaN rates is rejected (logged, counted) and
treated as still tumbling; a guidance status from another node than ``status_sender`` (default
``guidance``; ``'*'`` any) or in another frame than 'eci' is rejected (counted ``wrong_sender`` /
``wrong_frame``); an out-of-order state is ignored (logged). Parameters are validated at
start-up (exit 2 naming the parameter).

Live parameters (``ros2 param set mission_manager dwell_s 200.0``): ``rate_threshold_radps`` and
``dwell_s``, validated by ``manager_config`` and applied from the next tick
(``gnc_sim.live_params``; a dwell already begun keeps its start).
"""

from __future__ import annotations

import math

from rclpy.node import Node

from gnc_sim import authority, health, live_params, lockstep
from gnc_sim.live_params import LiveParameters

from gnc_mission import phases

PHASE_TOPIC = '/mission/phase'
ATTITUDE_TOPIC = '/attitude/state'
STATUS_TOPIC = '/guidance/status'
ATTITUDE_FRAME = 'body'
STATUS_FRAME = 'eci'          # GuidanceStatus: the frame of guidance's predictions
RATE_HISTORY = 10_000    # ticks of |omega| kept to stamp guidance-caused changes (a status arrives within a few)


def manager_config(node) -> tuple[float, float]:
    """Declare (on a Node) or read (OfflineParameters) and validate (rate threshold [rad/s],
    dwell [s]); ParameterError names a bad one."""
    threshold = lockstep.number('rate_threshold_radps', lockstep.declare(
        node, 'rate_threshold_radps', 1e-3, 'Detumbled when the body rate |omega| stays below this '
        '[rad/s] for dwell_s'), strictly_above=0.0)
    dwell = lockstep.number('dwell_s', lockstep.declare(
        node, 'dwell_s', 300.0, 'Sim time |omega| must stay below rate_threshold_radps before the '
        'rendezvous phase begins [s]'), minimum=0.0)
    return threshold, dwell


def declare_status_sender(node) -> str:
    """``status_sender``: the only node whose guidance status the phases follow (gnc_sim.authority)."""
    return authority.declare_commander(node, 'status_sender', 'guidance', STATUS_TOPIC)


def declare_parameters(node) -> tuple[float, float]:
    """Every parameter the node declares (its own and the lockstep participant's), validated:
    what ``python -m gnc_sim.orchestrator check`` runs offline (docs/architecture.md)."""
    lockstep.participant_parameters(node)
    live_params.declare_schedule(node)
    declare_status_sender(node)
    return manager_config(node)


def delivered_topics(_config) -> list[str]:
    """The topics this node publishes with ``lockstep.publish_delivered``, for the run's Fast DDS
    profile (gnc_sim.orchestrator.scenario.delivered_topics)."""
    return [PHASE_TOPIC]


class MissionManager(Node):
    """Publishes the mission phase; decides detumble -> rendezvous on the tick it happens."""

    DEFAULT_NAME = 'mission_manager'
    LIVE_PARAMETERS = ('rate_threshold_radps', 'dwell_s')

    def __init__(self, **kwargs) -> None:
        super().__init__(self.DEFAULT_NAME, **kwargs)
        from gnc_msgs.msg import AttitudeState, GuidanceStatus, MissionPhase
        threshold, dwell = manager_config(self)
        self.machine = phases.PhaseMachine(threshold, dwell)
        self.live = LiveParameters(self, manager_config, self._apply_config)
        self.health = health.Health(self, kinds=('rejected_state', 'old_state', 'wrong_frame',
                                                 'wrong_sender', 'rejected_status'))
        self._rates: dict[int, float] = {}       # stamp -> |omega| received, not yet used by a tick
        self._used: dict[int, float] = {}        # stamp -> |omega| of the recent ticks (for guidance's reports)
        self._statuses: list = []                # guidance statuses stamped after the newest tick decided
        self._newest_ns: int | None = None
        self._msg_type = MissionPhase
        self._phase_pub = self.create_publisher(MissionPhase, PHASE_TOPIC, lockstep.DATA_QOS)
        self.create_subscription(AttitudeState, ATTITUDE_TOPIC, self._on_state, lockstep.DATA_QOS)
        self.status_authority = authority.AuthorizedSubscription(
            self, GuidanceStatus, STATUS_TOPIC, lockstep.DATA_QOS,
            declare_status_sender(self), self._on_status)
        self.participant = lockstep.LockstepParticipant(self, self._on_tick, inputs=[ATTITUDE_TOPIC])
        self.get_logger().info(f'mission manager: rendezvous once |omega| < {threshold:g} rad/s for '
                               f'{dwell:g} s; hold after the velocity-matching impulse')

    # --- ticks ------------------------------------------------------------------------------------
    def _apply_config(self, config: tuple[float, float], _changes, _t_ns: int) -> None:
        """A live change: the machine's threshold and dwell from this tick on."""
        fresh = phases.PhaseMachine(*config)
        self.machine.rate_threshold, self.machine.dwell_ns = fresh.rate_threshold, fresh.dwell_ns

    def _on_tick(self, t_ns: int) -> bool:
        self.live.at(t_ns)
        return self._use_state(t_ns)

    def _use_state(self, t_ns: int) -> bool:
        """Decide on the state stamped t_ns if it is here (True: the tick is done)."""
        if t_ns not in self._rates:
            return False
        self.live.at(t_ns)
        rate = self._rates.pop(t_ns)
        self._rates = {t: r for t, r in self._rates.items() if t > t_ns}
        self._used[t_ns] = rate
        while len(self._used) > RATE_HISTORY:
            self._used.pop(next(iter(self._used)))
        change = self.machine.on_attitude(t_ns, rate)
        if change is not None:
            self._publish(change)
        due = [m for m in self._statuses if lockstep.stamp_to_ns(m.header.stamp) <= t_ns]
        self._statuses = [m for m in self._statuses if lockstep.stamp_to_ns(m.header.stamp) > t_ns]
        for msg in due:
            self._decide_status(msg)
        return True

    # --- input ------------------------------------------------------------------------------------
    def _on_state(self, msg) -> None:
        stamp = lockstep.stamp_to_ns(msg.header.stamp)
        if self._newest_ns is not None and stamp <= self._newest_ns:
            if stamp < self._newest_ns:
                self._count('old_state', f'attitude state stamped t={lockstep.format_time(stamp)} s is older '
                                         f'than t={lockstep.format_time(self._newest_ns)} s: ignored')
            return
        self._newest_ns = stamp
        w = msg.angular_velocity_body_radps
        rate = math.sqrt(w.x * w.x + w.y * w.y + w.z * w.z)
        if msg.header.frame_id != ATTITUDE_FRAME or not math.isfinite(rate):
            wrong_frame = msg.header.frame_id != ATTITUDE_FRAME
            why = (f"header.frame_id {msg.header.frame_id!r}, expected '{ATTITUDE_FRAME}'"
                   if wrong_frame else 'angular velocity contains NaN or Inf')
            self._count('wrong_frame' if wrong_frame else 'rejected_state',
                        f'attitude state stamped t={lockstep.format_time(stamp)} s rejected: '
                        f'{why}; counted as still tumbling')
            rate = math.inf
        self._rates[stamp] = rate
        pending = self.participant.pending_ns
        if pending is not None and pending == stamp and self._use_state(stamp):
            self.participant.ack(stamp)

    def _on_status(self, msg, accepted: bool = True, sender: str = '') -> None:
        """A guidance status is decided once this node has decided the tick of its stamp (so the
        phase record, |omega| at that stamp included, does not depend on which arrived first).
        Only guidance's (``status_sender``) count, in frame 'eci'."""
        stamp = lockstep.stamp_to_ns(msg.header.stamp)
        if not accepted:
            self._count('wrong_sender', f'guidance status on {STATUS_TOPIC} stamped t={lockstep.format_time(stamp)} s '
                                        f'from {sender!r} rejected: only {self.status_authority.allowed!r} reports '
                                        'to this node (parameter status_sender)', sender)
            return
        if msg.header.frame_id != STATUS_FRAME:
            self._count('wrong_frame', f'guidance status stamped t={lockstep.format_time(stamp)} s rejected: '
                                       f"header.frame_id {msg.header.frame_id!r}, expected '{STATUS_FRAME}'")
            return
        newest = next(reversed(self._used), None)
        if newest is None or lockstep.stamp_to_ns(msg.header.stamp) > newest:
            self._statuses.append(msg)
        else:
            self._decide_status(msg)

    def _decide_status(self, msg) -> None:
        stamp = lockstep.stamp_to_ns(msg.header.stamp)
        change = self.machine.on_guidance(stamp, msg.kind, bool(msg.fallback), msg.message, float(msg.predicted_miss_m),
                                          self._used.get(stamp, math.nan))
        if change is not None:
            self._publish(change)

    def _count(self, kind: str, text: str, sender: str | None = None) -> None:
        self.health.reject(kind, text, sender)

    # --- output -----------------------------------------------------------------------------------
    def _publish(self, change: phases.PhaseChange) -> None:
        msg = self._msg_type()
        lockstep.time_msg(change.t_ns, msg.header.stamp)
        msg.phase = change.phase
        msg.name = change.name
        msg.reason = change.reason
        msg.sequence = change.sequence
        msg.body_rate_radps = change.body_rate_radps
        # in every subscriber's cache before this tick is acknowledged: guidance's design tick and
        # the attitude loop's switch then come at the same tick in every run, however loaded
        lockstep.publish_delivered(self, self._phase_pub, msg, f'phase {change.name} at t={lockstep.format_time(change.t_ns)} s')
        text = f'phase {change.name} at t={lockstep.format_time(change.t_ns)} s: {change.reason}'
        if change.phase == phases.FAILED:     # (rclpy refuses two severities from one call site)
            self.get_logger().error(text)
        else:
            self.get_logger().info(text)



NODE_CLASS = MissionManager


def main(args=None) -> None:
    lockstep.run_node(MissionManager, args)


if __name__ == '__main__':
    main()
