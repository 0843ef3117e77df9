"""The attitude loop's control-period change when the mission leaves its detumble phase (the
ROS side of :class:`gnc_core.detumble.sampled.ControlSchedule`, shared by the detumble controller
and the attitude plant so that both switch at the same tick from the same /mission/phase message)."""

from __future__ import annotations

from gnc_core.detumble import sampled

from . import authority, lockstep

PHASE_TOPIC = '/mission/phase'


def subscribe_phase(node, phase_sender: str, on_phase):
    """The node's /mission/phase subscription for the switch, taking the phase only from
    ``phase_sender`` (the mission manager): another sender's phase is rejected and counted
    (``wrong_sender`` in the node's ``health``), never acted on."""
    from gnc_msgs.msg import MissionPhase

    def on_message(msg, accepted: bool, sender: str) -> None:
        if not accepted:
            node.health.reject('wrong_sender', f'mission phase {msg.name!r} on {PHASE_TOPIC} from {sender!r} '
                                               f'rejected: only {phase_sender!r} sets the phase (parameter '
                                               'phase_sender)', sender)
            return
        on_phase(msg)

    return authority.AuthorizedSubscription(node, MissionPhase, PHASE_TOPIC, lockstep.DATA_QOS, phase_sender,
                                            on_message)


def switch_from_phase(node, schedule: sampled.ControlSchedule, phase_msg, period_ns: int) -> int:
    """Fix ``schedule``'s switch from a phase message and set the node's lockstep period to
    ``period_ns`` from it; returns the switch time [ns]. The controller and the attitude plant
    both call it with the same message, so they switch at the same tick. A phase message that
    arrives after its switch tick has been worked on is logged as an error (the run is then not
    reproducible) and the switch is the next whole multiple after the newest tick."""
    decided = lockstep.stamp_to_ns(phase_msg.header.stamp)
    last = node.participant.last_tick_ns
    switch = schedule.switch_after(decided)
    if last is not None and switch <= last:
        node.get_logger().error(
            f'the phase change at t={lockstep.format_time(decided)} s arrived at t={lockstep.format_time(last)} s, '
            f'after its control-period switch at t={lockstep.format_time(switch)} s: switching later, '
            'the run is not reproducible')
        schedule.switch_ns = None
        switch = schedule.switch_after(last)
    node.participant.set_period(period_ns, switch)
    return switch
