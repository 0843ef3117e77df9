"""The detumble controller node (detumble_ctrl), its functional core, and the core truth of the
whole graph.

- Core (no ROS): the gains are those of gnc_core.detumble.simulate (eq. (30), K = k/|b_mean|^2).
- Node: bad parameters exit 2 naming the parameter; a scripted plant in this process sends good,
  NaN, zero-field, over-saturating and out-of-order states; the commands must be the core laws'
  (bit for bit) or zero where the state was bad; the B-dot laws use the backward difference of the
  field samples at the control instants (gnc_core.detumble.sampled.SampledLaw).
- Graph: case B through sim clock + attitude_plant + detumble_ctrl (orchestrator, real
  processes) gives the same |omega|(t) as gnc_core.detumble.simulate with the same zero-order hold
  (0.2 s) and step rule, to round-off (measured: 5e-15 rad/s over 600 s); for the two B-dot laws
  the same as simulate(field_rate='sampled') (measured: < 1e-15 rad/s over 0.05 orbit).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from _attitude_graph import (NS, GraphTester, Processes, assert_bad_parameters_exit_2, clock_params,
                            columns, recorded, run_detumble_b, stamp_ns, vec)

REPO = __import__('pathlib').Path(__file__).resolve().parent.parent
CASE_B = {'inertia_kgm2': [0.33, 0.37, 0.35], 'inclination_deg': 65.0,
          'orbit_radius_m': 7021.0e3, 'orbit_period_s': 5855.0}


def config(**params):
    from detumble_ctrl import node
    return node.controller_config(dict(CASE_B, **params))


# -- core --------------------------------------------------------------------------------------

@pytest.mark.parametrize('law', ['rate_feedback', 'bdot'])
def test_gains_are_the_core_simulations(law):
    from gnc_core.detumble import paper_cases, simulate
    d = config(law=law)['design']
    sim = simulate.simulate(**dict(paper_cases.case_b(1e-3), law='rate' if law == 'rate_feedback'
                                   else law))
    assert d.gain_nms == pytest.approx(float(sim.gain[0]), rel=1e-15)
    assert d.gain_nms == pytest.approx(2 * (2 * math.pi / 5855) * (1 + math.sin(d.xi_m_rad)) * 0.33,
                                       rel=1e-15)
    assert math.degrees(d.xi_m_rad) == pytest.approx(65.0 - 11.44, abs=1e-9)  # beta' = 0 at t = 0
    if law == 'bdot':
        assert d.bdot_gain == pytest.approx(float(sim.bdot_gain[0]), rel=1e-15)
    assert config(gain_scale=0.5)['design'].gain_nms == pytest.approx(0.5 * d.gain_nms, rel=1e-15)
    assert config(gain_nms=1e-3)['design'].gain_scale == pytest.approx(1e-3 / d.gain_nms)


def test_state_checks():
    from detumble_ctrl import core
    good = [0.1, 0.2, 0.3], [2e-5, 0.0, 1e-5]
    assert core.check_state(*good) is None
    assert 'angular velocity' in core.check_state([math.nan, 0, 0], good[1])
    assert 'not finite' in core.check_state(good[0], [0, math.inf, 0])
    assert 'zero' in core.check_state(good[0], [0.0, 0.0, 0.0])
    assert 'quaternion' in core.check_state(*good, [0, 0, math.nan, 1])


# -- node: start-up ----------------------------------------------------------------------------

BAD_PARAMETERS = [
    ('inertia_kgm2', {'inertia_kgm2': [0.0, 0.37, 0.35]}, 'positive definite'),
    ('inertia_kgm2', {'inertia_kgm2': [0.33, 0.0, 0.02, 0.0, 0.37, 0.0, 0.0, 0.0, 0.35]},
     'symmetric'),
    ('law', {'law': 'pid'}, 'rate_feedback'),
    ('dipole_moment_tm3', {'dipole_moment_tm3': float('nan')}, 'finite'),
    ('gain_scale', {'gain_scale': 0.0}, '> 0'),
    ('gain_xi', {'gain_xi': 'mean'}, 'initial'),
    ('max_dipole_am2', {'max_dipole_am2': -2.0}, '> 0'),
    ('inputs', {'inputs': 'estimator'}, 'sensors'),
]


def test_bad_parameters_exit_2_naming_the_parameter(tmp_path, ros_env):
    with Processes(tmp_path, ros_env) as procs:
        assert_bad_parameters_exit_2(procs, 'detumble_ctrl', BAD_PARAMETERS)


# -- node: a scripted plant --------------------------------------------------------------------

NAN = float('nan')
B = [1.5e-5, -2.0e-5, 3.0e-5]


def scripted_state(t_ns: int):
    """(omega, field) the scripted plant publishes at t (a slowly turning field)."""
    k = t_ns // 200_000_000
    omega = [0.05 * (1 + 0.1 * k), -0.03, 0.02]
    field = [B[0] * math.cos(0.3 * k), B[1] + 1e-6 * k, B[2] * math.sin(0.3 * k + 1.0)]
    bad = {1: ([NAN, 0.0, 0.0], field), 2: (omega, [0.0, 0.0, 0.0]), 3: (omega, [0.0, NAN, 0.0]),
           4: ([1.0, -0.8, 0.5], field)}
    return bad.get(k, (omega, field))


def scripted_measurement(t_ns: int):
    """(gyro omega, magnetometer field) the scripted plant publishes at t: the state's, offset and
    scaled (so a controller fed the truth would give other commands)."""
    omega, field = scripted_state(t_ns)
    return [w + 1e-3 for w in omega], [1.01 * b for b in field]


def run_scripted_plant(tmp_path, ros_env, domain_id, nodes, end_s, extra=None):
    """Clock + the given controller nodes {name: (params, command topic)}; this process publishes
    the states; returns ({node: {stamp: (dipole, saturated)}}, logs)."""
    from geometry_msgs.msg import Vector3
    from gnc_msgs.msg import AttitudeState, DipoleCommand
    from sensor_msgs.msg import Imu, MagneticField

    from gnc_sim import lockstep
    commands = {name: {} for name in nodes}
    tester = GraphTester(domain_id, lambda t: publish(t) or True)
    pub = tester.node.create_publisher(AttitudeState, '/attitude/state', lockstep.DATA_QOS)
    gyro_pub = tester.node.create_publisher(Imu, '/attitude/gyro', lockstep.DATA_QOS)
    mag_pub = tester.node.create_publisher(MagneticField, '/attitude/magnetometer',
                                           lockstep.DATA_QOS)

    def send(t_ns, omega, field):
        msg = AttitudeState()
        lockstep.time_msg(t_ns, msg.header.stamp)
        msg.header.frame_id = 'body'
        msg.angular_velocity_body_radps = Vector3(x=omega[0], y=omega[1], z=omega[2])
        msg.magnetic_field_body_t = Vector3(x=field[0], y=field[1], z=field[2])
        msg.q_orbit_to_body.w = 1.0
        pub.publish(msg)
        omega_m, field_m = scripted_measurement(t_ns)
        gyro, mag = Imu(), MagneticField()
        gyro.header.stamp = mag.header.stamp = msg.header.stamp
        gyro.header.frame_id = mag.header.frame_id = 'body'     # the plant's sensors' frame (checked)
        gyro.angular_velocity = Vector3(x=omega_m[0], y=omega_m[1], z=omega_m[2])
        mag.magnetic_field = Vector3(x=field_m[0], y=field_m[1], z=field_m[2])
        first, second = (gyro_pub, gyro), (mag_pub, mag)
        if (t_ns // 200_000_000) % 2:                        # both arrival orders
            first, second = second, first
        first[0].publish(first[1])
        second[0].publish(second[1])

    def publish(t_ns):
        for stamp, omega, field in (extra or {}).get(t_ns, []):
            send(stamp, omega, field)
        send(t_ns, *scripted_state(t_ns))

    for name, (_, topic) in nodes.items():
        tester.node.create_subscription(
            DipoleCommand, topic,
            lambda m, n=name: commands[n].__setitem__(
                stamp_ns(m), (vec(m.dipole_body_am2), list(m.saturated))), lockstep.DATA_QOS)
    try:
        with Processes(tmp_path, ros_env) as procs:
            for name, (params, topic) in nodes.items():
                procs.start(name, 'detumble_ctrl', None, dict(CASE_B, **params),
                            remaps=(f'/attitude/dipole_command:={topic}',))
            tester.wait_for_participants(procs)
            clock = procs.start('sim_clock', 'gnc_sim', 'sim_clock',
                                clock_params(end_s, [*nodes, 'tester']))
            tester.spin_until(lambda: clock.poll() is not None, 120.0, 'the clock to finish')
            assert clock.returncode == 0, procs.log('sim_clock') + ''.join(map(procs.log, nodes))
            tester.spin_for(0.3)
            for name in nodes:
                assert procs.procs[name].poll() is None, procs.log(name)   # still running
            logs = {name: procs.log(name) for name in nodes}
    finally:
        tester.close()
    return commands, logs


def test_rate_feedback_commands_and_bad_states(tmp_path, ros_env, ros_domain):
    from gnc_core.detumble import laws
    old = {1_000_000_000: [(400_000_000, [0.5, 0.5, 0.5], B)]}   # an old stamp, before t = 1.0
    commands, logs = run_scripted_plant(
        tmp_path, ros_env, ros_domain.domain_id,
        {'detumble_ctrl': ({'law': 'rate_feedback'}, '/attitude/dipole_command')}, 1.4, old)
    got, log = commands['detumble_ctrl'], logs['detumble_ctrl']
    assert sorted(got) == [k * 200_000_000 for k in range(8)]
    gain = config()['design'].gain_nms
    for t, (dipole, saturated) in got.items():
        k = t // 200_000_000
        if k in (1, 2, 3):
            assert dipole == [0.0, 0.0, 0.0] and saturated == [False] * 3, k
            continue
        omega, field = scripted_state(t)
        expected, flags = laws.saturate(laws.rate_feedback(omega, field, gain), 2.0, 'clip')
        assert dipole == expected.tolist() and saturated == flags.tolist(), k
    assert got[800_000_000][1] == [True, True, True]          # a fast spin saturates every coil
    assert 'angular velocity is not finite' in log and 'magnetic field is zero' in log
    assert 'magnetic field is not finite' in log and 'commanding zero dipole' in log
    assert 'older than t=0.800000000 s, already answered: ignored' in log
    assert 'k_omega = 1.278052849e-03 N m s = 1 x k_omega_bar' in log


def test_bdot_laws_use_the_backward_difference_at_the_control_period(tmp_path, ros_env,
                                                                    ros_domain):
    """db/dt from the last valid control-instant sample (t = k 0.4 s), not from the tick between
    (0.2 s): a coil limit high enough that nothing saturates, so the two differ (checked)."""
    from gnc_core.detumble import laws
    big = {'control_period_s': 0.4, 'max_dipole_am2': 1.0e4}
    nodes = {'ctrl_bdot': (dict(big, law='bdot'), '/test/bdot'),
             'ctrl_modified': (dict(big, law='bdot_modified'), '/test/modified')}
    commands, logs = run_scripted_plant(tmp_path, ros_env, ros_domain.domain_id, nodes, 2.4)
    for name, (params, _) in nodes.items():
        got = commands[name]
        d = config(**params)['design']

        def law(field, rate):
            raw = (laws.bdot(rate, d.bdot_gain) if d.law == 'bdot'
                   else laws.modified_bdot(field, rate, d.gain_nms))
            return laws.saturate(raw, 1.0e4, 'clip')

        assert sorted(got) == [k * 400_000_000 for k in range(7)], name   # control instants only
        assert got[0] == ([0.0, 0.0, 0.0], [False] * 3)      # no previous sample yet
        assert got[400_000_000] == ([0.0, 0.0, 0.0], [False] * 3)   # a zero-field state
        last = (0.0, scripted_state(0)[1])                   # the last valid control-instant sample
        differs = 0
        for k in range(4, 13, 2):                            # control instants after the bad states
            t = k * 200_000_000
            omega, field = scripted_state(t)
            rate = (np.array(field) - last[1]) / (k * 0.2 - last[0])
            expected, flags = law(field, rate)
            assert np.allclose(got[t][0], expected, rtol=1e-14, atol=0), (name, t)
            assert got[t][1] == flags.tolist() == [False] * 3
            tick_before = np.array(scripted_state(t - 200_000_000)[1])   # the tick in between
            if k > 4:                                        # (at k = 4 it is a bad state)
                tick_rate = (np.array(field) - tick_before) / 0.2
                differs += not np.allclose(got[t][0], law(field, tick_rate)[0], rtol=1e-6, atol=0)
            last = (k * 0.2, field)
        assert differs >= 4, name        # the tick difference would have given other commands
        assert 'K = ' in logs['ctrl_bdot'] and 'law bdot_modified' in logs['ctrl_modified']


def test_sensor_inputs_use_the_measurements_of_the_same_stamp(tmp_path, ros_env, ros_domain):
    """inputs: sensors: the rate law from /attitude/gyro + /attitude/magnetometer (whatever order
    they arrive in), not from /attitude/state; bad measurements give zero dipole."""
    from gnc_core.detumble import laws
    params = {'law': 'rate_feedback', 'inputs': 'sensors'}
    commands, logs = run_scripted_plant(tmp_path, ros_env, ros_domain.domain_id,
                                        {'ctrl_sensors': (params, '/attitude/dipole_command')}, 1.4)
    got = commands['ctrl_sensors']
    assert sorted(got) == [k * 200_000_000 for k in range(8)]
    gain = config()['design'].gain_nms
    for t, (dipole, _) in got.items():
        k = t // 200_000_000
        if k in (1, 2, 3):
            assert dipole == [0.0, 0.0, 0.0], k
            continue
        omega, field = scripted_measurement(t)
        expected = laws.saturate(laws.rate_feedback(omega, field, gain), 2.0, 'clip')[0]
        truth = laws.saturate(laws.rate_feedback(*scripted_state(t), gain), 2.0, 'clip')[0]
        assert dipole == expected.tolist(), k
        assert k == 4 or not np.allclose(dipole, truth, rtol=1e-6, atol=0), k   # (k = 4 saturates)
    assert 'inputs sensors' in logs['ctrl_sensors']
    assert 'angular velocity is not finite' in logs['ctrl_sensors']


# -- the graph against the core library ----------------------------------------------------------

def test_graph_gives_the_core_librarys_omega_history_to_round_off(tmp_path, ros_env):
    from gnc_core.detumble import paper_cases, simulate
    end_s = 300.0
    out = run_detumble_b(tmp_path, ros_env, end_s)
    results = json.loads((out / 'results.json').read_text())
    figures = results['figures']
    t, rows = recorded(out, '/attitude/state')
    assert len(rows) == 1501
    omega = columns(rows, 'angular_velocity_body_radps')
    core = simulate.simulate(**dict(paper_cases.case_b(end_s / paper_cases.PERIOD),
                                    control_period=0.2, record_interval=0.2))
    assert np.allclose(core.history['t'], t, rtol=0, atol=1e-9)
    difference = np.abs(np.linalg.norm(omega, axis=1) - np.linalg.norm(core.history['omega'][0],
                                                                      axis=1))
    assert difference.max() < 1e-13, difference.max()
    assert np.abs(omega - core.history['omega'][0]).max() < 1e-10
    # the figures and the recorded parameters
    assert figures['initial_angular_momentum_kgm2ps'] == pytest.approx(0.36995, abs=1e-5)
    assert figures['peak_dipole_sum_Am2'] == 6.0
    assert figures['t95_orbits'] is None and figures['tF_orbits'] is None    # 300 s is too short
    assert figures['final_rate_radps'] == pytest.approx(float(np.linalg.norm(omega[-1])), rel=1e-15)
    p = figures['parameters']
    assert p['law'] == 'rate_feedback' and p['plant_saturation'] == p['controller_saturation'] == 'clip'
    assert p['gain_Nms'] == pytest.approx(float(core.gain[0]), rel=1e-15)
    assert p['plant_control_period_s'] == p['controller_control_period_s'] == 0.2
    assert p['controller_orbit_matches_plant'] is True
    for key in ('plant_beta_m_rad', 'plant_raan_rad', 'plant_arg_lat0_rad', 'xi_m_for_gain_rad',
                'plant_saturation', 'controller_saturation'):
        assert key in p
    assert (out / 'detumbling.png').stat().st_size > 10_000
    assert len((out / 'omega_norm.csv').read_text().splitlines()) == 1502


@pytest.mark.parametrize('law, core_law', [('bdot', 'bdot'), ('bdot_modified', 'modified_bdot')])
def test_graph_bdot_laws_give_the_core_sampled_bdot_to_round_off(tmp_path, ros_env, law, core_law):
    """0.05 orbit of case B with each B-dot law: the graph's |omega|(t) equals
    simulate(field_rate='sampled') (the same SampledLaw, same 0.2 s hold) to round-off, and differs
    from the exact-derivative B-dot by far more (so the test can tell them apart)."""
    from gnc_core.detumble import paper_cases, simulate
    end_s = 292.8                                        # 0.05 orbit (292.75 s), 1464 periods
    out = run_detumble_b(tmp_path, ros_env, end_s, controller={'law': law})
    t, rows = recorded(out, '/attitude/state')
    rate = np.linalg.norm(columns(rows, 'angular_velocity_body_radps'), axis=1)
    runs = {kind: simulate.simulate(**dict(paper_cases.case_b(end_s / paper_cases.PERIOD),
                                           law=core_law, control_period=0.2, record_interval=0.2,
                                           field_rate=kind)) for kind in ('sampled', 'exact')}
    assert len(rows) == 1465 and np.allclose(runs['sampled'].history['t'], t, rtol=0, atol=1e-9)
    core = {k: np.linalg.norm(r.history['omega'][0], axis=1) for k, r in runs.items()}
    # round-off: ~1e-16 per step of a quantity ~1 rad/s, over ~1e4 RK4 steps
    assert np.abs(rate - core['sampled']).max() < 1e-12, np.abs(rate - core['sampled']).max()
    assert np.abs(rate - core['exact']).max() > 1e-6
    p = json.loads((out / 'results.json').read_text())['figures']['parameters']
    assert p['law'] == law and 'control-instant' in p['field_rate_for_bdot']


# -- figures (no ROS) ----------------------------------------------------------------------------

def test_figures_on_a_synthetic_record(tmp_path):
    """|omega| = e^(-t/tau): t95 = tau ln 20, tF = tau ln 1e4; constant dipole: E = 2.5 A m^2 tF."""
    from detumble_ctrl import figures
    tau, period = 100.0, 1000.0
    nodes = {'sim_clock': {'package': 'gnc_sim', 'executable': 'sim_clock'},
             'plant': {'package': 'attitude_plant', 'executable': 'attitude_plant'},
             'ctrl': {'package': 'detumble_ctrl', 'executable': 'detumble_ctrl'}}
    (tmp_path / 'scenario.yaml').write_text(yaml.safe_dump({'scenario': {'nodes': nodes}}))
    (tmp_path / 'params').mkdir()
    for name in ('plant', 'ctrl'):
        (tmp_path / 'params' / f'{name}.yaml').write_text(yaml.safe_dump(
            {name: {'ros__parameters': dict(CASE_B, orbit_period_s=period)}}))
    states, commands = [], []
    for k in range(0, 2001):
        t_ns = k * 500_000_000
        sec, nsec = divmod(t_ns, NS)
        head = {'header.stamp.sec': str(sec), 'header.stamp.nanosec': str(nsec)}
        w = math.exp(-t_ns / NS / tau)
        states.append(dict(head, **{'angular_velocity_body_radps.x': repr(w),
                                    'angular_velocity_body_radps.y': '0.0',
                                    'angular_velocity_body_radps.z': '0.0',
                                    'magnetic_field_body_t.x': '0.0',
                                    'magnetic_field_body_t.y': '2e-05',
                                    'magnetic_field_body_t.z': '0.0'}))
        commands.append(dict(head, **{'dipole_body_am2.x': '1.0', 'dipole_body_am2.y': '-1.0',
                                      'dipole_body_am2.z': '0.5'}))
    out = figures.compute(tmp_path, {figures.STATE_TOPIC: states, figures.COMMAND_TOPIC: commands})
    t95, t_f = tau * math.log(20.0), tau * math.log(1e4)
    assert out['t95_orbits'] == pytest.approx(t95 / period, abs=2e-6)   # linear interpolation
    assert out['tF_orbits'] == pytest.approx(t_f / period, abs=2e-6)
    assert out['energy_Am2s'] == pytest.approx(2.5 * out['tF_orbits'] * period, rel=1e-12)
    assert out['energy_total_Am2s'] == pytest.approx(2.5 * 1000.0, rel=1e-12)
    assert out['peak_dipole_sum_Am2'] == 2.5
    assert out['final_rate_field_angle_deg'] == pytest.approx(90.0)
    assert out['parameters']['plant_period_s'] == period
    assert (tmp_path / 'detumbling.png').exists()
