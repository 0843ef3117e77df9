"""Demo plant (``ros2 run gnc_sim demo_plant``, node ``plant``): a body spinning about body z.

Every tick t_k it publishes gnc_msgs/AttitudeState on /demo/attitude_state stamped t_k. To step
[t_k, t_k+1) it holds the gnc_msgs/DipoleCommand stamped t_k (zero-order hold): at tick k+1 it
integrates once that command is there; if it is not there yet, the tick is parked and finished
(and acknowledged) in the command's callback. Physics in ``gnc_sim.demo.dynamics``.

Commands are taken only from the node ``command_sender`` names (default ``controller``; ``'*'``
any sender, gnc_sim.authority) and only in frame ``body``: others are rejected, counted
(``wrong_sender`` with the sender, ``wrong_frame``: the run health, gnc_sim.health) and logged,
and the plant goes on waiting for its controller's command.
"""

from __future__ import annotations

from rclpy.node import Node

from gnc_sim import authority, health, lockstep
from gnc_sim.demo import dynamics

STATE_TOPIC = '/demo/attitude_state'
COMMAND_TOPIC = '/demo/dipole_command'
FRAME = 'body'


def declare_command_sender(node) -> str:
    """``command_sender``: the only node whose dipole commands are applied (gnc_sim.authority)."""
    return authority.declare_commander(node, 'command_sender', 'controller', COMMAND_TOPIC)


def plant_params(node: Node) -> dynamics.PlantParams:
    """Declare and validate the plant's parameters (ParameterError names a bad one)."""
    d = dynamics.PlantParams()
    inertia = lockstep.number('inertia_kgm2', lockstep.declare(
        node, 'inertia_kgm2', d.inertia_kgm2, 'Inertia about the spin (body z) axis [kg m^2]'),
        strictly_above=0.0)
    rate = lockstep.number('initial_rate_radps', lockstep.declare(
        node, 'initial_rate_radps', d.initial_rate_radps, 'Spin rate at the first tick [rad/s]'))
    field = lockstep.vector3('field_body_t', lockstep.declare(
        node, 'field_body_t', list(d.field_body_t),
        'Magnetic field, constant in body axes (x, y, z) [T]'))
    std = lockstep.number('disturbance_torque_std_nm', lockstep.declare(
        node, 'disturbance_torque_std_nm', d.disturbance_torque_std_nm,
        'Standard deviation of the random disturbance torque about z, one draw per step [N m]'),
        minimum=0.0)
    seed = lockstep.integer('seed', lockstep.declare(
        node, 'seed', d.seed, 'Seed of the disturbance stream'))
    return dynamics.PlantParams(inertia_kgm2=inertia, initial_rate_radps=rate,
                                field_body_t=field, disturbance_torque_std_nm=std, seed=seed)


def declare_parameters(node) -> dynamics.PlantParams:
    """Every parameter the node declares (its own and the lockstep participant's), validated:
    what ``python -m gnc_sim.orchestrator check`` runs offline (docs/architecture.md)."""
    lockstep.participant_parameters(node)
    params = plant_params(node)
    declare_command_sender(node)
    return params


class DemoPlant(Node):
    """Publishes the spinning body's state each tick; applies dipole commands (ZOH)."""

    DEFAULT_NAME = 'plant'

    def __init__(self, **kwargs) -> None:
        super().__init__(self.DEFAULT_NAME, **kwargs)
        from gnc_msgs.msg import AttitudeState, DipoleCommand
        self.params = plant_params(self)
        self.plant = dynamics.SpinPlant(self.params)
        self._commands: dict[int, list[float]] = {}   # stamp [ns] -> dipole [A m^2]
        self._latest_command: tuple[int, list[float]] | None = None
        self._parked_ns: int | None = None             # tick waiting for its command
        self._state = AttitudeState()
        self._state.header.frame_id = FRAME
        self._state.magnetic_field_body_t.x, self._state.magnetic_field_body_t.y, \
            self._state.magnetic_field_body_t.z = self.params.field_body_t
        self._state_pub = self.create_publisher(AttitudeState, STATE_TOPIC, lockstep.DATA_QOS)
        self.health = health.Health(self, kinds=('wrong_sender', 'wrong_frame'))
        self.authority = authority.AuthorizedSubscription(
            self, DipoleCommand, COMMAND_TOPIC, lockstep.DATA_QOS, declare_command_sender(self),
            self._on_command)
        self.participant = lockstep.LockstepParticipant(self, self._on_tick)

    def _on_tick(self, t_ns: int) -> bool:
        if self.plant.t_ns is None:
            self.plant.start(t_ns)
            self._publish()
            return True
        if self._parked_ns is not None:
            self._unpark_with_latest()   # paced/fast mode only: the clock did not wait
        self._parked_ns = t_ns
        return self._try_step()

    def _try_step(self) -> bool:
        """Step to the parked tick if its command (stamped at the state's time) is here."""
        dipole = self._commands.pop(self.plant.t_ns, None)
        if dipole is None:
            self.participant.parked_on(self.plant.t_ns, [COMMAND_TOPIC])   # the command of the previous tick
            return False
        self._step(dipole)
        return True

    def _step(self, dipole) -> None:
        self.plant.step(self._parked_ns, dipole)
        self._parked_ns = None
        self._publish()
        self._commands = {t: m for t, m in self._commands.items() if t >= self.plant.t_ns}

    def _unpark_with_latest(self) -> None:
        """A new tick came while parked: hold the newest command we have (or none)."""
        latest = self._latest_command
        self.get_logger().warn(
            f'no command for t={lockstep.format_time(self.plant.t_ns)} s before the next tick; '
            'holding the newest one (not in lockstep?)', once=True)
        self._step(latest[1] if latest else [0.0, 0.0, 0.0])

    def _on_command(self, msg, accepted: bool = True, sender: str = '') -> None:
        stamp = lockstep.stamp_to_ns(msg.header.stamp)
        if not accepted:
            self.health.reject('wrong_sender', f'command on {COMMAND_TOPIC} stamped '
                               f't={lockstep.format_time(stamp)} s from {sender!r} rejected: only '
                               f'{self.authority.allowed!r} commands this plant (parameter '
                               'command_sender)', sender)
            return
        if msg.header.frame_id != FRAME:
            self.health.reject('wrong_frame', f'command stamped t={lockstep.format_time(stamp)} s '
                               f'rejected: header.frame_id {msg.header.frame_id!r}, expected '
                               f'{FRAME!r}')
            return
        dipole = [msg.dipole_body_am2.x, msg.dipole_body_am2.y, msg.dipole_body_am2.z]
        if self._latest_command is None or stamp >= self._latest_command[0]:
            self._latest_command = (stamp, dipole)
        if self.plant.t_ns is None or stamp < self.plant.t_ns:
            return                       # for a step already taken
        self._commands[stamp] = dipole
        if self._parked_ns is not None:
            parked = self._parked_ns
            if self._try_step():
                self.participant.ack(parked)

    def _publish(self) -> None:
        msg = self._state
        lockstep.time_msg(self.plant.t_ns, msg.header.stamp)
        q = msg.q_orbit_to_body
        q.x, q.y, q.z, q.w = self.plant.q_orbit_to_body()
        msg.angular_velocity_body_radps.z = self.plant.rate_radps
        self._state_pub.publish(msg)


NODE_CLASS = DemoPlant


def main(args=None) -> None:
    lockstep.run_node(DemoPlant, args)


if __name__ == '__main__':
    main()
