"""The attitude plant's parameters: declared on the plant node, and read back from a run's params
file by whoever analyses the run (``detumble_ctrl.figures``, tests) with the same defaults and
checks. Here rather than in the plant package so that reading a run's plant parameters needs no
import of the plant (the detumble controller package is flight software: it must not import it).
The parameters the plant shares with the controller (orbit, dipole, inertia, coils, control
period) are :mod:`gnc_sim.attitude_params`.

:func:`plant_config` is the whole set. Beyond the shared ones:

- initial state: ``initial_rate_radps`` (body axes, rad/s), ``initial_quaternion`` (Q_BO, x y z w);
- integration: ``step_angle_rad``, ``max_step_s``;
- orbit source: ``orbit_source`` (``parameters`` | ``orbit_state``), ``orbit_state_topic``,
  ``spacecraft``;
- field model (:func:`declare_field_model`):

  - ``field_model``: ``dipole`` (default: the tilted dipole of Eq. (5) / ``field.field_eci`` from
    ``dipole_moment_tm3``, ``dipole_tilt_deg``, ``beta_m_deg``) or ``igrf`` (IGRF-14 through
    ppigrf, :mod:`gnc_core.attitude.igrf`: ``beta_m_deg`` and the dipole constants are then not
    used by the plant; the Earth's orientation is the GMST of the epoch plus
    ``earth_rate_radps`` t);
  - ``field_epoch_utc``: the UTC date-time of t = 0 (ISO 8601), within IGRF-14's 1900-2030;
  - ``igrf_table_step_s``: node spacing of the IGRF table along the circular orbit (orbit from the
    parameters; with ``orbit_source: orbit_state`` the IGRF is evaluated at the tick's positions);

- sensors and coil duty cycle (:func:`declare_instruments`): magnetometer and gyro noise, bias,
  coupling, ``seed``, ``duty_off_s`` (the models: ``attitude_plant.instruments``).

A bad value raises ``ParameterError`` naming the parameter (exit code 2).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gnc_core.attitude import igrf
from gnc_core.attitude.plant import OrbitConfig
from gnc_core.detumble import sampled

from . import attitude_params as params
from . import lockstep
from .lockstep import ParameterError

FIELD_MODELS = ('dipole', 'igrf')
DEFAULT_EPOCH = '2025-01-01T00:00:00'
# Table 1, cases A and B (normalised at start-up)
DEFAULT_RATE = [0.604, -0.760, -0.384]
DEFAULT_QUATERNION = [-0.062, 0.925, -0.007, 0.375]
ORBIT_SOURCES = ('parameters', 'orbit_state')


def plant_config(node) -> dict:
    """Declare (on a Node) or read (from a dict of values) and validate every parameter of the plant
    (ParameterError names a bad one)."""
    inertia = params.declare_inertia(node)
    omega0 = lockstep.vector3('initial_rate_radps', params.get(
        node, 'initial_rate_radps', DEFAULT_RATE,
        'Initial absolute angular velocity omega_B in body axes [rad/s] (paper cases A/B: '
        '0.604, -0.760, -0.384)'))
    q_raw = params.finite_list('initial_quaternion', params.get(
        node, 'initial_quaternion', DEFAULT_QUATERNION,
        'Initial attitude of the body relative to the orbit frame, Q_BO as (x, y, z, w) = the '
        "paper's (q1, q2, q3, q4), scalar last; normalised at start-up"), (4,))
    if math.sqrt(sum(v * v for v in q_raw)) < 1e-6:
        raise ParameterError('initial_quaternion', f'must not be (nearly) zero, got {q_raw!r}')
    orbit = declare_field_model(node, params.declare_orbit(node))
    limit, mode = params.declare_saturation(node)
    period_ns = params.declare_control_period_ns(node)
    after_ns = params.declare_control_period_after_ns(node, period_ns)
    phase_sender = params.declare_phase_sender(node)
    step_angle = lockstep.number('step_angle_rad', params.get(
        node, 'step_angle_rad', 0.1,
        'RK4 sub-step as a rotation angle: h = step_angle_rad / |omega| (at most max_step_s); '
        '0 = fixed sub-step max_step_s [rad]'), minimum=0.0)
    max_step = lockstep.number('max_step_s', params.get(
        node, 'max_step_s', 5.0, 'Longest RK4 sub-step within a tick [s]'), strictly_above=0.0)
    source = params.choice('orbit_source', params.get(
        node, 'orbit_source', 'parameters',
        "Where the orbit comes from: 'parameters' (the circular orbit above, Eq. (5)) or "
        "'orbit_state' (the gnc_msgs/OrbitState an orbit plant publishes every tick on "
        'orbit_state_topic; the tick then also waits for it)'), ORBIT_SOURCES)
    topic = params.get(node, 'orbit_state_topic', '/servicer/orbit_state',
                       "Topic of the orbit plant's gnc_msgs/OrbitState (orbit_source = orbit_state)")
    spacecraft = params.get(node, 'spacecraft', 'servicer',
                            'Spacecraft name expected in the OrbitState messages')
    orbit_period_ns, constants = _orbit_sampling(node, source)
    for name, value in (('orbit_state_topic', topic), ('spacecraft', spacecraft)):
        if not isinstance(value, str) or not value:
            raise ParameterError(name, f'must be a non-empty string, got {value!r}')
    if source == 'orbit_state' and orbit.neglect_field_rotation:
        raise ParameterError('neglect_field_rotation', "case A* (frozen field) needs "
                             "orbit_source = parameters")
    sensing = declare_instruments(node, period_ns)
    if source == 'orbit_state' and sensing['duty_off_ns'] > 0:
        raise ParameterError('duty_off_s', 'duty cycling needs orbit_source = parameters')
    if after_ns and sensing['duty_off_ns'] > 0:
        raise ParameterError('control_period_after_detumble_s', 'a period change needs duty_off_s = 0 '
                                                                '(the duty windows follow one period)')
    return dict(inertia=inertia, omega0=np.array(omega0), q0=np.array(q_raw), orbit=orbit,
                max_dipole=limit, saturation=mode, control_period_ns=period_ns,
                control_period_after_ns=after_ns, phase_sender=phase_sender,
                step_angle=step_angle, max_step=max_step, orbit_source=source,
                orbit_state_topic=topic, spacecraft=spacecraft,
                orbit_state_period_ns=orbit_period_ns, orbit_constants=constants, **sensing)


def _orbit_sampling(node, source: str):
    """``orbit_state_period_s`` (integer ns, 0 = every tick) and ``orbit_constants`` (the Earth
    constant set whose mu predicts the orbit between orbit states)."""
    from gnc_core.orbit.constants import CONSTANT_SETS, constants_by_name
    from gnc_sim.clock import core as clock_core
    name = 'orbit_state_period_s'
    value = params.get(node, name, 0.0,
                       'orbit_source = orbit_state: sim time between the orbit states the orbit '
                       "plant publishes [s] (its lockstep_period_s); 0 = every tick. The plant waits "
                       'for one only at t = k * orbit_state_period_s and predicts the orbit by '
                       "two-body motion between; a whole multiple of the clock step and of this "
                       "plant's lockstep_period_s")
    try:
        period_ns = clock_core.period_ns_from_seconds(value)
    except clock_core.ConfigError as exc:
        raise ParameterError(name, str(exc).split(': ', 1)[1]) from None
    if period_ns > 0 and source != 'orbit_state':
        raise ParameterError(name, 'needs orbit_source = orbit_state')
    constants = lockstep.string('orbit_constants', params.get(
        node, 'orbit_constants', 'standard',
        'Earth constant set (as the orbit plant\'s constants) whose mu predicts the orbit between '
        'orbit states (orbit_state_period_s > 0)'), tuple(CONSTANT_SETS))
    return period_ns, constants_by_name(constants)


def declare_instruments(node, control_period_ns: int) -> dict:
    """Declare (on a Node) or read (from a dict) and validate the sensor and duty parameters."""
    def sigma(name, text):
        return lockstep.number(name, params.get(node, name, 0.0, text), minimum=0.0)

    mag_sigma = sigma('magnetometer_sigma_t', 'Magnetometer white noise, standard deviation per '
                      'axis [T] (0 = none); published as its covariance')
    mag_bias = lockstep.vector3('magnetometer_bias_t', params.get(
        node, 'magnetometer_bias_t', [0.0, 0.0, 0.0], 'Magnetometer constant bias, body axes [T]'))
    coupling = params.finite_list('magnetometer_coupling_t_per_am2', params.get(
        node, 'magnetometer_coupling_t_per_am2', [0.0] * 9,
        'Coil-to-magnetometer coupling C, 9 row-major entries [T per A m^2]: the measured field '
        'is b + C m_applied at the sample instant (0 = none)'), (9,))
    gyro_sigma = sigma('gyro_sigma_radps', 'Rate gyro white noise, standard deviation per axis '
                       '[rad/s] (0 = none); published as its covariance')
    gyro_bias = lockstep.vector3('gyro_bias_radps', params.get(
        node, 'gyro_bias_radps', [0.0, 0.0, 0.0], 'Rate gyro constant bias, body axes [rad/s]'))
    seed = lockstep.integer('seed', params.get(
        node, 'seed', 0, 'Seed of the sensor noise streams (magnetometer_noise, gyro_noise)'))
    if seed < 0:
        raise ParameterError('seed', f'must be an integer >= 0, got {seed!r}')
    duty_off = lockstep.number('duty_off_s', params.get(
        node, 'duty_off_s', 0.0,
        'Coils off for this long before each control instant (the magnetometer sample is taken '
        'with them off) [s]; 0 = no duty cycling; needs control_period_s > duty_off_s'),
        minimum=0.0)
    duty_off_ns = round(duty_off * lockstep.NS_PER_S)
    if duty_off > 0.0 and (control_period_ns <= 0 or duty_off_ns >= control_period_ns):
        raise ParameterError('duty_off_s', f'must be shorter than control_period_s '
                                           f'({control_period_ns / lockstep.NS_PER_S} s), got {duty_off!r}')
    config = sampled.SensorConfig(mag_sigma, mag_bias, tuple(coupling), gyro_sigma, gyro_bias)
    return dict(sensors=config, seed=seed, duty_off_ns=duty_off_ns)


def declare_field_model(node, orbit: OrbitConfig) -> OrbitConfig:
    """Declare (Node) or read (dict) the field-model parameters; ``orbit`` with its ``igrf`` set."""
    model = params.choice('field_model', params.get(
        node, 'field_model', 'dipole',
        "Geomagnetic field the plant simulates: 'dipole' (the tilted dipole of Eq. (5), from "
        "dipole_moment_tm3, dipole_tilt_deg, beta_m_deg) or 'igrf' (IGRF-14 via ppigrf at "
        'field_epoch_utc; beta_m_deg and the dipole constants are then not used by the plant)'),
        FIELD_MODELS)
    epoch_text = params.get(node, 'field_epoch_utc', DEFAULT_EPOCH,
                            'UTC date-time of t = 0 for the IGRF (ISO 8601, e.g. 2025-01-01T00:00:00; '
                            'IGRF-14 is valid 1900-01-01 to 2030-01-01); the ECI -> ECEF angle is the '
                            'GMST of this epoch plus earth_rate_radps * t')
    step = lockstep.number('igrf_table_step_s', params.get(
        node, 'igrf_table_step_s', 10.0,
        'Node spacing [s] of the IGRF table along the circular orbit, cubic interpolation '
        'between nodes (10 s: < 0.001 nT error on the paper\'s orbit)'), strictly_above=0.0)
    if model == 'dipole':
        return orbit
    if not isinstance(epoch_text, str):
        raise ParameterError('field_epoch_utc', f'must be an ISO 8601 string, got {epoch_text!r}')
    try:
        model_igrf = igrf.IgrfModel(igrf.parse_epoch(epoch_text), earth_rate=orbit.model.earth_rate,
                                    table_step=step)
    except ValueError as exc:
        raise ParameterError('field_epoch_utc', str(exc)) from None
    if orbit.neglect_field_rotation:
        raise ParameterError('field_model', "'igrf' needs neglect_field_rotation = false (case A* "
                                            'freezes the dipole field)')
    return dataclasses.replace(orbit, igrf=model_igrf)


def describe_field_model(orbit: OrbitConfig) -> str:
    """One log line on the field model in use."""
    if orbit.igrf is None:
        return 'field model: tilted dipole (Eq. (5))'
    m = orbit.igrf
    return (f'field model: IGRF-14 (ppigrf, degree {m.max_degree}) at {m.epoch.isoformat()} UTC, '
            f'GMST0 = {math.degrees(m.theta0):.6f} deg, Earth rate {m.earth_rate} rad/s, '
            f'table step {m.table_step} s; beta_m_deg and the dipole constants unused by the plant')
