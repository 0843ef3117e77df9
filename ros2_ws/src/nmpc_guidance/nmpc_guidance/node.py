"""NMPC guidance (``ros2 run nmpc_guidance nmpc_guidance``, node ``guidance``): Algorithm 1 of the NMPC paper.

At start-up it designs (``gnc_core.guidance.reference.design_reference``) or loads the smooth
N-impulse reference X_d(t), u_d. Then, as a lockstep participant:

- at each impulse's decision tick (the first tick at or after t_k - burn/2 - decision_lead_s) it
  parks the tick until both gnc_msgs/OrbitState stamped at that tick (``/servicer/orbit_state``,
  ``/target/orbit_state``, frame 'eci') have arrived, solves the horizon problem with the GA
  (``nmpc_guidance.core``: (29) for k = 1..N-2, (31) for k = N-1, the velocity match for k = N),
  publishes gnc_msgs/ImpulseCommand on ``/servicer/impulse_command`` (stamp = the state it
  answers, burn_start, burn_duration_s, delta_v in ECI; ``lockstep.publish_delivered``: it waits
  until every reader holds it) and gnc_msgs/GuidanceStatus on ``/guidance/status``, and only then
  acknowledges the tick, so the command is at the plant before the clock moves on and its burn
  starts;
- every other tick is acknowledged at once.

Bad input: a state with NaN/Inf, inside the Earth or unbound, for another spacecraft than its
topic's, in another frame than 'eci', or stamped before the newest one received (out of order) is
rejected with a logged error. If the states of a decision tick have not arrived within
``state_timeout_s`` of wall time, the node logs an error, publishes a status with ``fallback``
true and the reference impulse as the command, and acknowledges. A horizon without a feasible
candidate (the reference not reachable in the horizon) or a failed solve falls back in the same
way. Bad parameters (weights not symmetric positive definite, bad GA settings, ...) are refused at
start-up naming the parameter (exit code 2).

Planning within the spacecraft: ``propulsion.thrust_n``, ``.mass_kg``, ``.isp_s``, ``.propellant_kg``
are guidance's onboard model of the servicer's propulsion (``gnc_core.propulsion``, declared by
``gnc_sim.propulsion_params`` as the orbit plant declares its truth; the scenarios share one YAML
anchor). Every impulse commanded is at most the smaller of ``u_max_mps2`` x ``burn_duration_s`` and
what that model flies in one burn (thrust / initial mass x burn, and the rocket equation over the
propellant left after the burns guidance commanded): ``core.GuidanceConfig.impulse_bound``. An
impulse held to it says so in the status message. ``check`` warns when the model differs from the
orbit plant's servicer (``onboard_models``).

Parameters (all read-only; units in each description): see ``guidance_config``.
"""

from __future__ import annotations

import dataclasses
import json
import time

import numpy as np
from rclpy.node import Node

from gnc_core.guidance import ga, nmpc
from gnc_core.guidance.prediction import MODELS, ProcessModel
from gnc_core.guidance.reference import DEFAULT_FLOOR_ALTITUDE_M, ReferenceRefused, SmoothReference
from gnc_core.orbit.constants import CONSTANT_SETS, constants_by_name
from gnc_sim import authority, health, live_params, lockstep
from gnc_sim.live_params import LiveParameters
from gnc_sim.lockstep import ParameterError
from gnc_sim.propulsion_params import declare_propulsion

from nmpc_guidance import core, mission

STATE_TOPIC = '/{}/orbit_state'
COMMAND_TOPIC = '/{}/impulse_command'
STATUS_TOPIC = '/guidance/status'
FRAME = 'eci'
SUM_MODES = nmpc.SUM_MODES
REFERENCE_SOURCES = ('paper_example', 'file', 'online')
PHASE_TOPIC = '/mission/phase'
TIMING_TOPIC = '/guidance/timing'
EXIT_MISSION_FAILED = 4      # no reference could be designed online: the mission cannot go on
STATE_HISTORY = 8            # states kept per spacecraft (by stamp)
TIMEOUT_POLL_S = 0.05        # wall period of the state-timeout check


def _positive_int(name, value, minimum=1):
    value = lockstep.integer(name, value)
    if value < minimum:
        raise ParameterError(name, f'must be >= {minimum}, got {value!r}')
    return value


def _matrix(name, value, size):
    """A weight matrix from n (diagonal) or n*n (row-major) numbers; symmetric positive definite."""
    if not isinstance(value, list) or len(value) not in (size, size * size):
        raise ParameterError(name, f'must be a list of {size} numbers (the diagonal) or {size * size} (the '
                                   f'matrix, row by row), got {value!r}')
    numbers = [lockstep.number(f'{name}[{i}]', v) for i, v in enumerate(value)]
    matrix = np.diag(numbers) if len(numbers) == size else np.array(numbers).reshape(size, size)
    if not np.allclose(matrix, matrix.T, rtol=0, atol=1e-12 * max(1.0, np.abs(matrix).max())):
        raise ParameterError(name, 'must be symmetric')
    low = float(np.linalg.eigvalsh(matrix).min())
    if low <= 0:
        raise ParameterError(name, f'must be positive definite (smallest eigenvalue {low!r})')
    return matrix


def _ga_settings(node, prefix, population, generations):
    z = _positive_int(f'{prefix}.population', lockstep.declare(
        node, f'{prefix}.population', population, 'GA population Z (Sec. 4.3; the paper: 20 before the last '
        'horizon, 100 in the last)'), minimum=2)
    d = _positive_int(f'{prefix}.generations', lockstep.declare(
        node, f'{prefix}.generations', generations, 'GA generations D, the most it runs (the paper: 100 before the '
        'last horizon, 200 in the last)'))
    return z, d


def guidance_config(node: Node) -> tuple[core.GuidanceConfig, dict]:
    """Declare and validate the guidance parameters; returns the config and the reference parameters."""
    declare, number = lockstep.declare, lockstep.number
    model_name = lockstep.string('process_model', declare(
        node, 'process_model', 'first_order', "Process model of the predictions: 'paper' (mean secular + "
        "long-periodic, the paper's (25)), 'first_order' (mean secular + the full corrected first-order map) or "
        "'cowell' (batch RK4 point mass + J2)"), MODELS)
    constants = constants_by_name(lockstep.string('constants', declare(
        node, 'constants', 'standard', 'Earth constant set: standard or paper (the NMPC paper, for reproduction); '
        'must match the plant'), tuple(CONSTANT_SETS)))
    burn = number('burn_duration_s', declare(
        node, 'burn_duration_s', 30.0, 'Burn duration Delta t_burn of (24) [s]; every burn is centred on its '
        'impulse time'), strictly_above=0.0)
    cowell_step = number('cowell_step_s', declare(
        node, 'cowell_step_s', 30.0, "Longest RK4 step of the 'cowell' process model [s]"), strictly_above=0.0)
    model = ProcessModel(model_name, constants, burn, cowell_step)
    u_max = number('u_max_mps2', declare(
        node, 'u_max_mps2', 40.0, 'Bound |u| <= u_max of (29)/(31) on the burn acceleration [m/s^2]; an impulse '
        'is at most u_max * burn_duration_s and what the propulsion.* model can fly'), strictly_above=0.0)
    propulsion = declare_propulsion(
        node, 'propulsion.', "the servicer, guidance's onboard model (it plans no impulse above what this can fly "
        'in one burn: thrust / mass x burn_duration_s, and the rocket equation over the propellant left after the '
        'burns it commanded)')
    dv_bound = number('correction_bound_mps', declare(
        node, 'correction_bound_mps', 100.0, 'GA box on each ECI component of the correction to the reference '
        'impulse [m/s]'), strictly_above=0.0)
    factors = declare(node, 'final_horizon_factors', [0.5, 2.0],
                      'GA box on the last horizon T_N, as factors (low, high) of the reference T_N [-]')
    if not isinstance(factors, list) or len(factors) != 2:
        raise ParameterError('final_horizon_factors', f'must be a list of 2 numbers, got {factors!r}')
    factors = tuple(number(f'final_horizon_factors[{i}]', v) for i, v in enumerate(factors))
    if not 0 < factors[0] < 1 < factors[1]:
        raise ParameterError('final_horizon_factors', f'must satisfy 0 < low < 1 < high, got {list(factors)!r}')
    horizon_zd = _ga_settings(node, 'ga.horizon', 20, 100)
    final_zd = _ga_settings(node, 'ga.final', 100, 200)
    rate = number('ga.crossover_rate', declare(
        node, 'ga.crossover_rate', 0.8, 'Arithmetic crossover rate (Sec. 4.3.4) [-], in [0, 1]'), minimum=0.0)
    if rate > 1:
        raise ParameterError('ga.crossover_rate', f'must be <= 1, got {rate!r}')
    pm0 = number('ga.mutation_base', declare(
        node, 'ga.mutation_base', 0.3, 'PM0 of the mutation probability PM(d) = PM0 (1 + cos(pi d / D)) [-], in '
        '[0, 0.5]'), minimum=0.0)
    if pm0 > 0.5:
        raise ParameterError('ga.mutation_base', f'must be <= 0.5 (so that PM <= 1), got {pm0!r}')
    stall = _positive_int('ga.stall_generations', declare(
        node, 'ga.stall_generations', 50, 'Stop after this many generations without improvement (Sec. 5)'))
    polish = lockstep.boolean('polish', declare(
        node, 'polish', False, "Refine the GA's best by Levenberg-Marquardt on the cost's residuals (not in the "
        'paper; pair with shorter GA settings)'))
    settings = {}
    for name, (z, d) in (('ga.horizon', horizon_zd), ('ga.final', final_zd)):
        try:
            settings[name] = ga.GASettings(population=z, generations=d, crossover_rate=rate, mutation_base=pm0,
                                           stall_generations=stall)
        except ValueError as exc:
            raise ParameterError(name, str(exc)) from None
    weights = {}
    for kind, q, r in (('tracking', [1.0] * 6, [10.0] * 3), ('final', [0.01] * 6, [0.1] * 3)):
        weights[f'{kind}.Q'] = _matrix(f'weights.{kind}.Q', declare(
            node, f'weights.{kind}.Q', q, f'Q of the {kind} horizon(s), on the state error [km, km/s] (paper units): '
            '6 numbers (diagonal) or 36 (row-major); symmetric positive definite'), 6)
        weights[f'{kind}.R'] = _matrix(f'weights.{kind}.R', declare(
            node, f'weights.{kind}.R', r, f'R of the {kind} horizon(s), on the control correction du [km/s^2] (paper '
            'units): 3 or 9 numbers; symmetric positive definite'), 3)
    weights['final.H'] = _matrix('weights.final.H', declare(
        node, 'weights.final.H', [10.0] * 6, 'H of the last horizon, on the servicer-target difference at t_N '
        '[km, km/s] (paper units): 6 or 36 numbers; symmetric positive definite'), 6)
    n_nodes = _positive_int('n_nodes', declare(
        node, 'n_nodes', 16, 'Midpoint-rule nodes of the horizon average of (28) (sum_mode mean)'))
    sum_mode = lockstep.string('sum_mode', declare(
        node, 'sum_mode', 'mean', "'mean' (time average of (28)/(30), keeps H dominant) or 'samples' (the "
        'literal sum over the T_s = 0.1 s samples)'), SUM_MODES)
    final_impulse = lockstep.string('final_impulse', declare(
        node, 'final_impulse', 'feedback', "Last (velocity-matching) impulse: 'feedback' (from the states at its "
        "burn start) or 'predicted' (as the last horizon's solve predicted it)"), core.FINAL_IMPULSE_MODES)
    lead = number('decision_lead_s', declare(
        node, 'decision_lead_s', 0.0, 'Decide this long before each planned burn start t_k - burn/2 [s]: with a '
        'lead of at least one tick the burn starts exactly then, between ticks (the feedback is predicted to it '
        'with the process model); 0: at the first tick at or after it (up to a tick late)'), minimum=0.0)
    midcourse = _positive_int('midcourse_corrections', declare(
        node, 'midcourse_corrections', 0, 'Not in the paper: re-solves of the last horizon (31) from the feedback, '
        'evenly spaced inside it (n of them at fractions 1/(n+1) .. n/(n+1)), each a correction burn; 0: none (the '
        'paper)'), minimum=0)
    seed = lockstep.integer('seed', declare(node, 'seed', 0, 'Seed of the GA (one named stream per horizon)'))
    if seed < 0:
        raise ParameterError('seed', f'must be >= 0, got {seed!r}')
    config = core.GuidanceConfig(
        model=model, horizon_ga=settings['ga.horizon'], final_ga=settings['ga.final'],
        tracking_weights=nmpc.Weights(weights['tracking.Q'], weights['tracking.R']),
        final_weights=nmpc.Weights(weights['final.Q'], weights['final.R'], weights['final.H']),
        u_max=u_max, dv_bound=dv_bound, final_horizon_factors=factors, n_nodes=n_nodes, sum_mode=sum_mode,
        polish=polish, seed=seed, final_impulse=final_impulse, decision_lead=lead,
        midcourse_fractions=tuple((i + 1) / (midcourse + 1) for i in range(midcourse)), propulsion=propulsion)
    reference = dict(
        source=lockstep.string('reference.source', declare(
            node, 'reference.source', 'paper_example', "'paper_example' (design at start-up from the example's start "
            "states, gnc_core.guidance.table1.example_states), 'file' (load reference.file) or 'online' (design "
            "when the mission manager starts the rendezvous phase on /mission/phase, from the states then)"), REFERENCE_SOURCES),
        file=lockstep.string('reference.file', declare(
            node, 'reference.file', '', 'JSON of SmoothReference.summary() to load (reference.source file)')),
        transfer_time_s=number('reference.transfer_time_s', declare(
            node, 'reference.transfer_time_s', 9000.0, 'Transfer time t_f of the designed reference [s]'),
            strictly_above=0.0),
        n_impulses=_positive_int('reference.n_impulses', declare(
            node, 'reference.n_impulses', 5, 'Number of impulses N of the designed reference'), minimum=2),
        floor_altitude_m=number('reference.floor_altitude_m', declare(
            node, 'reference.floor_altitude_m', DEFAULT_FLOOR_ALTITUDE_M, 'Perigee floor of every reference orbit, '
            'altitude over the equatorial radius [m]'), minimum=0.0),
        min_coast_s=number('reference.min_coast_s', declare(
            node, 'reference.min_coast_s', 60.0, 'Least time between impulses (and before the first) [s]'),
            strictly_above=0.0),
        max_transfer_time_s=number('reference.max_transfer_time_s', declare(
            node, 'reference.max_transfer_time_s', 12000.0, "Online design (reference.source online): the "
            'longest transfer time it may choose; it takes the least-Delta-v transfer no longer than this [s]'),
            strictly_above=0.0),
    )
    if reference['source'] == 'file' and not reference['file']:
        raise ParameterError('reference.file', "must name a file when reference.source is 'file'")
    return config, reference


def build_reference(config: core.GuidanceConfig, params: dict) -> SmoothReference:
    """Design or load the reference (ParameterError naming the parameter if it cannot be)."""
    constants = config.model.constants
    if params['source'] == 'file':
        try:
            with open(params['file'], encoding='utf-8') as handle:
                return SmoothReference.from_summary(json.load(handle), constants)
        except (OSError, ValueError, KeyError) as exc:
            raise ParameterError('reference.file', f'cannot load {params["file"]!r}: {exc}') from None
    from gnc_core.guidance.reference import design_reference
    from gnc_core.guidance.table1 import example_states
    servicer, target = example_states(constants)
    try:
        return design_reference(servicer, target, n_impulses=params['n_impulses'],
                                transfer_time=params['transfer_time_s'], constants=constants,
                                floor_altitude=params['floor_altitude_m'], min_coast=params['min_coast_s'])
    except ReferenceRefused as exc:
        raise ParameterError('reference.transfer_time_s', str(exc)) from None
    except ValueError as exc:
        raise ParameterError('reference.n_impulses', str(exc)) from None


def mission_settings(node: Node) -> mission.MissionSettings:
    """Declare and validate the mission parameters (online design timing, hold)."""
    declare, number = lockstep.declare, lockstep.number
    delay = number('design_delay_s', declare(
        node, 'design_delay_s', 1.0, 'Online design: sim time from the start of the rendezvous phase to the '
        'design tick [s] (at least one clock step, so the phase message has arrived)'), strictly_above=0.0)
    period = number('hold.period_s', declare(
        node, 'hold.period_s', 0.0, 'After the velocity-matching impulse: a hold correction at the end of its '
        'burn and then every period, each aiming at the target one period later [s]; 0: no hold'), minimum=0.0)
    offset = lockstep.vector3('hold.offset_rtn_m', declare(
        node, 'hold.offset_rtn_m', [0.0, 0.0, 0.0], "Hold aim point relative to the target, in the target's "
        'RTN frame (radial, along-track, normal) [m]'))
    radius = number('hold.radius_m', declare(
        node, 'hold.radius_m', 100.0, 'The hold keeps the servicer within this distance of the target [m]: a '
        'hold decision that finds it farther logs a warning (and the mission figures judge hold_max_distance_m '
        'against it)'), strictly_above=0.0)
    return mission.MissionSettings(design_delay=delay, hold_period=period, hold_offset_rtn=offset,
                                   hold_radius=radius)


def online_designer(config: core.GuidanceConfig, params: dict):
    """designer(servicer_rv, target_rv) -> (SmoothReference, summary) for MissionGuidance, from the
    reference parameters; it raises ReferenceRefused with the designer's reason."""
    from gnc_core.guidance.online import design_online

    def design(servicer_rv, target_rv):
        result = design_online(servicer_rv, target_rv, max_transfer_time=params['max_transfer_time_s'],
                               n_impulses=params['n_impulses'], constants=config.model.constants,
                               floor_altitude=params['floor_altitude_m'], min_coast=params['min_coast_s'])
        return result.reference, result.summary()
    return design


def node_parameters(node) -> tuple[core.GuidanceConfig, dict, mission.MissionSettings, float, dict]:
    """Every parameter of the guidance node, validated: its config, the reference parameters, the
    mission settings, the state timeout [s] and the spacecraft names (role -> name)."""
    config, reference_params = guidance_config(node)
    settings = mission_settings(node)
    if 0 < settings.hold_period <= config.burn_duration:
        raise ParameterError('hold.period_s', f'must be 0 (no hold) or longer than the burn '
                             f'({config.burn_duration:g} s), got {settings.hold_period!r}')
    state_timeout_s = lockstep.number('state_timeout_s', lockstep.declare(
        node, 'state_timeout_s', 5.0, 'Wall time a decision tick waits for its servicer and target states '
        'before falling back to the reference impulse [s]; keep it below the clock\'s ack_timeout_s'),
        strictly_above=0.0)
    names = {}
    for role in ('servicer', 'target'):
        names[role] = lockstep.string(f'{role}_name', lockstep.declare(
            node, f'{role}_name', role, f'Spacecraft name of the {role} (topic /<name>/orbit_state)'))
        if not names[role]:
            raise ParameterError(f'{role}_name', 'must not be empty')
    return config, reference_params, settings, state_timeout_s, names


def declare_phase_sender(node) -> str:
    """``phase_sender``: the only node whose /mission/phase starts the design (gnc_sim.authority)."""
    return authority.declare_commander(node, 'phase_sender', 'mission_manager', PHASE_TOPIC)


def declare_parameters(node) -> tuple:
    """Every parameter the node declares (its own and the lockstep participant's), validated:
    what ``python -m gnc_sim.orchestrator check`` runs offline (docs/architecture.md). (The
    reference it designs or loads from them is the node's start-up work, not checked here.)"""
    lockstep.participant_parameters(node)
    live_params.declare_schedule(node)
    declare_phase_sender(node)
    return node_parameters(node)


def delivered_topics(parameters: tuple) -> list[str]:
    """The topics this node publishes with ``lockstep.publish_delivered`` (from ``declare_parameters``'s
    result), for the run's Fast DDS profile (gnc_sim.orchestrator.scenario.delivered_topics)."""
    *_, names = parameters
    return [COMMAND_TOPIC.format(names['servicer'])]


def onboard_models(parameters: tuple) -> dict:
    """The onboard models this node flies by (from ``declare_parameters``'s result), for ``check``'s
    comparison with the plant's truth (gnc_sim.orchestrator.scenario): ``{'propulsion/<servicer>': Propulsion}``."""
    config, _reference, _settings, _timeout, names = parameters
    return {} if config.propulsion is None else {f'propulsion/{names["servicer"]}': config.propulsion}


class NmpcGuidanceNode(Node):
    """Algorithm 1 on the sim clock, inside the mission: parks decision ticks until their states arrive,
    decides (``nmpc_guidance.mission.MissionGuidance``), commands."""

    DEFAULT_NAME = 'guidance'
    # Live (ros2 param set, gnc_sim.live_params): the GA settings and the weights, used from the
    # next decision on; everything else (model, reference, burn, bounds, seed, ...) is structural.
    LIVE_PARAMETERS = ('ga.horizon.population', 'ga.horizon.generations', 'ga.final.population',
                       'ga.final.generations', 'ga.crossover_rate', 'ga.mutation_base',
                       'ga.stall_generations', 'polish', 'weights.tracking.Q', 'weights.tracking.R',
                       'weights.final.Q', 'weights.final.R', 'weights.final.H')

    def __init__(self, **kwargs) -> None:
        super().__init__(self.DEFAULT_NAME, **kwargs)
        from gnc_msgs.msg import GuidanceStatus, GuidanceTiming, ImpulseCommand, MissionPhase, OrbitState
        from rclpy.clock import Clock, ClockType
        self.config, reference_params, settings, self.state_timeout_s, names = node_parameters(self)
        self.names = names
        self.online = reference_params['source'] == 'online'
        if self.online:
            self.mission = mission.MissionGuidance(self.config, settings,
                                                   designer=online_designer(self.config, reference_params))
            self.get_logger().info(
                f'reference: designed online when the rendezvous phase begins (+{settings.design_delay:g} s), '
                f'{reference_params["n_impulses"]} impulses, least Delta v within '
                f'{reference_params["max_transfer_time_s"]:g} s; ' + self._describe(settings))
        else:
            started = time.perf_counter()
            reference = build_reference(self.config, reference_params)
            try:
                self.mission = mission.MissionGuidance(self.config, settings, reference=reference)
            except ReferenceRefused as exc:
                raise ParameterError('burn_duration_s', str(exc)) from None
            self.get_logger().info(
                f'reference ({reference_params["source"]}, {time.perf_counter() - started:.1f} s): '
                + self._describe_reference(reference) + '; ' + self._describe(settings))
        self.mu = self.config.model.constants.mu
        self.states: dict[str, dict[int, np.ndarray]] = {r: {} for r in names}
        self.newest_ns: dict[str, int | None] = {r: None for r in names}
        self.rejected: list[str] = []
        self._parked_ns: int | None = None
        self._parked_wall: float | None = None
        self._checked_start = self.online
        self._command = ImpulseCommand()
        self._command.header.frame_id = FRAME
        self._command.spacecraft = names['servicer']
        self._status = GuidanceStatus()
        self._status.header.frame_id = FRAME
        self._status.process_model = self.config.model.name
        self._timing = GuidanceTiming()
        self._command_pub = self.create_publisher(ImpulseCommand, COMMAND_TOPIC.format(names['servicer']),
                                                  lockstep.DATA_QOS)
        self._status_pub = self.create_publisher(GuidanceStatus, STATUS_TOPIC, lockstep.DATA_QOS)
        self._timing_pub = self.create_publisher(GuidanceTiming, TIMING_TOPIC, lockstep.DATA_QOS)
        for role, name in names.items():
            self.create_subscription(OrbitState, STATE_TOPIC.format(name),
                                     lambda msg, r=role: self._on_state(msg, r), lockstep.DATA_QOS)
        # an impulse held to the propulsion bound is designed behaviour (as the detumble law's
        # saturation): counted and reported, not a warning
        self.health = health.Health(self, informational=('bounded',),
                                    kinds=('rejected_state', 'wrong_frame', 'wrong_sender',
                                           'fallback', 'bounded'))
        phase_sender = declare_phase_sender(self)
        if self.online:
            self.phase_authority = authority.AuthorizedSubscription(
                self, MissionPhase, PHASE_TOPIC, lockstep.DATA_QOS, phase_sender, self._on_phase)
        self._timer = self.create_timer(TIMEOUT_POLL_S, self._check_timeout,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.participant = lockstep.LockstepParticipant(
            self, self._on_tick, inputs=[STATE_TOPIC.format(name) for name in names.values()])
        self.live = LiveParameters(self, guidance_config, self._apply_config)

    def _apply_config(self, configs, _changes, _t_ns: int) -> None:
        """A live change: the GA settings and weights of ``guidance_config`` from this tick on."""
        new = configs[0]
        config = dataclasses.replace(
            self.config, horizon_ga=new.horizon_ga, final_ga=new.final_ga, polish=new.polish,
            tracking_weights=new.tracking_weights, final_weights=new.final_weights)
        self.config = self.mission.config = config
        if self.mission.plan is not None:
            self.mission.plan.config = config

    @property
    def plan(self) -> core.GuidancePlan | None:
        return self.mission.plan

    @property
    def reference(self) -> SmoothReference | None:
        return None if self.mission.plan is None else self.mission.plan.reference

    def _describe_reference(self, reference: SmoothReference) -> str:
        summary = reference.summary()
        return (f'{reference.n_impulses} impulses at {np.round(reference.impulse_times, 1).tolist()} s, '
                f'|dv| {np.round(np.abs(reference.delta_v_tangential), 2).tolist()} m/s, total '
                f'{summary["total_delta_v_mps"]:.3f} m/s')

    def _describe(self, settings: mission.MissionSettings) -> str:
        c = self.config
        hold = (f'hold every {settings.hold_period:g} s at {list(settings.hold_offset_rtn)} m RTN'
                if settings.hold_period > 0 else 'no hold')
        return (f'onboard propulsion {c.propulsion.describe()}; first impulse bound {c.impulse_bound():.6g} m/s; '
                f'process model {c.model.name}, constants {c.model.constants.name}, GA Z/D '
                f'{c.horizon_ga.population}/{c.horizon_ga.generations} and {c.final_ga.population}/'
                f'{c.final_ga.generations}, polish {c.polish}; {hold}')

    # --- ticks --------------------------------------------------------------------------------------
    def _on_tick(self, t_ns: int) -> bool:
        self.live.at(t_ns)
        if self._parked_ns is not None:        # paced/fast mode only: the clock did not wait
            self._timeout(self._parked_ns, 'the next tick came first (the clock is not waiting for guidance)')
        if not self.mission.due_ns(t_ns):
            return True
        self._parked_ns, self._parked_wall = t_ns, time.monotonic()
        return self._try_decide()

    def _try_decide(self) -> bool:
        t_ns = self._parked_ns
        servicer = self.states['servicer'].get(t_ns)
        target = self.states['target'].get(t_ns)
        if servicer is None or target is None:
            return False
        self._parked_ns = None
        self._publish(self.mission.decide(t_ns, servicer, target), t_ns)
        return True

    def _check_timeout(self) -> None:
        if self._parked_ns is None or time.monotonic() - self._parked_wall < self.state_timeout_s:
            return
        missing = [self.names[r] for r in ('servicer', 'target') if self._parked_ns not in self.states[r]]
        t_ns = self._parked_ns
        self._timeout(t_ns, f'no state of {" and ".join(missing)} stamped t={lockstep.format_time(t_ns)} s '
                            f'within state_timeout_s = {self.state_timeout_s:g} s')
        self.participant.ack(t_ns)

    def _timeout(self, t_ns: int, why: str) -> None:
        self._parked_ns = None
        k = self.mission.next_index
        what = 'keeping the reference command' if self.mission.mode == mission.FLYING else 'no command'
        self._publish(self.mission.fallback(t_ns, f'impulse {k}: {why}; {what}'), t_ns)

    # --- phases -------------------------------------------------------------------------------------
    def _on_phase(self, msg, accepted: bool = True, sender: str = '') -> None:
        if not accepted:
            self.health.reject('wrong_sender', f'mission phase {msg.name!r} on {PHASE_TOPIC} from {sender!r} '
                                               f'rejected: only {self.phase_authority.allowed!r} sets the phase '
                                               '(parameter phase_sender)', sender)
            return
        if msg.phase != msg.RENDEZVOUS:
            return
        start_ns = lockstep.stamp_to_ns(msg.header.stamp)
        due = start_ns + round(self.mission.settings.design_delay * lockstep.NS_PER_S)
        last = self.participant.last_tick_ns
        if self.mission.rendezvous_ns is None and last is not None and last >= due:
            self.get_logger().error(
                f'the rendezvous phase (from t={lockstep.format_time(start_ns)} s) arrived at '
                f't={lockstep.format_time(last)} s, after its design tick t={lockstep.format_time(due)} s: the '
                'design is late and the run is not reproducible; raise design_delay_s')
        self.mission.start_rendezvous(start_ns)

    # --- output -------------------------------------------------------------------------------------
    def _publish(self, decision: core.Decision, t_ns: int) -> None:
        if decision.delta_v is not None:
            cmd = self._command
            lockstep.time_msg(t_ns, cmd.header.stamp)
            lockstep.time_msg(round(decision.burn_start * lockstep.NS_PER_S), cmd.burn_start)
            cmd.burn_duration_s = float(decision.burn_duration)
            cmd.delta_v_eci_mps.x, cmd.delta_v_eci_mps.y, cmd.delta_v_eci_mps.z = (float(c) for c in decision.delta_v)
            # in the orbit plant's cache before this tick is acknowledged (not only thanks to the
            # decision lead): its burn is then flown from the same tick in every run, however loaded
            lockstep.publish_delivered(self, self._command_pub, cmd,
                                       f'impulse command at t={lockstep.format_time(t_ns)} s')
        status = self._status
        lockstep.time_msg(t_ns, status.header.stamp)
        status.horizon = int(decision.index)
        status.kind = decision.kind
        status.cost = float(decision.cost)
        status.predicted_miss_m = float(decision.predicted_miss)
        status.generations = int(decision.generations)
        status.fallback = bool(decision.fallback)
        status.message = decision.message
        self._status_pub.publish(status)
        timing = self._timing
        timing.header.stamp = status.header.stamp
        timing.horizon, timing.kind = status.horizon, status.kind
        timing.wall_time_s = float(decision.solve_wall_time)
        self._timing_pub.publish(timing)
        self._log(decision)

    def _log(self, decision: core.Decision) -> None:
        if decision.fallback:
            self.health.count('fallback')
        if decision.bounded:
            self.health.count('bounded')
        if decision.kind == mission.KIND_DESIGN:
            if decision.fallback:
                self.get_logger().error(f'mission failed: {decision.message}')
                self._exit_after_delivery(EXIT_MISSION_FAILED, f'mission failed: {decision.message}')
                return
            self.get_logger().info(
                f'reference designed online at t={decision.feedback_time:.3f} s in {decision.solve_wall_time:.2f} s: '
                + self._describe_reference(self.reference) + f'; {json.dumps(self.mission.design_summary)}')
            return
        if decision.delta_v is None:
            self.get_logger().error(decision.message)
            return
        text = (f'impulse {decision.index} ({decision.kind}): burn at {decision.burn_start:.3f} s for '
                f'{decision.burn_duration:g} s, |dv| {np.linalg.norm(decision.delta_v):.3f} m/s, dv_eci '
                f'{np.round(decision.delta_v, 4).tolist()} m/s, cost {decision.cost:.6g}, predicted miss '
                f'{decision.predicted_miss:.1f} m, solve {decision.solve_wall_time:.3f} s, {decision.generations} '
                f'generations, t_N {decision.t_final:.1f} s')
        if decision.fallback:
            self.get_logger().error(f'{decision.message} ({text})')
        elif decision.message:
            self.get_logger().warn(f'{decision.message} ({text})')
        else:
            self.get_logger().info(text)

    def _exit_after_delivery(self, code: int, reason: str) -> None:
        """End the process once the last status has reached its subscribers (up to 1 s), so that the
        mission manager and the recorder have the reason."""
        from rclpy.duration import Duration
        self._status_pub.wait_for_all_acked(Duration(seconds=1))
        lockstep.request_exit(self, code, reason)

    # --- input --------------------------------------------------------------------------------------
    def _reject(self, text: str, kind: str = 'rejected_state') -> None:
        self.rejected.append(text)
        self.health.reject(kind, text)

    def _on_state(self, msg, role: str) -> None:
        name = self.names[role]
        topic = STATE_TOPIC.format(name)
        stamp = lockstep.stamp_to_ns(msg.header.stamp)
        p, v = msg.position_eci_m, msg.velocity_eci_mps
        rv = np.array([p.x, p.y, p.z, v.x, v.y, v.z], dtype=float)
        where = f'state on {topic} stamped t={lockstep.format_time(stamp)} s rejected'
        if msg.spacecraft != name:
            return self._reject(f'{where}: spacecraft {msg.spacecraft!r}, expected {name!r}')
        if msg.header.frame_id != FRAME:
            return self._reject(f"{where}: header.frame_id {msg.header.frame_id!r}, expected '{FRAME}'",
                                'wrong_frame')
        problem = core.state_problem(rv, self.mu)
        if problem is not None:
            return self._reject(f'{where}: {problem}')
        newest = self.newest_ns[role]
        if newest is not None and stamp <= newest:
            if stamp == newest and np.array_equal(self.states[role].get(stamp), rv):
                return                            # a repeat (transient-local replay)
            return self._reject(f'{where}: out of order (newest received t={lockstep.format_time(newest)} s)')
        self.newest_ns[role] = stamp
        history = self.states[role]
        history[stamp] = rv
        while len(history) > STATE_HISTORY:
            history.pop(min(history))
        if not self._checked_start and stamp == 0:
            self._check_start(role, rv)
        if self._parked_ns is not None and self._parked_ns == stamp:
            parked = self._parked_ns
            if self._try_decide():
                self.participant.ack(parked)

    def _check_start(self, role: str, rv: np.ndarray) -> None:
        start = self.reference.servicer_rv0 if role == 'servicer' else self.reference.target_rv0
        gap = float(np.linalg.norm(rv[:3] - start[:3]))
        if gap > 1.0:
            self.get_logger().error(
                f'the {role} at t=0 is {gap:.1f} m from the state the reference was designed for: the reference '
                'does not start where the plant does (check reference.source and the plant\'s initial_state)')
        if role == 'target':
            self._checked_start = True


NODE_CLASS = NmpcGuidanceNode


def main(args=None) -> None:
    lockstep.run_node(NmpcGuidanceNode, args)


if __name__ == '__main__':
    main()
