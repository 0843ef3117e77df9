"""Sensors and duty cycling through the graph (sim clock + attitude_plant + detumble_ctrl, real
processes via the orchestrator) against gnc_core.detumble.simulate with the same seed: the same
|omega|(t) to round-off, and the published measurements are the models' (checked against the
named noise streams drawn here and the recorded truth).

Case B, 0.05 orbit, 0.2 s clock = control period (so the plant's one draw per tick is the core's
one draw per control instant); the orchestrator gives every node the scenario's seed (1).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from _attitude_graph import columns, recorded, run_detumble_b

END_S = 292.8                     # 0.05 orbit, 1464 control periods
SEED = 1                          # scenarios/detumble-b.yaml
MAG = {'magnetometer_sigma_t': 1.0e-7, 'magnetometer_bias_t': [1.0e-6, -1.0e-6, 1.0e-6]}
GYRO = {'gyro_sigma_radps': 1.0e-4, 'gyro_bias_radps': [1.0e-4, -1.0e-4, 1.0e-4]}
# field of the coils at a magnetometer 0.4 m along +z_B (point dipole: 1e-7/r^3 (3 z z^T - I))
COUPLING = [-1.5625e-6, 0.0, 0.0, 0.0, -1.5625e-6, 0.0, 0.0, 0.0, 3.125e-6]
SENSOR_TOPICS = ('/attitude/magnetometer', '/attitude/gyro', '/attitude/magnetic_field')


def core_run(law: str, plant: dict, duty_off: float = 0.0):
    from gnc_core.detumble import paper_cases, sampled, simulate
    config = sampled.SensorConfig(
        plant.get('magnetometer_sigma_t', 0.0), tuple(plant.get('magnetometer_bias_t', (0.0,) * 3)),
        tuple(plant.get('magnetometer_coupling_t_per_am2', (0.0,) * 9)),
        plant.get('gyro_sigma_radps', 0.0), tuple(plant.get('gyro_bias_radps', (0.0,) * 3)))
    return simulate.simulate(**dict(paper_cases.case_b(END_S / paper_cases.PERIOD), law=law,
                                    control_period=0.2, record_interval=0.2, field_rate='sampled',
                                    sensors=config, seed=SEED, duty_off=duty_off))


def graph_rate(out):
    t, rows = recorded(out, '/attitude/state')
    return np.array(t), rows, np.linalg.norm(columns(rows, 'angular_velocity_body_radps'), axis=1)


@pytest.mark.parametrize('law, core_law', [('rate_feedback', 'rate'), ('bdot_modified', 'modified_bdot')])
def test_sensor_inputs_graph_equals_core_and_messages_are_the_models(tmp_path, ros_env, law, core_law):
    from gnc_core.detumble.montecarlo import stream
    plant = dict(MAG, **GYRO)
    out = run_detumble_b(tmp_path, ros_env, END_S, plant=plant,
                         controller={'law': law, 'inputs': 'sensors'}, record=SENSOR_TOPICS)
    t, states, rate = graph_rate(out)
    core = core_run(core_law, plant)
    truth = core_run(core_law, {})
    core_rate = np.linalg.norm(core.history['omega'][0], axis=1)
    assert len(states) == 1465 and np.allclose(core.history['t'], t, rtol=0, atol=1e-9)
    # round-off: ~1e-16 per step of ~1 rad/s over ~1e4 RK4 steps
    assert np.abs(rate - core_rate).max() < 1e-12, np.abs(rate - core_rate).max()
    assert np.abs(rate - np.linalg.norm(truth.history['omega'][0], axis=1)).max() > 1e-7  # noise mattered
    # the published measurements: truth + bias + sigma x the named streams' normals
    _, mag = recorded(out, '/attitude/magnetometer')
    _, gyro = recorded(out, '/attitude/gyro')
    _, ideal = recorded(out, '/attitude/magnetic_field')
    n = len(states)
    mag_noise = stream(SEED, 'magnetometer_noise').standard_normal((n, 3))
    gyro_noise = stream(SEED, 'gyro_noise').standard_normal((n, 3))
    b_true, w_true = columns(ideal, 'magnetic_field'), columns(states, 'angular_velocity_body_radps')
    np.testing.assert_allclose(columns(mag, 'magnetic_field'),
                               b_true + MAG['magnetometer_bias_t'] + 1e-7 * mag_noise, rtol=0, atol=1e-20)
    np.testing.assert_allclose(columns(gyro, 'angular_velocity'),
                               w_true + GYRO['gyro_bias_radps'] + 1e-4 * gyro_noise, rtol=0, atol=1e-15)
    assert mag[0]['header.frame_id'] == gyro[0]['header.frame_id'] == 'body'
    covariance = [float(mag[0][f'magnetic_field_covariance.{i}']) for i in range(9)]
    assert covariance == pytest.approx([1e-14, 0, 0, 0, 1e-14, 0, 0, 0, 1e-14], rel=1e-12, abs=0)
    covariance = [float(gyro[0][f'angular_velocity_covariance.{i}']) for i in range(9)]
    assert covariance == pytest.approx([1e-8, 0, 0, 0, 1e-8, 0, 0, 0, 1e-8], rel=1e-12, abs=0)
    assert float(gyro[0]['orientation_covariance.0']) == -1.0
    assert float(gyro[0]['linear_acceleration_covariance.0']) == -1.0
    p = json.loads((out / 'results.json').read_text())['figures']['parameters']
    assert p['controller_inputs'] == 'sensors' and p['seed'] == SEED
    assert p['sensors']['magnetometer_sigma_T'] == 1e-7 and p['sensors']['gyro_bias_radps'] == GYRO['gyro_bias_radps']


@pytest.mark.parametrize('duty_off', [0.0, 0.02])
def test_coupling_and_duty_cycling_graph_equals_core(tmp_path, ros_env, duty_off):
    """Coupling C without and with a 20 ms off window: the graph's |omega|(t) and energy are the
    core's; the magnetometer at the control instants is b + C m_held without duty cycling, exactly
    b with it (the coils are off)."""
    plant = {'magnetometer_coupling_t_per_am2': COUPLING, 'duty_off_s': duty_off}
    out = run_detumble_b(tmp_path, ros_env, END_S, plant=plant,
                         controller={'law': 'rate_feedback', 'inputs': 'sensors'},
                         record=SENSOR_TOPICS + ('/attitude/applied_dipole',))
    t, states, rate = graph_rate(out)
    core = core_run('rate', plant, duty_off)
    assert np.abs(rate - np.linalg.norm(core.history['omega'][0], axis=1)).max() < 1e-12
    figures = json.loads((out / 'results.json').read_text())['figures']
    assert figures['energy_total_Am2s'] == pytest.approx(float(core.energy_total_Am2s[0]), rel=1e-10)
    assert figures['parameters']['duty_off_s'] == duty_off
    _, mag = recorded(out, '/attitude/magnetometer')
    _, ideal = recorded(out, '/attitude/magnetic_field')
    _, applied = recorded(out, '/attitude/applied_dipole')
    held = np.vstack([np.zeros(3), columns(applied, 'dipole_body_am2')[:len(mag) - 1]])
    coupled = columns(ideal, 'magnetic_field') + held @ np.reshape(COUPLING, (3, 3)).T
    expected = columns(ideal, 'magnetic_field') if duty_off > 0 else coupled
    np.testing.assert_allclose(columns(mag, 'magnetic_field'), expected, rtol=0, atol=1e-20)
    assert np.abs(coupled - columns(ideal, 'magnetic_field')).max() > 1e-6    # coupling is not small
    if duty_off:
        without = core_run('rate', dict(plant, duty_off_s=0.0))
        assert figures['energy_total_Am2s'] < 0.95 * float(without.energy_total_Am2s[0])
