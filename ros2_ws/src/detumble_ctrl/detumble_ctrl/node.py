"""Detumble controller (``ros2 run detumble_ctrl detumble_ctrl``, node ``detumble_ctrl``).

Answers each state of the plant that falls on a control instant (every state if
``control_period_s`` is 0, else those at t = k * control_period_s; give the attitude plant the
same value) with a gnc_msgs/DipoleCommand on ``/attitude/dipole_command`` stamped with that
state's stamp. The state is, by ``inputs``: ``truth`` (default) the gnc_msgs/AttitudeState on
``/attitude/state``; ``sensors`` the plant's measurements with the same stamp,
``/attitude/magnetometer`` (sensor_msgs/MagneticField) and ``/attitude/gyro`` (sensor_msgs/Imu,
angular_velocity): the rate law then runs from gyro + magnetometer, the B-dot laws from the
magnetometer alone. The command is the law of ``law`` (``rate_feedback`` (8)/(14), ``bdot``,
``bdot_modified`` (15)), saturated per coil (``saturated`` flags set where it clipped). Laws,
gain (30) and saturation: :mod:`detumble_ctrl.core` over ``gnc_core.detumble.laws``; the law with
its memory (B-dot from the backward difference of the control-instant field samples) is
``gnc_core.detumble.sampled.SampledLaw``, the code ``gnc_core.detumble.simulate`` runs. The gain
used (k_w, k-bar_w, xi_m, |b_mean|, K) is logged at start-up.

Lockstep: it acknowledges tick t once it has received (and, at a control instant, answered) the
state (or both measurements) stamped t; a tick whose state has not arrived yet is parked and acknowledged from the
state's callback.

Bad input: parameters are validated at start-up (exit 2 naming the parameter: non-positive or
non-symmetric inertia, a non-positive dipole moment (zero field), an unknown law, ...). A state
with NaN/inf rates, field or quaternion, or a zero field, gets a zero-dipole command (logged);
an input in another frame than 'body' likewise (counted ``wrong_frame``); a state older than one
already answered is ignored (logged); an exact repeat is ignored. Counts by kind: the run health
(``gnc_sim.health``; ``saturated`` and ``commands`` are informational).

Live parameters (``ros2 param set detumble_ctrl gain_scale 0.8``): the law, its gain and the
coil limits (``LIVE_PARAMETERS``), validated by ``controller_config`` as at start-up and applied
from the next control sample (``gnc_sim.live_params``; the B-dot memory is kept). The inertia,
orbit, control period and inputs are structural.
"""

from __future__ import annotations

import math

import numpy as np
from rclpy.node import Node

from gnc_core.detumble import sampled
from gnc_sim import attitude_params as params
from gnc_sim import authority, control_schedule, health, live_params, lockstep
from gnc_sim.live_params import LiveParameters

from . import core

STATE_TOPIC = '/attitude/state'
MAGNETOMETER_TOPIC = '/attitude/magnetometer'
GYRO_TOPIC = '/attitude/gyro'
COMMAND_TOPIC = '/attitude/dipole_command'
FRAME = 'body'              # the frame of every input and of the command


def controller_config(node) -> dict:
    """Declare (on a Node) or read (from a dict of values) and validate the controller's
    parameters (ParameterError names a bad one)."""
    law = params.choice('law', params.get(
        node, 'law', 'rate_feedback',
        "Control law: 'rate_feedback' (Eqs. (8)/(14)), 'bdot' (m = -K db/dt, K = k_w/|b_mean|^2) "
        "or 'bdot_modified' (Eq. (15))"), core.LAWS)
    inertia = params.declare_inertia(node)
    orbit = params.declare_orbit(node)
    limit, mode = params.declare_saturation(node)
    period_ns = params.declare_control_period_ns(node)
    after_ns = params.declare_control_period_after_ns(node, period_ns)
    phase_sender = params.declare_phase_sender(node)
    gain = lockstep.number('gain_nms', params.get(
        node, 'gain_nms', 0.0, 'Rate gain k_w [N m s]; 0 = gain_scale times the nominal gain (30) '
        'k-bar_w = 2 Omega (1 + sin xi_m) J_min'), minimum=0.0)
    scale = lockstep.number('gain_scale', params.get(
        node, 'gain_scale', 1.0, 'k_w / k-bar_w when gain_nms is 0'), strictly_above=0.0)
    gain_xi = params.choice('gain_xi', params.get(
        node, 'gain_xi', 'initial',
        "Which xi_m enters (30) (unstated in the paper): 'initial' (at t = 0 from the orbit and "
        "dipole geometry), 'inclination' (xi_m = i) or 'value' (gain_xi_deg)"), core.GAIN_XI)
    gain_xi_deg = lockstep.number('gain_xi_deg', params.get(
        node, 'gain_xi_deg', 0.0, "xi_m [deg] for gain_xi = 'value'"))
    mean_field = lockstep.number('mean_field_t', params.get(
        node, 'mean_field_t', 0.0, '|b_mean| of the standard B-dot gain [T]; 0 = the orbit mean of '
        '|b| for the same xi_m (unstated in the paper)'), minimum=0.0)
    inputs = params.choice('inputs', params.get(
        node, 'inputs', 'truth',
        "What the law is fed: 'truth' (the plant's /attitude/state) or 'sensors' (its "
        '/attitude/magnetometer and /attitude/gyro measurements of the same stamp)'), core.INPUTS)
    d = core.design(inertia, orbit, law, gain, scale, gain_xi, gain_xi_deg, mean_field, limit, mode)
    return dict(design=d, inertia=inertia, orbit=orbit, control_period_ns=period_ns,
                control_period_after_ns=after_ns, phase_sender=phase_sender, inputs=inputs)


def declare_parameters(node) -> dict:
    """Every parameter the node declares (its own and the lockstep participant's), validated:
    what ``python -m gnc_sim.orchestrator check`` runs offline (docs/architecture.md)."""
    lockstep.participant_parameters(node)
    live_params.declare_schedule(node)
    return controller_config(node)


class DetumbleController(Node):
    """Magnetorquer detumbling law; one command per control instant, stamped with its state."""

    DEFAULT_NAME = 'detumble_ctrl'
    LIVE_PARAMETERS = ('law', 'gain_nms', 'gain_scale', 'gain_xi', 'gain_xi_deg', 'mean_field_t',
                       'max_dipole_am2', 'saturation')

    def __init__(self, **kwargs) -> None:
        super().__init__(self.DEFAULT_NAME, **kwargs)
        from gnc_msgs.msg import AttitudeState, DipoleCommand
        from sensor_msgs.msg import Imu, MagneticField
        self.config = controller_config(self)
        self.design = self.config['design']
        self.period_ns = self.config['control_period_ns']
        self.schedule = sampled.ControlSchedule(self.period_ns, self.config['control_period_after_ns'])
        self.law = core.sampled_law(self.design)
        self.live = LiveParameters(self, controller_config, self._apply_config)
        self._received_ns: int | None = None     # stamp of the newest state received
        self.sensor_inputs = self.config['inputs'] == 'sensors'
        self._parts: dict[int, dict] = {}        # stamp -> the inputs received for it so far
        # run health (gnc_sim.health): saturation is the designed behaviour of the law and
        # commands are activity, both informational; bad or old states are warnings
        self.health = health.Health(self, informational=('saturated', 'commands'),
                                    kinds=('bad_state', 'old_state', 'wrong_frame',
                                           'saturated', 'commands'))
        self._command = DipoleCommand()
        self._command.header.frame_id = FRAME
        self._command_pub = self.create_publisher(DipoleCommand, COMMAND_TOPIC, lockstep.DATA_QOS)
        if self.sensor_inputs:
            self.create_subscription(MagneticField, MAGNETOMETER_TOPIC, self._on_magnetometer,
                                     lockstep.DATA_QOS)
            self.create_subscription(Imu, GYRO_TOPIC, self._on_gyro, lockstep.DATA_QOS)
        else:
            self.create_subscription(AttitudeState, STATE_TOPIC, self._on_state, lockstep.DATA_QOS)
        inputs = [MAGNETOMETER_TOPIC, GYRO_TOPIC] if self.sensor_inputs else [STATE_TOPIC]
        self.participant = lockstep.LockstepParticipant(self, self._on_tick, inputs=inputs)
        if self.schedule.after_ns:
            self.phase_authority = control_schedule.subscribe_phase(self, self.config['phase_sender'], self._on_phase)
        d = self.design
        extra = (f', |b_mean| = {d.mean_field_t:.6e} T, K = {d.bdot_gain:.6e} A m^2 s/T'
                 if d.bdot_gain is not None else '')
        self.get_logger().info(
            f'detumble controller: law {d.law}, k_omega = {d.gain_nms:.9e} N m s = '
            f'{d.gain_scale:.6g} x k_omega_bar ({d.nominal_gain_nms:.9e} N m s, eq. (30) with '
            f'xi_m = {math.degrees(d.xi_m_rad):.6f} deg ({d.gain_xi})){extra}; coils '
            f'{d.max_dipole_am2} A m^2 ({d.saturation}); control period '
            f'{self.period_ns / lockstep.NS_PER_S} s (0 = every state)'
            + (f', {self.schedule.after_ns / lockstep.NS_PER_S} s after the detumble phase'
               if self.schedule.after_ns else '') + f'; inputs {self.config["inputs"]}')

    def _apply_config(self, config: dict, _changes, _t_ns: int) -> None:
        """A live change: the new design from this sample on, the B-dot memory kept."""
        previous = self.law.previous
        self.config, self.design = config, config['design']
        self.law = core.sampled_law(self.design)
        self.law.previous = previous
        d = self.design
        self.get_logger().info(
            f'detumble controller: law {d.law}, k_omega = {d.gain_nms:.9e} N m s = '
            f'{d.gain_scale:.6g} x k_omega_bar; coils {d.max_dipole_am2} A m^2 ({d.saturation})')

    def _on_tick(self, t_ns: int) -> bool:
        self.live.at(t_ns)
        return self._received_ns is not None and self._received_ns >= t_ns

    def _on_phase(self, msg) -> None:
        """Leaving the detumble phase: the slower control period from the first multiple of it
        after the phase's stamp (the plant switches at the same instant, from the same message)."""
        if msg.phase == msg.DETUMBLE or self.schedule.switch_ns is not None:
            return
        switch = control_schedule.switch_from_phase(self, self.schedule, msg, self.schedule.after_ns)
        self.get_logger().info(
            f'phase {msg.name!r} from t={lockstep.format_time(lockstep.stamp_to_ns(msg.header.stamp))} s: '
            f'control period {self.schedule.after_ns / lockstep.NS_PER_S} s from t={lockstep.format_time(switch)} s')

    def _on_state(self, msg) -> None:
        w, b, q = msg.angular_velocity_body_radps, msg.magnetic_field_body_t, msg.q_orbit_to_body
        self._on_part(msg.header, 'state', ([w.x, w.y, w.z], [b.x, b.y, b.z],
                                            [q.x, q.y, q.z, q.w]))

    def _on_magnetometer(self, msg) -> None:
        b = msg.magnetic_field
        self._on_part(msg.header, 'field', [b.x, b.y, b.z])

    def _on_gyro(self, msg) -> None:
        w = msg.angular_velocity
        self._on_part(msg.header, 'omega', [w.x, w.y, w.z])

    def _on_part(self, header, kind: str, value) -> None:
        """One input for a stamp; the sample is used once all of its inputs are here. An input
        in another frame than 'body' makes the sample bad (a zero-dipole command, wrong_frame)."""
        header_stamp = header.stamp
        stamp = lockstep.stamp_to_ns(header_stamp)
        if self._received_ns is not None and stamp <= self._received_ns:
            if stamp < self._received_ns and kind != 'omega':   # log each old sample once
                self._count('old_state', f'state stamped t={lockstep.format_time(stamp)} s is older '
                                         f'than t={lockstep.format_time(self._received_ns)} s, '
                                         'already answered: ignored')
            return                                  # a repeat (transient-local replay)
        parts = self._parts.setdefault(stamp, {})
        parts[kind] = value
        if header.frame_id != FRAME:
            parts['frame'] = f"{kind} in header.frame_id {header.frame_id!r}, expected '{FRAME}'"
        if self.sensor_inputs:
            if 'field' not in parts or 'omega' not in parts:
                return
            omega, field, quaternion = parts['omega'], parts['field'], None
        else:
            omega, field, quaternion = parts['state']
        self._parts = {t: p for t, p in self._parts.items() if t > stamp}
        self._on_sample(stamp, header_stamp, np.array(omega), np.array(field), quaternion,
                        parts.get('frame'))

    def _on_sample(self, stamp: int, header_stamp, omega, field, quaternion,
                   frame_problem: str | None = None) -> None:
        self.live.at(stamp)
        self._received_ns = stamp
        pending = self.participant.pending_ns
        problem = frame_problem or core.check_state(omega, field, quaternion)
        kind = 'wrong_frame' if frame_problem else 'bad_state'
        t_s = stamp / lockstep.NS_PER_S
        if self.schedule.is_control_instant(stamp):
            if problem is not None:
                self._count(kind, f'state at t={lockstep.format_time(stamp)} s rejected: '
                                  f'{problem}; commanding zero dipole')
                dipole, saturated = np.zeros(3), np.zeros(3, dtype=bool)
            else:
                dipole, saturated, _ = self.law.command(t_s, omega, field)
                if np.any(saturated):
                    self.health.count('saturated')
            if pending is not None and pending <= stamp:
                self.participant.ack(pending)   # first: the ack is on the tick's critical path
                pending = None
            self._publish(header_stamp, dipole, saturated)
        elif problem is not None:
            self._count(kind, f'state at t={lockstep.format_time(stamp)} s rejected: '
                                     f'{problem} (not a control instant)')
        if pending is not None and pending <= stamp:
            self.participant.ack(pending)

    def _count(self, kind: str, text: str) -> None:
        self.health.reject(kind, text)

    def _publish(self, stamp, dipole, saturated) -> None:
        cmd = self._command
        cmd.header.stamp = stamp
        cmd.dipole_body_am2.x, cmd.dipole_body_am2.y, cmd.dipole_body_am2.z = \
            (float(v) for v in dipole)
        cmd.saturated = [bool(s) for s in saturated]
        self.health.count('commands')
        self._command_pub.publish(cmd)


NODE_CLASS = DetumbleController


def main(args=None) -> None:
    lockstep.run_node(DetumbleController, args)


if __name__ == '__main__':
    main()
