"""Attitude plant (``ros2 run attitude_plant attitude_plant``, node ``attitude_plant``).

A rigid spacecraft on the paper's circular orbit in the tilted-dipole field (Avanzini &
Giulietti, JGCD 2012, Eqs. (3)-(7)); physics in :mod:`gnc_core.attitude.plant` (``SpacecraftPlant``).

Topics (all DATA_QOS: reliable, transient-local):

- publishes ``/attitude/state`` (gnc_msgs/AttitudeState) every tick, stamped with the tick:
  q_orbit_to_body (x, y, z, w: the paper's scalar-last Q_BO, see AttitudeState.msg), absolute
  angular velocity in body axes, field in body axes;
- publishes ``/attitude/magnetic_field`` (sensor_msgs/MagneticField, frame ``body``, T) every tick,
  the same field (an ideal magnetometer; covariance all zero = unknown);
- publishes the measurements every tick, frame ``body``: ``/attitude/magnetometer``
  (sensor_msgs/MagneticField: b + C m_applied + bias + noise, covariance sigma^2 I) and
  ``/attitude/gyro`` (sensor_msgs/Imu: angular_velocity = omega + bias + noise with its covariance;
  orientation_covariance[0] = linear_acceleration_covariance[0] = -1, "no data", as the message
  defines); ideal (= truth) with the default zero sigma, bias and coupling (:mod:`.instruments`);
  these three are sent only once something subscribes (``gnc_sim.on_demand``: the samples before
  that, the last DATA_QOS depth of them, are sent when it does; the noise is drawn every tick);
- duty cycling (``duty_off_s`` > 0): the coils are off over [t_k - duty_off_s, t_k) before each
  control instant t_k; the tick is integrated in two pieces split at the switching instant;
- subscribes ``/attitude/dipole_command`` (gnc_msgs/DipoleCommand, stamped with the state it
  answers) and holds it (zero-order hold) from its stamp until the next one;
- publishes ``/attitude/applied_dipole`` (gnc_msgs/DipoleCommand) once per accepted command: the
  dipole actually applied from that stamp on, with ``saturated`` set where the plant's own coil
  limit clipped it (on demand, as the sensor topics).

Orbit: ``orbit_source: parameters`` (default) takes the paper's circular orbit from the parameters
(Eq. (5)); ``orbit_source: orbit_state`` takes the orbit from an orbit plant's gnc_msgs/OrbitState
on ``orbit_state_topic`` (default ``/servicer/orbit_state``, ``spacecraft`` checked, frame 'eci'):
the field is the same Earth-fixed tilted dipole evaluated at the ECI position (beta_m, tilt,
moment, Earth rate from the parameters), in the orbit frame of (r, v), and the orbit frame turns
at |r x v| / r^2; between the states at t_k and t_k+1 position and velocity are the cubic Hermite
arc. Each tick then also waits for the orbit state stamped at the tick (tick 0 included).
``orbit_state_period_s`` > 0 (the orbit plant's ``lockstep_period_s``, e.g. 1 s beside a 0.2 s
attitude loop) says the orbit plant publishes only at t = k * orbit_state_period_s: the plant
waits for the orbit state only at those ticks (and tick 0), and between them the state at each
tick is the two-body (Kepler) prediction from the last orbit state (``orbit_constants``' mu;
error ~1 cm over 1 s under J2), joined by the same Hermite arcs. A bad
orbit state (other spacecraft, other frame, NaN, no orbit plane, stale stamp) is rejected and
logged; the tick keeps waiting for a valid one. On a circular orbit both sources agree to
round-off (a test).

Lockstep: at tick t_k+1 the plant integrates [t_k, t_k+1) with the held dipole. If t_k is a
*control instant* it first needs the command stamped t_k: the tick is parked until it arrives
(acknowledged from the command's callback). ``control_period_s`` (give the controller the same
value) says which instants those are: 0 = every tick (the controller answers every state); > 0
= the ticks at t = k * control_period_s; between them the plant does not wait and holds the last
command. So the plant knows whether to wait without guessing from the traffic.

Bad input (the node keeps running, logs an error, applies a safe dipole):

- a command with NaN/inf: rejected, zero dipole held from its stamp;
- a command above ``max_dipole_am2`` on a coil: saturated (clipped, or scaled), applied, flagged in
  ``/attitude/applied_dipole`` and logged;
- a stale command (stamped before the plant's current state) or one stamped ahead of it (it
  answers no state the plant published): rejected, the held dipole is kept;
- a command from another node than ``command_sender`` (default ``detumble_ctrl``; ``'*'`` = any,
  for ``ros2 topic pub`` by hand) or with a ``header.frame_id`` other than 'body': rejected
  (``wrong_sender`` / ``wrong_frame``, logged with the sender), the held dipole is kept;
- every rejection is counted by kind in the node's run health (``gnc_sim.health``, /diagnostics);
- bad parameters (non-positive or non-symmetric inertia, NaN rates, zero quaternion, a
  non-positive dipole moment = zero field, ...): exit code 2 naming the parameter.
"""

from __future__ import annotations

import math

import numpy as np
from rclpy.node import Node

from gnc_core.attitude import plant, sensors
from gnc_core.detumble import laws, sampled
from gnc_sim import authority, control_schedule, health, lockstep, on_demand
from gnc_sim.lockstep import ParameterError
from gnc_sim.attitude_plant_params import describe_field_model, plant_config

from . import instruments

STATE_TOPIC = '/attitude/state'
FIELD_TOPIC = '/attitude/magnetic_field'
MAGNETOMETER_TOPIC = '/attitude/magnetometer'
GYRO_TOPIC = '/attitude/gyro'
COMMAND_TOPIC = '/attitude/dipole_command'
APPLIED_TOPIC = '/attitude/applied_dipole'


def declare_command_sender(node) -> str:
    """``command_sender``: the only node whose dipole commands are applied (gnc_sim.authority)."""
    return authority.declare_commander(node, 'command_sender', 'detumble_ctrl', COMMAND_TOPIC)


def declare_parameters(node) -> dict:
    """Every parameter the node declares (its own and the lockstep participant's), validated:
    what ``python -m gnc_sim.orchestrator check`` runs offline (docs/architecture.md)."""
    participant = lockstep.participant_parameters(node)
    config = plant_config(node)
    declare_command_sender(node)
    orbit_state_period_ns(config, participant.period_ns)
    return config


def orbit_state_period_ns(config: dict, own_period_ns: int) -> int:
    """orbit_state_period_s, checked against this plant's own lockstep period (a whole
    multiple: the orbit states must fall on ticks the plant works on)."""
    period = config['orbit_state_period_ns']
    if period > 0 and own_period_ns > 0 and period % own_period_ns:
        raise ParameterError('orbit_state_period_s', f'must be a whole multiple of this '
                             f'plant\'s lockstep_period_s ({lockstep.format_time(own_period_ns)} s), '
                             f'got {lockstep.format_time(period)} s')
    return period


class AttitudePlant(Node):
    """Publishes the attitude state each tick; applies dipole commands (zero-order hold)."""

    DEFAULT_NAME = 'attitude_plant'

    def __init__(self, **kwargs) -> None:
        super().__init__(self.DEFAULT_NAME, **kwargs)
        from gnc_msgs.msg import AttitudeState, DipoleCommand
        from sensor_msgs.msg import Imu, MagneticField
        self.config = plant_config(self)
        c = self.config
        self.model = plant.SpacecraftPlant(c['inertia'], c['omega0'], c['q0'], c['orbit'],
                                           c['step_angle'], c['max_step'],
                                           orbit_mu=c['orbit_constants'].mu)
        self.period_ns = c['control_period_ns']
        self.schedule = sampled.ControlSchedule(self.period_ns, c['control_period_after_ns'])
        self.instruments = instruments.Instruments(c['sensors'], c['seed'], self.period_ns,
                                                   c['duty_off_ns'])
        self.held = np.zeros(3)                  # dipole applied now [A m^2, body]
        self.held_stamp_ns: int | None = None    # stamp of the command being held
        self._command: tuple[int, np.ndarray] | None = None  # accepted command for model.t_ns
        self._parked_ns: int | None = None
        # run health (gnc_sim.health): every kind a warning (the controller saturates its own
        # command, so a command above the plant's coil limit is a fault here)
        self.health = health.Health(self, kinds=('nan', 'stale', 'ahead', 'saturated', 'skipped',
                                                 'orbit', 'wrong_frame', 'wrong_sender'))
        self._state = AttitudeState()
        self._state.header.frame_id = 'body'
        self.orbit_mode = c['orbit_source'] == 'orbit_state'
        self._orbits: dict[int, tuple[np.ndarray, np.ndarray]] = {}   # stamp -> (r, v) ECI
        self._start_ns: int | None = None          # first tick, parked for its orbit state
        if self.orbit_mode:
            from gnc_msgs.msg import OrbitState
            self.create_subscription(OrbitState, c['orbit_state_topic'], self._on_orbit,
                                     lockstep.DATA_QOS)
        self._state_pub = self.create_publisher(AttitudeState, STATE_TOPIC, lockstep.DATA_QOS)
        self._create_sensor_publishers(MagneticField, Imu)
        # read by few graphs (recorded on request): sent on demand like the sensor topics
        self._applied_pub = on_demand.OnDemandPublisher(self, DipoleCommand, APPLIED_TOPIC,
                                                        lockstep.DATA_QOS, _fill_applied)
        self._applied_pub.msg.header.frame_id = 'body'
        self.authority = authority.AuthorizedSubscription(
            self, DipoleCommand, COMMAND_TOPIC, lockstep.DATA_QOS,
            declare_command_sender(self),
            self._on_command)
        # a parked tick waits for the orbit state of the tick (the command of the previous
        # instant says so in _try_step)
        self.participant = lockstep.LockstepParticipant(
            self, self._on_tick, inputs=[c['orbit_state_topic']] if self.orbit_mode else [])
        self.orbit_period_ns = self._orbit_period_ns()
        if self.schedule.after_ns:
            self.phase_authority = control_schedule.subscribe_phase(self, c['phase_sender'], self._on_phase)
        o = c['orbit']
        self.get_logger().info(
            f'attitude plant: r = {o.radius_m:.1f} m, T = {o.period_s:.3f} s, '
            f'i = {math.degrees(o.inclination_rad):.4f} deg, beta_m = '
            f'{math.degrees(o.beta_m_rad):.4f} deg, raan = {math.degrees(o.raan_rad):.4f} deg, '
            f'u0 = {math.degrees(o.arg_lat0_rad):.4f} deg, field frozen = {o.neglect_field_rotation}, '
            f'|omega0| = {np.linalg.norm(c["omega0"]):.6f} rad/s, coil limit {c["max_dipole"]} A m^2 '
            f'({c["saturation"]}), control period {self.period_ns / lockstep.NS_PER_S} s '
            f'(0 = every tick)')
        self.get_logger().info(describe_field_model(o))

    # -- ticks ---------------------------------------------------------------------------------
    def _on_tick(self, t_ns: int) -> bool:
        if self.model.t_ns is None:
            self._start_ns = t_ns
            return self._try_start()
        if self._parked_ns is not None:
            self._unpark_with_held()     # paced/fast mode only: the clock did not wait
        self._check_skipped_instant(t_ns)
        self._parked_ns = t_ns
        return self._try_step()

    def _try_start(self) -> bool:
        """Publish the first state (in orbit_state mode: once the orbit state at t0 is here)."""
        t_ns = self._start_ns
        if self.orbit_mode:
            orbit = self._orbits.pop(t_ns, None)
            if orbit is None:
                return False
            self.model.set_orbit_sample(t_ns, *orbit)
        self.model.start(t_ns)
        self._start_ns = None
        self._publish()
        return True

    def _needs_command(self) -> bool:
        return self.schedule.is_control_instant(self.model.t_ns)

    def _on_phase(self, msg) -> None:
        """Leaving the detumble phase: from the controller's switch on (the same message, the
        same rule) the plant works only at its control instants and orbit-state instants."""
        if msg.phase == msg.DETUMBLE or self.schedule.switch_ns is not None:
            return
        after = self.schedule.after_ns
        working = math.gcd(after, self.orbit_period_ns) if self.orbit_mode and self.orbit_period_ns > 0 else after
        switch = control_schedule.switch_from_phase(self, self.schedule, msg, working)
        self.get_logger().info(
            f'phase {msg.name!r}: control period {after / lockstep.NS_PER_S} s from '
            f't={lockstep.format_time(switch)} s; this plant works every {working / lockstep.NS_PER_S} s from then')

    def _try_step(self) -> bool:
        """Step to the parked tick if its command is here (or none is due at the state's time)."""
        if self.orbit_mode and self._orbit_due(self._parked_ns) and \
                self._parked_ns not in self._orbits:
            return False
        command = self._command
        if command is not None and command[0] == self.model.t_ns:
            self._hold(*command)
        elif self._needs_command():
            self.participant.parked_on(self.model.t_ns, [COMMAND_TOPIC])   # the command of the previous instant
            return False
        self._step()
        return True

    def _step(self) -> None:
        if self.orbit_mode:
            due = self._orbit_due(self._parked_ns)
            orbit = self._orbits.pop(self._parked_ns, None) if due else None
            if due and orbit is None:
                self._warn_no_orbit(self._parked_ns)
            self._check_skipped_orbit_state(self._parked_ns)
            # None (no orbit state at this tick): the two-body prediction from the last one
            self.model.advance_on_orbit(self._parked_ns, self.held, measured=orbit)
            self._orbits = {t: o for t, o in self._orbits.items() if t > self.model.t_ns}
        else:
            for _, end, on in self.instruments.segments(self.model.t_ns, self._parked_ns):
                self.model.advance(end, self.held if on else np.zeros(3))
        self._parked_ns = None
        self._command = None
        self._publish()

    def _unpark_with_held(self) -> None:
        self.get_logger().warn(
            f'no command for t={lockstep.format_time(self.model.t_ns)} s before the next tick; '
            'holding the previous one (not in lockstep?)', once=True)
        self._step()

    def _orbit_period_ns(self) -> int:
        return orbit_state_period_ns(self.config, self.participant.period_ns)

    def _orbit_due(self, t_ns: int) -> bool:
        """True at the ticks the orbit plant publishes an orbit state (the plant waits for it)."""
        return self.orbit_period_ns <= 0 or t_ns % self.orbit_period_ns == 0

    def _check_skipped_orbit_state(self, t_ns: int) -> None:
        """An orbit-state instant strictly inside the step is never waited for: say so."""
        period = self.orbit_period_ns
        instant = (self.model.t_ns // period + 1) * period if period > 0 else t_ns
        if instant < t_ns:
            self.get_logger().error(
                f'orbit state instant t={lockstep.format_time(instant)} s falls inside the step '
                f'{lockstep.format_time(self.model.t_ns)} -> {lockstep.format_time(t_ns)} s: '
                'orbit_state_period_s must be a whole multiple of the clock step; predicting the '
                'orbit across it', once=True)

    def _warn_no_orbit(self, t_ns: int) -> None:
        self.get_logger().warn('no orbit state for t=' + lockstep.format_time(t_ns) + ' s before '
                               'the next tick; predicting it by two-body motion (not in lockstep?)',
                               once=True)

    def _on_orbit(self, msg) -> None:
        stamp = lockstep.stamp_to_ns(msg.header.stamp)
        r = np.array([msg.position_eci_m.x, msg.position_eci_m.y, msg.position_eci_m.z])
        v = np.array([msg.velocity_eci_mps.x, msg.velocity_eci_mps.y, msg.velocity_eci_mps.z])
        now = self.model.t_ns
        problem = None
        if msg.spacecraft != self.config['spacecraft']:
            problem = f"spacecraft '{msg.spacecraft}' (expected '{self.config['spacecraft']}')"
        elif msg.header.frame_id != 'eci':
            self._reject('wrong_frame', f'orbit state at t={lockstep.format_time(stamp)} s rejected: '
                                        f"frame_id {msg.header.frame_id!r} (expected 'eci'); waiting "
                                        'for a valid one')
            return
        elif not (np.all(np.isfinite(r)) and np.all(np.isfinite(v))):
            problem = 'a non-finite position or velocity'
        elif np.linalg.norm(np.cross(r, v)) <= 0.0:
            problem = 'a zero position or a radial velocity (no orbit plane)'
        elif now is not None and stamp <= now:
            if stamp == now:
                return                                    # a repeat
            problem = f'a stale stamp (the plant is at t={lockstep.format_time(now)} s)'
        if problem is not None:
            self._reject('orbit', f'orbit state at t={lockstep.format_time(stamp)} s rejected: '
                                  f'{problem}; waiting for a valid one')
            return
        self._orbits[stamp] = (r, v)
        if self._start_ns is not None and stamp == self._start_ns:
            start = self._start_ns
            if self._try_start():
                self.participant.ack(start)
        elif self._parked_ns is not None and stamp == self._parked_ns:
            parked = self._parked_ns
            if self._try_step():
                self.participant.ack(parked)

    def _check_skipped_instant(self, t_ns: int) -> None:
        """A control instant strictly inside the step would be missed: say so (configuration)."""
        next_instant = self.schedule.next_instant(self.model.t_ns)
        if next_instant is not None and next_instant < t_ns:
            if self.health.count('skipped') == 1:
                self.get_logger().error(
                    f'control instant t={lockstep.format_time(next_instant)} s falls inside the step '
                    f'{lockstep.format_time(self.model.t_ns)} -> {lockstep.format_time(t_ns)} s: '
                    'control_period_s must be a whole multiple of the clock step; holding the '
                    'last command across it')

    def _hold(self, stamp_ns: int, dipole: np.ndarray) -> None:
        self.held = dipole
        self.held_stamp_ns = stamp_ns

    # -- commands ------------------------------------------------------------------------------
    def _on_command(self, msg, accepted: bool = True, sender: str = '') -> None:
        stamp = lockstep.stamp_to_ns(msg.header.stamp)
        if not accepted:
            self._reject('wrong_sender', f'command on {COMMAND_TOPIC} stamped '
                                         f't={lockstep.format_time(stamp)} s from {sender!r} rejected: '
                                         f'only {self.authority.allowed!r} commands this plant '
                                         '(parameter command_sender)', sender)
            return
        if msg.header.frame_id != 'body':
            self._reject('wrong_frame', f'command stamped t={lockstep.format_time(stamp)} s rejected: '
                                        f"header.frame_id {msg.header.frame_id!r}, expected 'body'; "
                                        'holding the previous dipole')
            return
        now = self.model.t_ns
        if stamp == self.held_stamp_ns or (self._command is not None and stamp == self._command[0]):
            return                                  # a repeat of one already taken
        if now is None or stamp > now:
            where = 'no state yet' if now is None else f't={lockstep.format_time(now)} s'
            self._reject('ahead', f'command stamped t={lockstep.format_time(stamp)} s answers no '
                                  f'published state (the plant is at {where}): rejected, '
                                  'holding the previous dipole')
            return
        if stamp < now:
            self._reject('stale', f'stale command stamped t={lockstep.format_time(stamp)} s, older '
                                  f'than the state at t={lockstep.format_time(now)} s: rejected, '
                                  'holding the previous dipole')
            return
        raw = np.array([msg.dipole_body_am2.x, msg.dipole_body_am2.y, msg.dipole_body_am2.z])
        dipole, bad, saturated = laws.safe_dipole(raw, self.config['max_dipole'],
                                                  self.config['saturation'])
        if bad:
            self._reject('nan', f'command at t={lockstep.format_time(stamp)} s is not finite '
                                f'({raw.tolist()}): rejected, zero dipole applied')
        elif np.any(saturated):
            self._reject('saturated', f'command at t={lockstep.format_time(stamp)} s exceeds the coil '
                                      f'limit {self.config["max_dipole"]} A m^2 on axes '
                                      f'{[a for a, s in zip("xyz", saturated) if s]} ({raw.tolist()}): '
                                      f'{"clipped" if self.config["saturation"] == "clip" else "scaled"} to '
                                      f'{dipole.tolist()}')
        self._command = (stamp, dipole)
        self._publish_applied(stamp, dipole, saturated)
        if self._parked_ns is not None:
            parked = self._parked_ns
            if self._try_step():
                self.participant.ack(parked)

    def _reject(self, kind: str, text: str, sender: str | None = None) -> None:
        self.health.reject(kind, text, sender)

    # -- output --------------------------------------------------------------------------------
    def _create_sensor_publishers(self, MagneticField, Imu) -> None:
        """The field, magnetometer and gyro topics, sent only while subscribed
        (``gnc_sim.on_demand``: most graphs read /attitude/state alone, and an unread publish
        costs ~50 us a tick); a late subscriber still gets the last DATA_QOS depth of samples."""
        sigma = self.config['sensors']
        self._field_pub = on_demand.OnDemandPublisher(self, MagneticField, FIELD_TOPIC,
                                                      lockstep.DATA_QOS, _fill_field)
        self._field_pub.msg.header.frame_id = 'body'
        self._magnetometer_pub = on_demand.OnDemandPublisher(self, MagneticField, MAGNETOMETER_TOPIC,
                                                             lockstep.DATA_QOS, _fill_field)
        mag = self._magnetometer_pub.msg
        mag.header.frame_id = 'body'
        mag.magnetic_field_covariance = sensors.covariance_row_major(sigma.magnetometer_sigma_t)
        self._gyro_pub = on_demand.OnDemandPublisher(self, Imu, GYRO_TOPIC, lockstep.DATA_QOS,
                                                     _fill_gyro)
        gyro = self._gyro_pub.msg
        gyro.header.frame_id = 'body'
        gyro.angular_velocity_covariance = sensors.covariance_row_major(sigma.gyro_sigma_radps)
        gyro.orientation_covariance[0] = -1.0           # no orientation estimate
        gyro.linear_acceleration_covariance[0] = -1.0   # no accelerometer

    def _publish(self) -> None:
        t_ns = self.model.t_ns
        omega = self.model.omega
        b = self.model.field_body(t_ns / lockstep.NS_PER_S)
        msg = self._state
        lockstep.time_msg(t_ns, msg.header.stamp)
        q = msg.q_orbit_to_body
        q.x, q.y, q.z, q.w = self.model.quaternion.tolist()
        w = msg.angular_velocity_body_radps
        w.x, w.y, w.z = omega.tolist()
        f = msg.magnetic_field_body_t
        f.x, f.y, f.z = b_list = b.tolist()
        self._state_pub.publish(msg)
        self._field_pub.publish(t_ns, b_list)
        # measured every tick, read or not: the seeded noise streams advance one draw per tick
        b_meas, w_meas = self.instruments.measure(t_ns, b, omega, self.held)
        self._magnetometer_pub.publish(t_ns, b_meas.tolist())
        self._gyro_pub.publish(t_ns, w_meas.tolist())

    def _publish_applied(self, stamp_ns: int, dipole: np.ndarray, saturated) -> None:
        self._applied_pub.publish(stamp_ns, (dipole.tolist(), [bool(s) for s in saturated]))


def _fill_field(msg, t_ns: int, b) -> None:
    """sensor_msgs/MagneticField sample: stamp and field (T, body)."""
    lockstep.time_msg(t_ns, msg.header.stamp)
    f = msg.magnetic_field
    f.x, f.y, f.z = b


def _fill_gyro(msg, t_ns: int, w) -> None:
    """sensor_msgs/Imu sample: stamp and angular velocity (rad/s, body)."""
    lockstep.time_msg(t_ns, msg.header.stamp)
    a = msg.angular_velocity
    a.x, a.y, a.z = w


def _fill_applied(msg, t_ns: int, applied) -> None:
    """gnc_msgs/DipoleCommand as applied: stamp, dipole (A m^2, body), saturated axes."""
    lockstep.time_msg(t_ns, msg.header.stamp)
    dipole, saturated = applied
    m = msg.dipole_body_am2
    m.x, m.y, m.z = dipole
    msg.saturated = saturated


NODE_CLASS = AttitudePlant


def main(args=None) -> None:
    lockstep.run_node(AttitudePlant, args)


if __name__ == '__main__':
    main()
