"""Orbit plant (``ros2 run orbit_plant orbit_plant``, node ``orbit_plant``): servicer and target truth.

One node propagates every spacecraft named in ``spacecraft`` (default servicer and target) as one
batch: one integration call and one lockstep acknowledgement per tick for the whole truth, and
the two states of a tick always come from the same step. (A node per spacecraft would double the
processes and the clock's participants for no gain: the target takes no commands.)

Every tick t_k it publishes gnc_msgs/OrbitState on ``/<name>/orbit_state`` for each spacecraft
(frame_id 'eci', stamp t_k, osculating Cartesian state in SI), then acknowledges the tick: the
plant needs no input to step, because burns are scheduled in advance.

Commands: gnc_msgs/ImpulseCommand on ``/<name>/impulse_command`` (``/servicer/impulse_command``)
schedule a finite burn of constant ECI acceleration delta_v / burn_duration_s over
[burn_start, burn_start + burn_duration_s); the integration is split exactly at its start and
end, so the result does not depend on where the ticks fall. **Timing rule:** a command is
applied only if it arrives while the plant is still at or before its burn_start, i.e. before the
tick that integrates over burn_start. In lockstep, a command published by a participant before
it acknowledges tick t_k, with burn_start >= t_k, is in time (the clock sends t_k+1 only after
that acknowledgement); guidance that wants margin schedules burn_start at a later tick. A late
command is rejected, not flown late. Rejected (logged error, no thrust, the node keeps running):
NaN/Inf, burn_duration_s <= 0, burn start in the past, above the spacecraft's per-burn delta-v
limit (the rocket equation over the propellant left) or its thrust (both on by default, from
``<name>.thrust_n``, ``.mass_kg``, ``.isp_s``, ``.propellant_kg``), an unknown
spacecraft (or one that does not match the topic), a frame_id other than 'eci', a header.stamp
after the newest published state (the stamp is that of the state the command answers), a burn
that overlaps one already scheduled for that spacecraft, a command from another node than
``command_sender`` (default ``guidance``; ``'*'`` = any sender, for ``ros2 topic pub`` by hand).
Each rejection is counted by kind in the run health (``gnc_sim.health``, /diagnostics):
``wrong_sender``, ``wrong_frame``, else ``rejected`` (or the kind ``core.CommandRejected`` names).

Applied burns: each accepted command is published once, at acceptance, as the burn the plant will
fly, on ``/<name>/applied_burn`` (gnc_msgs/ImpulseCommand, DATA_QOS): header.stamp = the plant's
tick when it accepted it (sim time), frame_id 'eci', spacecraft, burn_start, burn_duration_s and
delta_v_eci_mps of the scheduled ``core.Burn`` (duration rounded to whole ns, delta_v =
acceleration x that duration [m/s]), so a recorder sees what was flown, not what was asked.
Rejected commands are not published (only logged).

End conditions: a spacecraft below ``impact_altitude_m`` or on an escape ends the run: the node
publishes that tick's states, logs one line (and its exit line, ``lockstep.exit_line``) naming the spacecraft,
the sim time and the altitude or energy, does not acknowledge the tick and exits with
``EXIT_END_CONDITION`` (5).

Truth model (``truth_model``): 'cowell' (point mass + J2, RK4, default) or 'paper' (mean secular
+ Appendix A long- and short-periodic terms). Details in ``orbit_plant.core``.
"""

from __future__ import annotations

import math

import numpy as np
from rclpy.node import Node

from gnc_core.orbit.constants import CONSTANT_SETS, constants_by_name
from gnc_sim import authority, health, lockstep
from gnc_sim.lockstep import ParameterError
from gnc_sim.propulsion_params import declare_propulsion

from orbit_plant import core

STATE_TOPIC = '/{}/orbit_state'
COMMAND_TOPIC = '/{}/impulse_command'
APPLIED_TOPIC = '/{}/applied_burn'
FRAME = 'eci'
INITIAL_STATE_KINDS = ('paper_example', 'cartesian', 'elements')
EXIT_END_CONDITION = 5       # a spacecraft hit the Earth (below impact_altitude_m) or escaped: the run cannot go on


def _required_number(node, name, description, **bounds):
    value = lockstep.declare(node, name, None, description)
    if value is None:
        raise ParameterError(name, 'must be set (no default)')
    return lockstep.number(name, value, **bounds)


def _initial_state(node: Node, name: str, constants) -> np.ndarray:
    kind = lockstep.string(f'{name}.initial_state', lockstep.declare(
        node, f'{name}.initial_state', 'paper_example',
        f"Initial state of {name}: 'paper_example' (the NMPC paper's Section 5 example, literal omega "
        "reading; names servicer/target only), 'cartesian' (position_eci_m, velocity_eci_mps) or "
        "'elements' (a_m, e, i_deg, raan_deg, argp_deg, true_anomaly_deg)"), INITIAL_STATE_KINDS)
    if kind == 'paper_example':
        from gnc_core.guidance.table1 import example_states
        if name not in ('servicer', 'target'):
            raise ParameterError(f'{name}.initial_state',
                                 "'paper_example' is defined for 'servicer' and 'target' only")
        servicer, target = example_states(constants)
        rv, where = (servicer if name == 'servicer' else target), f'{name}.initial_state'
    elif kind == 'cartesian':
        r = lockstep.vector3(f'{name}.position_eci_m', lockstep.declare(
            node, f'{name}.position_eci_m', None, f'Initial position of {name} in ECI [m]'))
        v = lockstep.vector3(f'{name}.velocity_eci_mps', lockstep.declare(
            node, f'{name}.velocity_eci_mps', None, f'Initial velocity of {name} in ECI [m/s]'))
        rv, where = np.array(r + v), f'{name}.position_eci_m'
    else:
        a = _required_number(node, f'{name}.a_m', f'Initial semi-major axis of {name} [m]', strictly_above=0.0)
        e = _required_number(node, f'{name}.e', f'Initial eccentricity of {name} [-], 0 <= e < 1', minimum=0.0)
        if e >= 1.0:
            raise ParameterError(f'{name}.e', f'must be < 1 (an elliptic orbit), got {e!r}')
        inc = _required_number(node, f'{name}.i_deg', f'Initial inclination of {name} [deg], 0 <= i < 180',
                               minimum=0.0)
        if inc >= 180.0:
            raise ParameterError(f'{name}.i_deg', f'must be < 180 (i = 180 is singular), got {inc!r}')
        raan = _required_number(node, f'{name}.raan_deg', f'Initial right ascension of the ascending node of {name} [deg]')
        argp = _required_number(node, f'{name}.argp_deg', f'Initial argument of perigee of {name} [deg]')
        nu = _required_number(node, f'{name}.true_anomaly_deg', f'Initial true anomaly of {name} [deg]')
        perigee = a * (1.0 - e)
        if perigee <= core.EQUATORIAL_RADIUS_M:
            raise ParameterError(f'{name}.a_m', f'perigee radius a (1 - e) = {perigee / 1e3:.3f} km is not above the '
                                 f'surface ({core.EQUATORIAL_RADIUS_M / 1e3:.3f} km), with {name}.e = {e!r}')
        rv, where = core.classical_state(a, e, inc, raan, argp, nu, constants), f'{name}.a_m'
    problems = core.orbit_problems(rv, constants)
    if problems:
        raise ParameterError(where, '; '.join(problems))
    return np.asarray(rv, dtype=float)


def plant_config(node: Node) -> core.PlantConfig:
    """Declare and validate the plant's parameters (ParameterError names a bad one)."""
    names = lockstep.declare(node, 'spacecraft', ['servicer', 'target'],
                             'Spacecraft this plant propagates; each gets /<name>/orbit_state and '
                             '/<name>/impulse_command, and a parameter group <name>.*')
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
        raise ParameterError('spacecraft', f'must be a non-empty list of names, got {names!r}')
    if len(set(names)) != len(names):
        raise ParameterError('spacecraft', f'names must be unique, got {names!r}')
    for n in names:
        if not n.replace('_', 'a').isalnum() or not n[0].isalpha():
            raise ParameterError('spacecraft', f'{n!r} is not a valid topic name part (letters, digits, _)')
    constants = constants_by_name(lockstep.string('constants', lockstep.declare(
        node, 'constants', 'standard', 'Earth constant set: standard (default) or paper (the NMPC paper, '
        'for reproduction)'), tuple(CONSTANT_SETS)))
    truth_model = lockstep.string('truth_model', lockstep.declare(
        node, 'truth_model', 'cowell', "Truth model: 'cowell' (point mass + J2 on the Cartesian state, "
        "default) or 'paper' (mean secular + Appendix A long- and short-periodic terms)"), core.TRUTH_MODELS)
    step = lockstep.number('integration_step_s', lockstep.declare(
        node, 'integration_step_s', 5.0, 'Longest integration sub-step [s] (RK4 for cowell; '
        'kick-drift-kick during burns for paper)'), strictly_above=0.0)
    interval = lockstep.number('disturbance_interval_s', lockstep.declare(
        node, 'disturbance_interval_s', 10.0, 'Length of the segments over which the random disturbance '
        'acceleration is constant [s]'), strictly_above=0.0)
    seed = lockstep.integer('seed', lockstep.declare(
        node, 'seed', 0, 'Seed of the disturbance streams (one named stream per spacecraft)'))
    limit = lockstep.string('thrust_limit', lockstep.declare(
        node, 'thrust_limit', 'thrust', "Thrust limit: 'thrust' (default: <name>.thrust_n with the spacecraft's "
        "mass), 'acceleration' (max_acceleration_mps2) or 'none'; a command above it is rejected"), core.THRUST_LIMITS)
    max_acc = lockstep.number('max_acceleration_mps2', lockstep.declare(
        node, 'max_acceleration_mps2', 40.0, "Largest commanded acceleration |delta_v|/burn_duration_s "
        "[m/s^2] (thrust_limit 'acceleration')"), strictly_above=0.0)
    dv_limit = lockstep.string('delta_v_limit', lockstep.declare(
        node, 'delta_v_limit', 'propellant', "Per-burn delta-v limit: 'propellant' (default: the rocket equation "
        "over the propellant left, <name>.isp_s ln(m / m_dry) g0) or 'none'; a command above it is rejected"),
        core.DELTA_V_LIMITS)
    floor = lockstep.number('impact_altitude_m', lockstep.declare(
        node, 'impact_altitude_m', core.IMPACT_ALTITUDE_M, 'A spacecraft below this altitude above the equatorial '
        'radius [m] has hit the Earth: the run ends (default 100 km, the Karman line; the truth has no drag)'),
        minimum=0.0)
    model_mass = lockstep.boolean('model_mass', lockstep.declare(
        node, 'model_mass', False, 'Track each spacecraft mass with the rocket equation (mass_kg, isp_s); '
        'published as mass_kg (0 when false)'))
    spacecraft = []
    for n in names:
        rv = _initial_state(node, n, constants)
        fraction = lockstep.number(f'{n}.disturbance_fraction_of_j2', lockstep.declare(
            node, f'{n}.disturbance_fraction_of_j2', 0.0,
            f'Bound of the random disturbance acceleration of {n} as a fraction of its local J2 acceleration '
            '(the paper: about 0.1; 0 = off)'), minimum=0.0)
        propulsion = declare_propulsion(node, f'{n}.', n)
        spacecraft.append(core.SpacecraftConfig(n, tuple(float(c) for c in rv), fraction, propulsion.mass_kg,
                                                propulsion.isp_s, propulsion.thrust_n, propulsion.propellant_kg))
    config = core.PlantConfig(tuple(spacecraft), truth_model, constants, step, interval, seed, limit,
                              max_acc, model_mass, dv_limit, floor)
    if truth_model == 'paper':
        try:
            core.OrbitPlant(config, 0)   # the periodic map is singular at the critical inclination
        except ValueError as exc:
            raise ParameterError('truth_model', f"'paper' cannot represent these orbits: {exc}") from None
    return config


def declare_command_sender(node) -> str:
    """``command_sender``: the only node whose impulse commands are flown (gnc_sim.authority)."""
    return authority.declare_commander(node, 'command_sender', 'guidance', '/<name>/impulse_command')


def declare_parameters(node) -> core.PlantConfig:
    """Every parameter the node declares (its own and the lockstep participant's), validated:
    what ``python -m gnc_sim.orchestrator check`` runs offline (docs/architecture.md)."""
    lockstep.participant_parameters(node)
    declare_command_sender(node)
    return plant_config(node)


def truth_models(config: core.PlantConfig) -> dict:
    """What this configuration is the truth of, for ``check``'s comparison with the onboard models other
    nodes fly by (gnc_sim.orchestrator.scenario): ``{'propulsion/<name>': Propulsion}``."""
    return {f'propulsion/{s.name}': s.propulsion for s in config.spacecraft}


class OrbitPlantNode(Node):
    """Publishes every spacecraft's osculating state each tick; flies scheduled finite burns."""

    DEFAULT_NAME = 'orbit_plant'

    def __init__(self, **kwargs) -> None:
        super().__init__(self.DEFAULT_NAME, **kwargs)
        from gnc_msgs.msg import ImpulseCommand, OrbitState
        self.config = plant_config(self)
        self.plant: core.OrbitPlant | None = None
        self.accepted: list[core.Burn] = []
        self.rejected: list[str] = []          # the reasons, in order (also counted by kind)
        # commands are few (one per burn): every rejection is logged, up to LOG_EVERY of a kind
        self.health = health.Health(self, kinds=('rejected', 'wrong_frame', 'wrong_sender'),
                                    log_first=health.LOG_EVERY)
        self.authorities = {}
        self._early: list[tuple] = []          # commands received before the first tick
        self._state_msgs = {}
        self._state_pubs = {}
        self._applied_pubs = {}
        self._impulse_type = ImpulseCommand
        self.commander = declare_command_sender(self)
        for sc in self.config.spacecraft:
            msg = OrbitState()
            msg.header.frame_id = FRAME
            msg.spacecraft = sc.name
            self._state_msgs[sc.name] = msg
            self._state_pubs[sc.name] = self.create_publisher(
                OrbitState, STATE_TOPIC.format(sc.name), lockstep.DATA_QOS)
            self._applied_pubs[sc.name] = self.create_publisher(
                ImpulseCommand, APPLIED_TOPIC.format(sc.name), lockstep.DATA_QOS)
            topic = COMMAND_TOPIC.format(sc.name)
            self.authorities[sc.name] = authority.AuthorizedSubscription(
                self, ImpulseCommand, topic, lockstep.DATA_QOS, self.commander,
                lambda m, accepted, sender, topic_sc=sc.name: self._on_command(m, topic_sc, accepted, sender))
        self.participant = lockstep.LockstepParticipant(self, self._on_tick)
        self.ended: core.EndCondition | None = None
        self.get_logger().info(
            f'truth model {self.config.truth_model}, constants {self.config.constants.name}, spacecraft '
            f'{", ".join(s.name for s in self.config.spacecraft)}, thrust limit {self.config.thrust_limit}, '
            f'delta-v limit {self.config.delta_v_limit}, impact floor {self.config.impact_altitude_m:g} m; '
            + '; '.join(s.describe() for s in self.config.spacecraft))

    def _on_tick(self, t_ns: int) -> bool:
        if self.ended is not None:
            return False                       # stepping no more (the process is exiting)
        if self.plant is None:
            self.plant = core.OrbitPlant(self.config, t_ns)
            early, self._early = self._early, []
            for args in early:
                self._schedule(*args)
        else:
            self.plant.step_to(t_ns)
        self._publish()
        ended = self.plant.end_condition()
        if ended is not None:
            self._end(ended)
            return False
        return True

    def _end(self, ended: core.EndCondition) -> None:
        """Physics ended the run: one line saying why, the last states delivered, exit (not acknowledged)."""
        from rclpy.duration import Duration
        self.ended = ended
        self.get_logger().error(f'end of the simulation: {ended.describe()}')
        for pub in self._state_pubs.values():
            pub.wait_for_all_acked(Duration(seconds=1))
        lockstep.request_exit(self, EXIT_END_CONDITION, ended.describe())   # run_node's exit line says why

    def _publish(self) -> None:
        states = self.plant.states()
        for j, name in enumerate(self.plant.names):
            msg = self._state_msgs[name]
            lockstep.time_msg(self.plant.t_ns, msg.header.stamp)
            p, v = msg.position_eci_m, msg.velocity_eci_mps
            p.x, p.y, p.z, v.x, v.y, v.z = (float(c) for c in states[j])
            msg.mass_kg = float(self.plant.masses[j]) if self.config.model_mass else 0.0
            self._state_pubs[name].publish(msg)

    def _on_command(self, msg, topic_spacecraft: str, accepted: bool = True, sender: str = '') -> None:
        dv = msg.delta_v_eci_mps
        if not accepted:
            self.health.reject('wrong_sender', f'impulse command on {COMMAND_TOPIC.format(topic_spacecraft)} '
                               f'from {sender!r} rejected, no thrust: only {self.commander!r} commands this '
                               f'plant (parameter command_sender; burn_start '
                               f'{lockstep.format_time(lockstep.stamp_to_ns(msg.burn_start))} s, delta_v_eci_mps '
                               f'{[dv.x, dv.y, dv.z]!r})', sender)
            return
        args = (msg.spacecraft, topic_spacecraft, msg.header.frame_id, lockstep.stamp_to_ns(msg.burn_start),
                float(msg.burn_duration_s), (dv.x, dv.y, dv.z), lockstep.stamp_to_ns(msg.header.stamp))
        if self.plant is None:
            self._early.append(args)
        else:
            self._schedule(*args)

    def _schedule(self, spacecraft, topic_spacecraft, frame_id, start_ns, duration_s, delta_v, stamp_ns) -> None:
        topic = COMMAND_TOPIC.format(topic_spacecraft)
        try:
            if spacecraft not in self.plant.index:
                raise core.CommandRejected(
                    f'unknown spacecraft {spacecraft!r} (this plant has {", ".join(self.plant.names)})')
            if spacecraft != topic_spacecraft:
                raise core.CommandRejected(f'a command for {spacecraft!r} on {topic}')
            if frame_id != FRAME:
                raise core.CommandRejected(f"header.frame_id must be '{FRAME}', got {frame_id!r}")
            if stamp_ns > self.plant.t_ns:
                raise core.CommandRejected(
                    f'header.stamp {lockstep.format_time(stamp_ns)} s is after the newest state '
                    f'({lockstep.format_time(self.plant.t_ns)} s): a command answers a published state')
            burn = self.plant.schedule(spacecraft, start_ns, duration_s, delta_v)
        except core.CommandRejected as exc:
            reason = str(exc)
            self.rejected.append(reason)
            kind = 'wrong_frame' if reason.startswith('header.frame_id') else getattr(exc, 'kind', 'rejected')
            self.health.reject(kind, f'impulse command on {topic} rejected, no thrust: {reason} (burn_start '
                                     f'{lockstep.format_time(start_ns)} s, burn_duration_s {duration_s!r}, '
                                     f'delta_v_eci_mps {list(delta_v)!r})')
            return
        self.accepted.append(burn)
        self._publish_applied(burn)
        self.get_logger().info(
            f'burn scheduled for {spacecraft}: |delta_v| {burn.delta_v_norm:.6g} m/s over '
            f'[{lockstep.format_time(burn.start_ns)}, {lockstep.format_time(burn.end_ns)}) s, acceleration '
            f'{math.sqrt(sum(c * c for c in burn.acceleration)):.6g} m/s^2')

    def _publish_applied(self, burn: core.Burn) -> None:
        """The accepted burn as the plant flies it, stamped with the tick that accepted it."""
        msg = self._impulse_type()
        msg.header.frame_id = FRAME
        lockstep.time_msg(self.plant.t_ns, msg.header.stamp)
        msg.spacecraft = burn.spacecraft
        lockstep.time_msg(burn.start_ns, msg.burn_start)
        msg.burn_duration_s = burn.duration_s
        dv = msg.delta_v_eci_mps
        dv.x, dv.y, dv.z = burn.flown_delta_v
        self._applied_pubs[burn.spacecraft].publish(msg)


NODE_CLASS = OrbitPlantNode


def main(args=None) -> None:
    lockstep.run_node(OrbitPlantNode, args)


if __name__ == '__main__':
    main()
