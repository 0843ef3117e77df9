"""Demo controller (``ros2 run gnc_sim demo_controller``, node ``controller``): rate damping.

Answers every gnc_msgs/AttitudeState on /demo/attitude_state with a gnc_msgs/DipoleCommand on
/demo/dipole_command stamped with that state's stamp: m = -k (b x omega) / |b|^2, each axis
clipped to +-``dipole_limit_am2``. As a lockstep participant it acknowledges tick t once it has
answered the state stamped t; a tick whose state has not arrived yet is parked and acknowledged
from the state's callback. A state in another frame than ``body`` is answered with a zero dipole
(counted ``wrong_frame``: the run health, gnc_sim.health; ``commands`` and ``saturated`` are
counted too, as information).

Live parameters (``ros2 param set controller gain 0.0002``): ``gain`` and ``dipole_limit_am2``,
validated by ``controller_params`` and applied from the next tick (``gnc_sim.live_params``).
"""

from __future__ import annotations

from rclpy.node import Node

from gnc_sim import health, lockstep
from gnc_sim.demo import dynamics
from gnc_sim import live_params
from gnc_sim.live_params import LiveParameters

STATE_TOPIC = '/demo/attitude_state'
COMMAND_TOPIC = '/demo/dipole_command'
FRAME = 'body'


def controller_params(node: Node) -> dynamics.ControllerParams:
    """Declare and validate the controller's parameters (ParameterError names a bad one)."""
    d = dynamics.ControllerParams()
    gain = lockstep.number('gain', lockstep.declare(
        node, 'gain', d.gain, 'Rate-damping gain k of m = -k (b x omega)/|b|^2 [N m s]'),
        minimum=0.0)
    limit = lockstep.number('dipole_limit_am2', lockstep.declare(
        node, 'dipole_limit_am2', d.dipole_limit_am2, 'Per-axis dipole saturation [A m^2]'),
        strictly_above=0.0)
    return dynamics.ControllerParams(gain=gain, dipole_limit_am2=limit)


def declare_parameters(node) -> dynamics.ControllerParams:
    """Every parameter the node declares (its own and the lockstep participant's), validated:
    what ``python -m gnc_sim.orchestrator check`` runs offline (docs/architecture.md)."""
    lockstep.participant_parameters(node)
    live_params.declare_schedule(node)
    return controller_params(node)


class DemoController(Node):
    """Rate-damping magnetorquer law; one command per state, stamped with the state's time."""

    DEFAULT_NAME = 'controller'
    LIVE_PARAMETERS = ('gain', 'dipole_limit_am2')

    def __init__(self, **kwargs) -> None:
        super().__init__(self.DEFAULT_NAME, **kwargs)
        from gnc_msgs.msg import AttitudeState, DipoleCommand
        self.params = controller_params(self)
        self.live = LiveParameters(self, controller_params, self._apply_params)
        self._answered_ns: int | None = None     # stamp of the newest state answered
        self._command = DipoleCommand()
        self._command.header.frame_id = FRAME
        self.health = health.Health(self, informational=('commands', 'saturated'),
                                    kinds=('wrong_frame', 'commands', 'saturated'))
        self._command_pub = self.create_publisher(DipoleCommand, COMMAND_TOPIC,
                                                  lockstep.DATA_QOS)
        self.create_subscription(AttitudeState, STATE_TOPIC, self._on_state, lockstep.DATA_QOS)
        self.participant = lockstep.LockstepParticipant(self, self._on_tick, inputs=[STATE_TOPIC])

    def _apply_params(self, params: dynamics.ControllerParams, _changes, _t_ns: int) -> None:
        self.params = params

    def _on_tick(self, t_ns: int) -> bool:
        self.live.at(t_ns)
        return self._answered_ns is not None and self._answered_ns >= t_ns

    def _on_state(self, msg) -> None:
        stamp = lockstep.stamp_to_ns(msg.header.stamp)
        if self._answered_ns is not None and stamp <= self._answered_ns:
            return                                  # a repeat (transient-local replay)
        self.live.at(stamp)
        if msg.header.frame_id == FRAME:
            w, b = msg.angular_velocity_body_radps, msg.magnetic_field_body_t
            dipole, saturated = dynamics.rate_damping_dipole(
                (w.x, w.y, w.z), (b.x, b.y, b.z), self.params.gain, self.params.dipole_limit_am2)
        else:
            self.health.reject('wrong_frame', f'state stamped t={lockstep.format_time(stamp)} s '
                               f'in frame {msg.header.frame_id!r}, expected {FRAME!r}: zero dipole '
                               'commanded')
            dipole, saturated = [0.0, 0.0, 0.0], [False, False, False]
        self.health.count('commands')
        if any(saturated):
            self.health.count('saturated')
        cmd = self._command
        cmd.header.stamp = msg.header.stamp
        cmd.dipole_body_am2.x, cmd.dipole_body_am2.y, cmd.dipole_body_am2.z = dipole
        cmd.saturated = saturated
        self._command_pub.publish(cmd)
        self._answered_ns = stamp
        pending = self.participant.pending_ns
        if pending is not None and pending <= stamp:
            self.participant.ack(pending)


NODE_CLASS = DemoController


def main(args=None) -> None:
    lockstep.run_node(DemoController, args)


if __name__ == '__main__':
    main()
