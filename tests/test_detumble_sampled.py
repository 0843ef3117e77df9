"""The discrete controller of gnc_core.detumble.sampled and simulate's zero-order-hold options that
use it (field_rate='sampled', sensors, duty_off); no ROS.

Truth:
- the backward difference of the field samples against the exact db_B/dt of
  gnc_core.attitude.plant.AttitudePlant.field_body_rate along a torque-free case-B trajectory: its
  error is bounded by (T/2) max|d2b/dt2| (+ O(T^2)), halves when T halves (first order), and the
  difference equals the exact derivative at the midpoint t - T/2 to second order (error / 4);
- a duty-cycled simulate run against AttitudePlant (the numpy composition, not the fused kernel)
  advanced over [t_k, t_k+1 - off) with the law's dipole and [t_k+1 - off, t_k+1) with zero;
- the rate law through SampledLaw is the zero-order-hold rate law of simulate, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc_core.attitude import field as geomag
from gnc_core.attitude.plant import AttitudePlant
from gnc_core.detumble import laws, paper_cases, sampled, simulate

FINE = 0.025            # s, the finest sample spacing of the trajectory


def torque_free_case_b(duration=12.0):
    """Times (K,), field b_B (K, 3) T and exact db_B/dt (K, 3) T/s every FINE s, zero dipole."""
    plant = AttitudePlant([paper_cases.OMEGA0_AB], [paper_cases.Q0_AB], paper_cases.MOMENTS,
                          radius=paper_cases.RADIUS, period=paper_cases.PERIOD,
                          inclination=paper_cases.INCLINATION_BC, dipole_model=geomag.PAPER_DIPOLE,
                          step_angle=0.005)
    times, fields, rates = [], [], []
    for k in range(int(round(duration / FINE)) + 1):
        if k:
            plant.advance(FINE, np.zeros((1, 3)))
        times.append(plant.t)
        fields.append(plant.field_body()[0])
        rates.append(plant.field_body_rate()[0])
    return np.array(times), np.array(fields), np.array(rates)


def test_sampled_field_rate_error_is_first_order_in_the_control_period():
    t, b, rate = torque_free_case_b()
    second = np.linalg.norm(np.diff(rate, axis=0), axis=1) / FINE         # |d2b/dt2| estimate
    errors, midpoint_errors = {}, {}
    for stride in (8, 4, 2):                                               # T = 0.2, 0.1, 0.05 s
        period = stride * FINE
        law = sampled.SampledLaw('bdot', 1.0, 1.0, 1.0, 'clip')
        e, e_mid = [], []
        for k in range(0, len(t), stride):
            difference = law.field_rate(t[k], b[k])
            law.command(t[k], np.zeros(3), b[k])
            if difference is None:
                assert k == 0                                              # first-sample rule
                continue
            e.append(np.linalg.norm(difference - rate[k]))
            e_mid.append(np.linalg.norm(difference - rate[k - stride // 2]))
        errors[period], midpoint_errors[period] = max(e), max(e_mid)
        # the bound, with 10 % for the O(T^2) term and the estimate of max|b''| on a 0.025 s grid
        assert errors[period] <= 0.5 * period * second.max() * 1.1, (period, errors[period])
    print({p: f'{e:.3e} T/s' for p, e in errors.items()}, f'max|b|: {np.abs(b).max():.2e} T')
    assert 1.8 < errors[0.2] / errors[0.1] < 2.2 and 1.8 < errors[0.1] / errors[0.05] < 2.2
    assert 3.5 < midpoint_errors[0.2] / midpoint_errors[0.1] < 4.5
    assert midpoint_errors[0.2] < 0.1 * errors[0.2]


def test_sampled_law_first_sample_rule_and_laws():
    gain, k_bdot = 1.3e-3, 2.5e6
    b0, b1 = np.array([2e-5, -1e-5, 3e-5]), np.array([2.1e-5, -0.9e-5, 2.9e-5])
    for law in sampled.LAWS:
        controller = sampled.SampledLaw(law, gain, k_bdot, 2.0, 'clip')
        dipole, saturated, ok = controller.command(0.0, [0.1, 0.2, -0.1], b0)
        if law == 'rate':
            assert ok
            expected = laws.saturate(laws.rate_feedback([0.1, 0.2, -0.1], b0, gain), 2.0)[0]
            np.testing.assert_array_equal(dipole, expected)
            continue
        assert not ok and np.array_equal(dipole, np.zeros(3)) and not saturated.any()
        same_time = controller.command(0.0, np.zeros(3), b1)
        assert not same_time[2]                                            # no derivative at dt = 0
        dipole, _, ok = controller.command(0.2, np.zeros(3), b0)
        rate = (b0 - b1) / 0.2
        raw = laws.bdot(rate, k_bdot) if law == 'bdot' else laws.modified_bdot(b0, rate, gain)
        assert ok
        np.testing.assert_array_equal(dipole, laws.saturate(raw, 2.0)[0])


def test_rate_law_through_sampled_law_is_the_zero_order_hold_rate_law():
    case = dict(paper_cases.case_b(0.01), control_period=0.2, record_interval=1.0)
    exact = simulate.simulate(**case)
    discrete = simulate.simulate(**dict(case, field_rate='sampled'))
    np.testing.assert_array_equal(exact.history['omega'], discrete.history['omega'])


def test_duty_cycled_simulate_is_the_plant_with_the_coils_off_before_each_sample():
    period, off, holds = 0.2, 0.02, 10
    case = paper_cases.case_b(holds * period / paper_cases.PERIOD)
    result = simulate.simulate(**dict(case, control_period=period, duty_off=off))
    plant = AttitudePlant(case['omega0'], case['q0'], paper_cases.MOMENTS, radius=paper_cases.RADIUS,
                          period=paper_cases.PERIOD, inclination=paper_cases.INCLINATION_BC,
                          dipole_model=geomag.PAPER_DIPOLE)
    law = sampled.SampledLaw('rate', result.gain, result.bdot_gain, 2.0, 'clip')
    energy = 0.0
    for _ in range(holds):
        dipole, _, _ = law.command(plant.t, plant.omega_body, plant.field_body())
        plant.advance(period - off, dipole)
        plant.advance(off, np.zeros((1, 3)))
        energy += float(np.sum(np.abs(dipole))) * (period - off)
    # the fused kernel and the numpy composition: round-off, ~1e-15 per step over ~40 steps
    np.testing.assert_allclose(result.final_omega_body, plant.omega_body, rtol=0, atol=1e-13)
    assert result.energy_total_Am2s[0] == pytest.approx(energy, rel=1e-12)
    assert result.parameters['duty_off_s'] == off and result.parameters['seed'] == 0
    no_duty = simulate.simulate(**dict(case, control_period=period))
    assert np.abs(no_duty.final_omega_body - plant.omega_body).max() > 1e-5     # it mattered


def test_duty_split_and_the_coils_at_the_sample_instant():
    assert sampled.duty_split(0, 200, 200, 20) == [(0, 180, True), (180, 200, False)]
    assert sampled.duty_split(0, 100, 200, 20) == [(0, 100, True)]
    assert sampled.duty_split(100, 200, 200, 20) == [(100, 180, True), (180, 200, False)]
    assert sampled.duty_split(185, 200, 200, 20) == [(185, 200, False)]
    assert sampled.duty_split(0, 200, 200, 0) == [(0, 200, True)]
    assert [sampled.coils_on_at(t, 200, 20) for t in (0, 100, 180, 181, 200, 400)] == \
        [False, True, True, False, False, False]
    assert sampled.coils_on_at(200, 200, 0) and sampled.coils_on_at(200, 0, 20)


def test_sensor_runs_are_seeded_and_recorded():
    config = sampled.SensorConfig(1e-7, (1e-6, 0.0, 0.0), (0.0,) * 9, 1e-4, (0.0, 0.0, 1e-4))
    case = dict(paper_cases.case_b(0.003), control_period=0.2, sensors=config)
    a, b = simulate.simulate(**dict(case, seed=4)), simulate.simulate(**dict(case, seed=4))
    c = simulate.simulate(**dict(case, seed=5))
    np.testing.assert_array_equal(a.final_omega_body, b.final_omega_body)
    assert not np.array_equal(a.final_omega_body, c.final_omega_body)
    assert a.parameters['sensors'] == config.as_dict() and a.parameters['seed'] == 4


@pytest.mark.parametrize('change, text', [
    ({'duty_off': 0.2}, 'duty_off'),
    ({'duty_off': -0.01}, 'duty_off'),
    ({'duty_off': math.nan}, 'duty_off'),
    ({'duty_off': 0.02, 'control_period': None}, 'duty_off'),
    ({'field_rate': 'sampled', 'control_period': None}, 'control_period'),
    ({'field_rate': 'central'}, 'field_rate'),
    ({'law': 'bdot', 'sensors': sampled.SensorConfig()}, "field_rate='sampled'"),
    ({'sensors': sampled.SensorConfig(magnetometer_sigma_t=-1.0)}, 'magnetometer sigma_t'),
    ({'sensors': sampled.SensorConfig(gyro_bias_radps=(0.0, math.nan, 0.0))}, 'gyro bias_radps'),
    ({'sensors': sampled.SensorConfig(coupling_t_per_am2=(math.inf,) + (0.0,) * 8)},
     'coupling_t_per_am2'),
    ({'seed': -1}, 'seed'),
])
def test_bad_discrete_controller_input_is_refused_naming_it(change, text):
    case = dict(paper_cases.case_b(0.001), control_period=0.2)
    with pytest.raises(ValueError, match=text.replace('(', r'\(')):
        simulate.simulate(**dict(case, **change))


@pytest.mark.parametrize('name', ['detumble-b-sensors', 'detumble-b-duty'])
def test_the_sensor_and_duty_scenarios_give_valid_node_parameters(name):
    """The nodes' own start-up checks accept the scenario's parameters (the orchestrator's check
    validates the file's structure), and they say what the file means."""
    from attitude_plant.node import plant_config
    from detumble_ctrl.node import controller_config

    from gnc_sim.orchestrator import load_scenario
    spec = load_scenario(name)
    plant = plant_config(spec.node_params('attitude_plant'))
    controller = controller_config(spec.node_params('detumble_ctrl'))
    assert controller['inputs'] == 'sensors' and plant['control_period_ns'] == 200_000_000
    assert plant['seed'] == 1
    if name == 'detumble-b-duty':
        assert plant['duty_off_ns'] == 20_000_000
        np.testing.assert_allclose(plant['sensors'].coupling(),
                                   1e-7 / 0.4**3 * np.diag([-1.0, -1.0, 2.0]), rtol=1e-15)
    else:
        assert plant['sensors'].magnetometer_sigma_t == 1e-7 and plant['sensors'].gyro_sigma_radps == 1e-4
