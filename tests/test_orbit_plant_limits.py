"""The orbit plant's physical limits and end conditions, ROS-free (issue 10, item 3).

Per-burn delta-v (the rocket equation over the propellant left) and thrust limits are on by
default from each spacecraft's configuration (thrust, mass, Isp, propellant); an impact (below
``impact_altitude_m``) or an escape (specific energy >= 0) is reported by ``end_condition``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc_core.guidance.table1 import example_states
from gnc_core.orbit.constants import STANDARD
from orbit_plant import core

NS = 1_000_000_000
SERVICER, TARGET = example_states()


def plant(propulsion=None, **config):
    propulsion = propulsion or {}
    spacecraft = (core.SpacecraftConfig('servicer', tuple(SERVICER), **propulsion),
                  core.SpacecraftConfig('target', tuple(TARGET), **propulsion))
    return core.OrbitPlant(core.PlantConfig(spacecraft, **config), 0)


def coast(ticks_s):
    p = plant()
    for t in ticks_s:
        p.step_to(round(t * NS))
    return p.states()


def test_the_default_configuration_is_the_papers_servicer_with_its_limits_on():
    config = core.PlantConfig((core.SpacecraftConfig('servicer', tuple(SERVICER)),))
    assert config.thrust_limit == 'thrust' and config.delta_v_limit == 'propellant'
    sc = config.spacecraft[0]
    # (24) of the paper with its T = 10 kN, Isp = 300 s, 1 km/s in 30 s gives the 354 kg
    implied = 30.0 * sc.thrust_n / (sc.isp_s * core.G0 * (1.0 - math.exp(-1000.0 / (sc.isp_s * core.G0))))
    assert abs(implied - sc.mass_kg) < 0.5
    # the capacity is the delta-v that burns exactly the propellant (rocket equation, forwards)
    assert math.isclose(sc.mass_kg * math.exp(-sc.delta_v_capacity_mps / (sc.isp_s * core.G0)), sc.dry_mass_kg,
                        rel_tol=1e-12)
    assert sc.delta_v_capacity_mps > 2559.0 * 1.1          # the paper's own flight (Table 2), with 10 % to spare
    assert math.isclose(sc.max_acceleration_mps2, sc.thrust_n / sc.mass_kg)


@pytest.mark.parametrize('duration_s', [30.0, 1e7])
def test_a_1e6_mps_command_is_refused_by_default_naming_the_limit_and_nothing_is_flown(duration_s):
    p = plant()
    p.step_to(100 * NS)
    with pytest.raises(core.CommandRejected) as info:
        p.schedule('servicer', 200 * NS, duration_s, [1e6, 0.0, 0.0])
    text = str(info.value)
    assert "delta-v 1e+06 m/s exceeds the servicer's per-burn limit" in text
    assert 'servicer.propellant_kg 220' in text and 'servicer.isp_s 300' in text
    assert p.burns == []
    p.step_to(400 * NS)
    assert np.array_equal(p.states(), coast([100.0, 400.0]))


def test_the_thrust_limit_follows_the_spacecrafts_thrust_and_mass():
    p = plant()
    sc = p.config.spacecraft[0]
    most = sc.thrust_n / sc.mass_kg * 30.0                 # [m/s] in a 30 s burn at full thrust
    with pytest.raises(core.CommandRejected, match=r"servicer's thrust servicer.thrust_n = 10000 N"):
        p.schedule('servicer', 200 * NS, 30.0, [0.0, most * 1.001, 0.0])
    assert p.burns == []
    p.schedule('servicer', 200 * NS, 30.0, [0.0, most * 0.999, 0.0])
    # a lighter spacecraft with the same engine may accelerate more
    light = plant(propulsion={'mass_kg': 200.0, 'propellant_kg': 100.0})
    light.schedule('servicer', 200 * NS, 30.0, [0.0, most * 1.5, 0.0])


def test_the_per_burn_limit_is_the_propellant_left_after_the_burns_flown_and_scheduled():
    p = plant(thrust_limit='none')
    sc = p.config.spacecraft[0]
    capacity = sc.delta_v_capacity_mps
    p.schedule('servicer', 100 * NS, 30.0, [600.0, 0.0, 0.0])
    p.schedule('servicer', 1000 * NS, 30.0, [0.0, 0.0, 400.0])
    left = capacity - 1000.0
    assert math.isclose(p.delta_v_left('servicer'), left, rel_tol=1e-12)
    # the propellant left is what the rocket equation leaves after 1000 m/s
    assert math.isclose(p.propellant_left('servicer'),
                        sc.mass_kg * math.exp(-1000.0 / (sc.isp_s * core.G0)) - sc.dry_mass_kg, rel_tol=1e-12)
    with pytest.raises(core.CommandRejected, match='per-burn limit'):
        p.schedule('servicer', 2000 * NS, 30.0, [left + 1.0, 0.0, 0.0])
    p.step_to(115 * NS)                                    # half of the first burn flown: the same budget
    assert math.isclose(p.delta_v_left('servicer'), left, rel_tol=1e-9)
    p.step_to(1100 * NS)
    assert math.isclose(p.delta_v_left('servicer'), left, rel_tol=1e-9)
    p.schedule('servicer', 2000 * NS, 30.0, [left - 1.0, 0.0, 0.0])
    assert p.delta_v_left('servicer') < 1.0 + 1e-6
    assert math.isclose(p.delta_v_left('target'), capacity)   # each spacecraft has its own tanks
    with pytest.raises(core.CommandRejected, match=r"exceeds the servicer's per-burn limit 1 m/s"):
        p.schedule('servicer', 3000 * NS, 30.0, [2.0, 0.0, 0.0])


def test_limits_none_fly_what_is_commanded():
    p = plant(thrust_limit='none', delta_v_limit='none')
    p.schedule('servicer', 200 * NS, 30.0, [1e6, 0.0, 0.0])
    assert len(p.burns) == 1


@pytest.mark.parametrize('fields, words', [
    (dict(propellant_kg=354.0), 'propellant_kg must be >= 0 and below'),
    (dict(propellant_kg=-1.0), 'propellant_kg must be >= 0'),
    (dict(thrust_n=0.0), 'thrust_n must be finite and > 0'),
    (dict(isp_s=math.nan), 'isp_s must be finite and > 0'),
])
def test_a_bad_spacecraft_configuration_is_refused(fields, words):
    with pytest.raises(ValueError, match=words):
        core.SpacecraftConfig('servicer', tuple(SERVICER), **fields)
    with pytest.raises(ValueError, match='delta_v_limit'):
        core.PlantConfig((core.SpacecraftConfig('servicer', tuple(SERVICER)),), delta_v_limit='fuel')
    with pytest.raises(ValueError, match='impact_altitude_m'):
        core.PlantConfig((core.SpacecraftConfig('servicer', tuple(SERVICER)),), impact_altitude_m=-1.0)


def test_end_condition_of_states():
    r_floor = core.EQUATORIAL_RADIUS_M + core.IMPACT_ALTITUDE_M
    names = ['servicer', 'target']
    assert core.end_condition(names, [SERVICER, TARGET], 0) is None
    low = np.array([r_floor - 1.0, 0.0, 0.0, 0.0, 7000.0, 0.0])
    ended = core.end_condition(names, [SERVICER, low], 5 * NS)
    assert (ended.kind, ended.spacecraft, ended.t_ns) == ('impact', 'target', 5 * NS)
    assert math.isclose(ended.altitude_m, core.IMPACT_ALTITUDE_M - 1.0)
    assert 'target hit the Earth at sim time 5.000 s: altitude 99.999 km' in ended.describe()
    v_escape = math.sqrt(2.0 * STANDARD.mu / np.linalg.norm(SERVICER[:3]))
    fast = np.concatenate([SERVICER[:3], SERVICER[3:] / np.linalg.norm(SERVICER[3:]) * v_escape * 1.0001])
    ended = core.end_condition(names, [fast, TARGET], 0)
    assert (ended.kind, ended.spacecraft) == ('escape', 'servicer') and ended.energy_jpkg >= 0
    assert 'servicer escaped at sim time 0.000 s: specific orbital energy' in ended.describe()
    assert core.end_condition(names, [np.full(6, math.nan), TARGET], 0).kind == 'escape'
    assert core.end_condition(names, [SERVICER, low], 0, floor_m=0.0) is None   # the floor is a parameter


def test_a_burn_that_stops_the_servicer_ends_in_an_impact_at_the_free_fall_time():
    p = plant(thrust_limit='none', delta_v_limit='none')
    burn = 1.0                                              # a short burn: nearly an impulse at t = 0
    p.schedule('servicer', 0, burn, -np.asarray(SERVICER[3:]))
    ended, t = None, 0
    while ended is None:
        t += 1
        p.step_to(t * NS)
        ended = p.end_condition()
    assert (ended.kind, ended.spacecraft) == ('impact', 'servicer')
    # radial free fall from r0 to the floor (two-body): t = sqrt(r0^3 / 2 mu) (sqrt(x (1 - x)) + acos(sqrt(x)))
    r0 = float(np.linalg.norm(SERVICER[:3]))
    x = (core.EQUATORIAL_RADIUS_M + core.IMPACT_ALTITUDE_M) / r0
    t_fall = math.sqrt(r0 ** 3 / (2.0 * STANDARD.mu)) * (math.sqrt(x * (1.0 - x)) + math.acos(math.sqrt(x)))
    assert abs(ended.t_ns / NS - t_fall) < 5.0             # J2 and the 1 s burn: a few seconds
    assert -5e3 < ended.altitude_m - core.IMPACT_ALTITUDE_M < 0.0


def test_a_burn_to_escape_ends_at_the_tick_the_energy_turns_positive():
    p = plant(thrust_limit='none', delta_v_limit='none')
    r = float(np.linalg.norm(SERVICER[:3]))
    v = np.asarray(SERVICER[3:])
    dv = v / np.linalg.norm(v) * (math.sqrt(2.0 * STANDARD.mu / r) - np.linalg.norm(v) + 100.0)
    p.schedule('servicer', 10 * NS, 30.0, dv)
    ended = None
    for t in range(1, 100):
        p.step_to(t * NS)
        ended = p.end_condition()
        if ended is not None:
            break
    assert (ended.kind, ended.spacecraft) == ('escape', 'servicer')
    assert 10 * NS < ended.t_ns <= 40 * NS                 # during the burn, once the energy crosses 0
