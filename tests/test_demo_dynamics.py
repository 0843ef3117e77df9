"""Demo physics and law (gnc_sim.demo.dynamics) against their closed forms; no ROS."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc_sim.demo import dynamics, figures
from gnc_sim.demo.dynamics import ControllerParams, PlantParams, SpinPlant

NS = 1_000_000_000
PLANT = PlantParams(inertia_kgm2=0.002, initial_rate_radps=0.3,
                    field_body_t=(2.0e-5, 1.0e-5, -3.0e-5), disturbance_torque_std_nm=0.0)
CTRL = ControllerParams(gain=1.0e-4, dipole_limit_am2=0.5)


def closed_loop(plant: PlantParams, ctrl: ControllerParams, step_ns: int, steps: int):
    """What the demo graph does, without ROS: rates at every tick."""
    body = SpinPlant(plant)
    body.start(0)
    rates = [body.rate_radps]
    for k in range(1, steps + 1):
        dipole, _ = dynamics.rate_damping_dipole((0.0, 0.0, body.rate_radps),
                                                 plant.field_body_t, ctrl.gain,
                                                 ctrl.dipole_limit_am2)
        body.step(k * step_ns, dipole)
        rates.append(body.rate_radps)
    return body, rates


def test_the_law_matches_numpy_and_damps_the_perpendicular_rate():
    rng = np.random.default_rng(3)
    for _ in range(20):
        b, w = rng.normal(size=3) * 3e-5, rng.normal(size=3)
        dipole, saturated = dynamics.rate_damping_dipole(w, b, 1e-4, 1e9)
        expected = -1e-4 * np.cross(b, w) / (b @ b)
        np.testing.assert_allclose(dipole, expected, rtol=1e-12)
        torque = np.array(dynamics.magnetic_torque(dipole, b))
        w_perp = w - (w @ b) / (b @ b) * b
        np.testing.assert_allclose(torque, -1e-4 * w_perp, rtol=1e-9, atol=1e-18)
        assert saturated == [False, False, False]


def test_saturation_clips_each_axis_and_flags_it():
    dipole, saturated = dynamics.rate_damping_dipole((0.0, 0.0, 10.0), (2e-5, 1e-5, -3e-5),
                                                     1e-4, 0.5)
    assert saturated == [True, True, False]
    assert dipole[0] == -0.5 and dipole[1] == 0.5 and dipole[2] == 0.0
    assert dynamics.rate_damping_dipole((0, 0, 1), (0, 0, 0), 1.0, 1.0)[0] == [0.0] * 3


def test_unsaturated_rate_follows_the_discrete_closed_form_exactly():
    step_ns, steps = 100_000_000, 600
    assert PLANT.initial_rate_radps < dynamics.saturation_rate_radps(PLANT, CTRL)
    _, rates = closed_loop(PLANT, CTRL, step_ns, steps)
    a = dynamics.decay_rate_per_s(PLANT, CTRL)
    assert a == pytest.approx(1e-4 * (5.0 / 14.0) / 0.002)
    for k in (1, 10, 100, steps):
        assert rates[k] == pytest.approx(PLANT.initial_rate_radps * (1 - a * 0.1) ** k,
                                         rel=1e-12)
    assert rates[-1] == pytest.approx(dynamics.closed_form_rate(PLANT, CTRL, 0.1, steps),
                                      rel=1e-12)


def test_small_steps_converge_to_the_continuous_exponential():
    errors = []
    for step_ns, steps in ((100_000_000, 100), (10_000_000, 1000)):
        _, rates = closed_loop(PLANT, CTRL, step_ns, steps)
        exact = dynamics.continuous_rate(PLANT, CTRL, 10.0)
        errors.append(abs(rates[-1] - exact) / exact)
    assert errors[0] < 1e-2 and errors[1] < errors[0] / 5   # first order in the step


def test_constant_torque_step_is_exact_for_angle_and_rate():
    body = SpinPlant(PlantParams(inertia_kgm2=2.0, initial_rate_radps=0.5,
                                 field_body_t=(0.0, 1.0, 0.0)))
    body.start(0)
    body.step(3 * NS, (0.0, 0.0, -4.0))          # m x b = (4, 0, 0)... z torque is 0
    assert body.rate_radps == 0.5 and body.angle_rad == pytest.approx(1.5)
    body.step(5 * NS, (4.0, 0.0, 0.0))           # m x b = (0, 0, 4): alpha = 2 rad/s^2
    assert body.rate_radps == pytest.approx(0.5 + 2.0 * 2.0)
    assert body.angle_rad == pytest.approx(1.5 + 0.5 * 2.0 + 0.5 * 2.0 * 4.0)
    x, y, z, w = body.q_orbit_to_body()
    half = 0.5 * math.remainder(body.angle_rad, 2 * math.pi)
    assert (x, y) == (0.0, 0.0) and z == pytest.approx(-math.sin(half))
    assert w == pytest.approx(math.cos(half)) and z * z + w * w == pytest.approx(1.0)
    with pytest.raises(ValueError, match='not forward'):
        body.step(5 * NS, (0.0, 0.0, 0.0))


def test_disturbance_is_seeded_and_stream_named():
    def rates(seed):
        noisy = PlantParams(**{**PLANT.__dict__, 'disturbance_torque_std_nm': 1e-6,
                               'seed': seed})
        return closed_loop(noisy, CTRL, 100_000_000, 50)[1]
    assert rates(1) == rates(1)
    assert rates(1) != rates(2)
    assert rates(1) != closed_loop(PLANT, CTRL, 100_000_000, 50)[1]
    first = dynamics.rng_for(1, 'disturbance').normal()
    assert first == dynamics.rng_for(1, 'disturbance').normal()
    assert first != dynamics.rng_for(1, 'other').normal()


def test_figures_compare_the_recorded_rate_with_the_closed_form(tmp_path):
    steps = 50
    _, rates = closed_loop(PLANT, CTRL, 100_000_000, steps)
    (tmp_path / 'params').mkdir()
    (tmp_path / 'params' / 'plant.yaml').write_text(
        'plant:\n  ros__parameters:\n    inertia_kgm2: 0.002\n    initial_rate_radps: 0.3\n'
        '    field_body_t: [2.0e-5, 1.0e-5, -3.0e-5]\n    disturbance_torque_std_nm: 0.0\n')
    (tmp_path / 'params' / 'controller.yaml').write_text(
        'controller:\n  ros__parameters:\n    gain: 1.0e-4\n    dipole_limit_am2: 0.5\n')
    states = [{'header.stamp.sec': str(k // 10), 'header.stamp.nanosec': str(k % 10 * 10 ** 8),
               'angular_velocity_body_radps.z': repr(r)} for k, r in enumerate(rates)]
    commands = [{'dipole_body_am2.x': '-0.2', 'dipole_body_am2.y': '0.4',
                 'dipole_body_am2.z': '0.0', 'saturated.0': 'False', 'saturated.1': 'True',
                 'saturated.2': 'False'}]
    out = figures.compute(tmp_path, {figures.STATE_TOPIC: states[::-1],
                                     figures.COMMAND_TOPIC: commands})
    assert out['states'] == steps + 1 and out['final_time_s'] == pytest.approx(5.0)
    assert out['final_rate_radps'] == rates[-1]
    assert abs(out['final_rate_error_radps']) < 1e-12
    assert out['decay_time_constant_s'] == pytest.approx(1 / dynamics.decay_rate_per_s(PLANT,
                                                                                       CTRL))
    assert out['saturated_commands'] == 1 and out['max_abs_dipole_am2'] == 0.4
