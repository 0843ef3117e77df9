"""Parameters shared by the attitude plant and the detumble controller (declared and validated
here so both read the orbit, the dipole, the inertia and the control period the same way; a
scenario gives them once in its ``/**`` section). In gnc_sim, not in either package, because the
controller is flight software and must not import the plant package (nor the plant the
controller's); the plant's own parameters are :mod:`gnc_sim.attitude_plant_params`.

Angles are given in degrees (``*_deg``) and converted to rad here; everything else SI.
Each bad value raises ``gnc_sim.lockstep.ParameterError`` naming the parameter (exit code 2).
"""

from __future__ import annotations

import math

import numpy as np
from rclpy.node import Node

from gnc_core.attitude import field as geomag
from gnc_core.attitude import plant
from gnc_core.detumble.simulate import orbit_period
from gnc_sim import lockstep
from gnc_sim.lockstep import ParameterError

PAPER_MOMENTS = [0.33, 0.37, 0.35]        # kg m^2, Table 1
NS_PER_S = lockstep.NS_PER_S


def get(source, name: str, default, description: str):
    """The value of parameter ``name``: declared on a Node (with its description), or read from a
    plain dict of parameter values (a run's params file, for figures), default if absent."""
    if isinstance(source, dict):
        value = source.get(name, default)
        if isinstance(value, str) and isinstance(default, float):
            try:        # PyYAML (YAML 1.1) reads 1.0e5 as a string, ROS's parser as a float
                return float(value)
            except ValueError:
                pass
        return value
    return lockstep.declare(source, name, default, description)


def finite_list(name: str, value, sizes: tuple[int, ...]) -> list[float]:
    """A list parameter of finite numbers with one of the given lengths."""
    if not isinstance(value, (list, tuple)) or len(value) not in sizes:
        raise ParameterError(name, f'must be a list of {" or ".join(map(str, sizes))} numbers, '
                                   f'got {value!r}')
    return [lockstep.number(f'{name}[{i}]', v) for i, v in enumerate(value)]


def choice(name: str, value, options: tuple[str, ...]) -> str:
    if value not in options:
        raise ParameterError(name, f'must be one of {", ".join(options)}; got {value!r}')
    return value


def flag(name: str, value) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(name, f'must be true or false, got {value!r}')
    return value


def declare_inertia(node: Node) -> np.ndarray:
    """``inertia_kgm2``: 3 principal moments or 9 row-major entries, body axes [kg m^2]."""
    raw = get(node, 'inertia_kgm2', PAPER_MOMENTS,
                           'Inertia in body axes [kg m^2]: 3 principal moments (J1, J2, J3) or the '
                           '9 entries of the symmetric tensor, row-major; must be symmetric and '
                           'positive definite')
    values = finite_list('inertia_kgm2', raw, (3, 9))
    try:
        return plant.inertia_tensor(values)
    except ValueError as exc:
        raise ParameterError('inertia_kgm2', str(exc)) from None


def declare_orbit(node: Node) -> plant.OrbitConfig:
    """The circular orbit and tilted dipole of the paper; the unstated angles are parameters."""
    def num(name, default, text, **bounds):
        return lockstep.number(name, get(node, name, default, text), **bounds)

    radius = num('orbit_radius_m', 7021.0e3, 'Radius of the circular orbit [m] (paper: 7021 km); '
                 'ignored when orbit_altitude_m >= 0', strictly_above=0.0)
    altitude = num('orbit_altitude_m', -1.0, 'Altitude of the circular orbit above a 6371 km '
                   'Earth radius [m] (paper: 650 km); negative = use orbit_radius_m')
    if altitude >= 0.0:
        radius = plant.EARTH_RADIUS_M + altitude
    period = num('orbit_period_s', 5855.0, 'Orbit period [s] (paper, Table 1: 5855 s); 0 = '
                 'Keplerian period of the radius', minimum=0.0)
    if period == 0.0:
        period = orbit_period(radius)
    inclination = num('inclination_deg', 65.0, 'Orbit inclination [deg] (paper: 11 deg case A, '
                      '65 deg cases B and C)', minimum=0.0)
    if inclination > 180.0:
        raise ParameterError('inclination_deg', f'must be <= 180, got {inclination!r}')
    raan = num('raan_deg', 0.0, "Right ascension of the orbit's ascending node at t = 0 [deg] "
               '(unstated in the paper)')
    beta_m = num('beta_m_deg', 0.0, 'Right ascension at t = 0 of the ascending node of the '
                 'geomagnetic equator on the equator [deg] (the paper\'s beta_m, unstated)')
    arg_lat0 = num('arg_lat0_deg', 0.0, 'Initial orbit phase: argument of latitude from the '
                   'ascending node at t = 0 [deg] (unstated in the paper)')
    moment = num('dipole_moment_tm3', geomag.PAPER_DIPOLE.moment,
                 "Earth's dipole strength M [T m^3]: field magnitude on the geomagnetic equator "
                 'times r^3 (paper: 7.8379e6 T km^3); must be > 0 (no zero field)',
                 strictly_above=0.0)
    tilt = num('dipole_tilt_deg', math.degrees(geomag.PAPER_DIPOLE.tilt),
               'Tilt gamma_m of the dipole axis from the polar axis [deg] (paper: 11.44 deg)',
               minimum=0.0)
    if tilt > 180.0:
        raise ParameterError('dipole_tilt_deg', f'must be <= 180, got {tilt!r}')
    earth_rate = num('earth_rate_radps', geomag.EARTH_ROTATION_RATE,
                     "Earth's rotation rate [rad/s] (unstated in the paper: IERS value)")
    frozen = flag('neglect_field_rotation', get(
        node, 'neglect_field_rotation', False,
        "Paper's case A*: the field in the orbit frame is frozen at its t = 0 value and the "
        'orbit frame is taken as inertial'))
    model = geomag.DipoleModel(moment, math.radians(tilt), earth_rate)
    return plant.OrbitConfig(radius, period, math.radians(inclination), math.radians(raan),
                            math.radians(beta_m), math.radians(arg_lat0), model, frozen)


def declare_control_period_ns(node: Node) -> int:
    """``control_period_s``: 0 = the controller answers every state; else it answers (and the
    plant waits for) only the states at whole multiples of the period in sim time."""
    period = lockstep.number('control_period_s', get(
        node, 'control_period_s', 0.0,
        'Control period [s]: 0 = a command for every state (every tick); > 0 = commands only for '
        'the states at t = k * control_period_s, held in between (give the same value to the plant '
        'and the controller; a whole multiple of the clock step)'), minimum=0.0)
    period_ns = round(period * NS_PER_S)
    if period > 0.0 and abs(period_ns - period * NS_PER_S) > 1e-3:
        raise ParameterError('control_period_s', f'must be a whole number of nanoseconds, got {period!r}')
    return period_ns


def declare_control_period_after_ns(node: Node, period_ns: int) -> int:
    """``control_period_after_detumble_s``: the control period once ``/mission/phase`` leaves the
    detumble phase (a slower rate-damping loop while guidance flies; 0 = no change), a whole
    multiple of ``control_period_s``: :class:`gnc_core.detumble.sampled.ControlSchedule`."""
    name = 'control_period_after_detumble_s'
    after = lockstep.number(name, get(
        node, name, 0.0,
        'Control period once the mission manager leaves the detumble phase on /mission/phase [s] '
        '(from the first multiple of it after the phase change); 0 = control_period_s throughout. '
        'Give the plant and the controller the same value; a whole multiple of control_period_s and '
        "of the clock step (the plant and controller then work only at those ticks)"), minimum=0.0)
    after_ns = round(after * NS_PER_S)
    if after > 0.0 and abs(after_ns - after * NS_PER_S) > 1e-3:
        raise ParameterError(name, f'must be a whole number of nanoseconds, got {after!r}')
    if after_ns and period_ns and after_ns % period_ns:
        raise ParameterError(name, f'must be a whole multiple of control_period_s '
                                   f'({period_ns / NS_PER_S:g} s), got {after!r}')
    return after_ns


def declare_phase_sender(node: Node) -> str:
    """``phase_sender``: the only node whose /mission/phase is taken for the control-period switch
    (``control_period_after_detumble_s``; gnc_sim.authority)."""
    from gnc_sim import authority
    return authority.check_commander('phase_sender', get(
        node, 'phase_sender', 'mission_manager',
        "Command authority: the only node whose messages on /mission/phase are taken (its node name, "
        "or /namespace/name); '*' takes any sender (e.g. ros2 topic pub by hand)"))


def declare_saturation(node: Node) -> tuple[float, str]:
    limit = lockstep.number('max_dipole_am2', get(
        node, 'max_dipole_am2', 2.0, 'Saturation of each magnetorquer coil [A m^2] (paper: 2)'),
        strictly_above=0.0)
    mode = choice('saturation', get(
        node, 'saturation', 'clip',
        "How saturation is applied (unstated in the paper): 'clip' each coil on its own, or "
        "'scale' the whole dipole by its largest coil (direction kept)"), ('clip', 'scale'))
    return limit, mode
