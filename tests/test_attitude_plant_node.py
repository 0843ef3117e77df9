"""The attitude plant node (attitude_plant); its physics (gnc_core.attitude.plant.SpacecraftPlant)
is tested without ROS in tests/test_attitude_plant.py.

Node (real processes over DDS, a real sim clock): bad parameters exit 2 naming the parameter; a
scripted controller in this process sends good, NaN, over-saturated, stale and ahead-of-time
commands at a 0.4 s control period on a 0.2 s clock, and the plant's states must equal its core
advanced with the dipoles it should have applied.
"""

from __future__ import annotations

import numpy as np
import pytest

from _attitude_graph import (NS, GraphTester, Processes, assert_bad_parameters_exit_2, clock_params,
                            stamp_ns, vec)
from test_attitude_plant import ORBIT_STATE_TOLERANCES

CASE_B = {'inertia_kgm2': [0.33, 0.37, 0.35], 'initial_rate_radps': [0.604, -0.760, -0.384],
          'initial_quaternion': [-0.062, 0.925, -0.007, 0.375], 'inclination_deg': 65.0,
          'orbit_radius_m': 7021.0e3, 'orbit_period_s': 5855.0}


def plant_model(params: dict):
    """The plant core the node builds from these parameters (gnc_core's SpacecraftPlant)."""
    from attitude_plant import node
    from gnc_core.attitude.plant import SpacecraftPlant
    c = node.plant_config(dict(params))
    return SpacecraftPlant(c['inertia'], c['omega0'], c['q0'], c['orbit'], c['step_angle'],
                           c['max_step']), c


# -- node: start-up ----------------------------------------------------------------------------

BAD_PARAMETERS = [
    ('inertia_kgm2', {'inertia_kgm2': [0.33, -0.37, 0.35]}, 'positive definite'),
    ('inertia_kgm2', {'inertia_kgm2': [0.33, 0.01, 0.0, 0.0, 0.37, 0.0, 0.0, 0.0, 0.35]},
     'symmetric'),
    ('initial_rate_radps[0]', {'initial_rate_radps': [float('nan'), 0.0, 0.0]}, 'finite'),
    ('initial_quaternion', {'initial_quaternion': [0.0, 0.0, 0.0, 0.0]}, 'zero'),
    ('dipole_moment_tm3', {'dipole_moment_tm3': 0.0}, '> 0'),
    ('control_period_s', {'control_period_s': -0.2}, '>= 0'),
    ('saturation', {'saturation': 'soft'}, 'clip'),
    ('orbit_source', {'orbit_source': 'gps'}, 'orbit_state'),
    ('neglect_field_rotation', {'neglect_field_rotation': True, 'orbit_source': 'orbit_state'},
     'orbit_source = parameters'),
    ('field_model', {'field_model': 'wmm'}, 'dipole, igrf'),
    ('field_epoch_utc', {'field_model': 'igrf', 'field_epoch_utc': '2031-06-01T00:00:00'},
     'outside the IGRF validity 1900-01-01 to 2030-01-01'),
    ('field_epoch_utc', {'field_model': 'igrf', 'field_epoch_utc': 'yesterday'}, 'ISO 8601'),
    ('field_model', {'field_model': 'igrf', 'neglect_field_rotation': True},
     'neglect_field_rotation = false'),
    ('orbit_state_period_s', {'orbit_state_period_s': 1.0}, 'needs orbit_source = orbit_state'),
    ('orbit_state_period_s', {'orbit_source': 'orbit_state', 'orbit_state_period_s': -1.0},
     'must be >= 0'),
    ('orbit_state_period_s', {'orbit_source': 'orbit_state', 'orbit_state_period_s': 1.0,
                              'lockstep_period_s': 0.4},
     "must be a whole multiple of this plant's lockstep_period_s (0.400000000 s)"),
    ('orbit_constants', {'orbit_constants': 'mars'}, 'standard'),
]

# sensors and duty cycling (attitude_plant.instruments): a second batch of processes
SENSOR_BAD_PARAMETERS = [
    ('magnetometer_sigma_t', {'magnetometer_sigma_t': -1.0e-7}, '>= 0'),
    ('gyro_sigma_radps', {'gyro_sigma_radps': -1.0e-4}, '>= 0'),
    ('magnetometer_bias_t[1]', {'magnetometer_bias_t': [0.0, float('nan'), 0.0]}, 'finite'),
    ('gyro_bias_radps[2]', {'gyro_bias_radps': [0.0, 0.0, float('nan')]}, 'finite'),
    ('magnetometer_coupling_t_per_am2[4]',
     {'magnetometer_coupling_t_per_am2': [0.0] * 4 + [float('inf')] + [0.0] * 4}, 'finite'),
    ('magnetometer_coupling_t_per_am2', {'magnetometer_coupling_t_per_am2': [0.0] * 3}, '9'),
    ('duty_off_s', {'duty_off_s': 0.2, 'control_period_s': 0.2}, 'shorter than control_period_s'),
    ('duty_off_s', {'duty_off_s': 0.02, 'control_period_s': 0.0}, 'shorter than control_period_s'),
    ('duty_off_s', {'duty_off_s': -0.02, 'control_period_s': 0.2}, '>= 0'),
    ('duty_off_s', {'duty_off_s': 0.02, 'control_period_s': 0.2, 'orbit_source': 'orbit_state'},
     'orbit_source = parameters'),
    ('seed', {'seed': -3}, 'integer >= 0'),
]


@pytest.mark.parametrize('cases', [BAD_PARAMETERS, SENSOR_BAD_PARAMETERS], ids=['plant', 'sensors'])
def test_bad_parameters_exit_2_naming_the_parameter(tmp_path, ros_env, cases):
    with Processes(tmp_path, ros_env) as procs:
        assert_bad_parameters_exit_2(procs, 'attitude_plant', cases)


def run_plant_under_tester(procs: Processes, tester: GraphTester, params: dict, end_s: float):
    """Start the attitude plant, then (once it and the tester are up as participants) a lockstep
    clock of both to ``end_s``; spin the tester until the clock has finished cleanly. Returns the
    plant's process (still running)."""
    plant = procs.start('attitude_plant', 'attitude_plant', None, params)
    tester.wait_for_participants(procs)
    clock = procs.start('sim_clock', 'gnc_sim', 'sim_clock', clock_params(end_s, ['attitude_plant', 'tester']))
    tester.spin_until(lambda: clock.poll() is not None, 120.0, 'the clock to finish')
    assert clock.returncode == 0, procs.log('sim_clock') + procs.log('attitude_plant')
    return plant


# -- node: a scripted controller ---------------------------------------------------------------

PERIOD_NS = 400_000_000          # control period; the clock steps 0.2 s
NAN = float('nan')
SCRIPT = {                       # state stamp [ns] -> commands sent, in order: (stamp [ns], dipole)
    0: [(0, [0.1, -0.2, 0.3])],
    400_000_000: [(400_000_000, [NAN, 0.0, 0.0])],                    # NaN: zero dipole
    800_000_000: [(800_000_000, [5.0, -0.5, 0.1])],                   # over the 2 A m^2 limit
    1_200_000_000: [(400_000_000, [1.0, 1.0, 1.0]),                   # stale
                    (1_200_000_000, [-0.3, 0.2, 0.1])],
    1_600_000_000: [(1_800_000_000, [1.0, 1.0, 1.0]),                 # ahead of the state
                    (1_600_000_000, [0.2, 0.2, -0.2])],
    2_000_000_000: [(2_000_000_000, [0.0, 0.0, 0.5])],
    2_400_000_000: [(2_400_000_000, [0.0, 0.0, 0.0])],
}
APPLIED = {0: ([0.1, -0.2, 0.3], [False] * 3), 400_000_000: ([0.0, 0.0, 0.0], [False] * 3),
           800_000_000: ([2.0, -0.5, 0.1], [True, False, False]),
           1_200_000_000: ([-0.3, 0.2, 0.1], [False] * 3),
           1_600_000_000: ([0.2, 0.2, -0.2], [False] * 3),
           2_000_000_000: ([0.0, 0.0, 0.5], [False] * 3),
           2_400_000_000: ([0.0, 0.0, 0.0], [False] * 3)}


def test_scripted_commands_zero_order_hold_and_bad_commands(tmp_path, ros_env, ros_domain):
    from geometry_msgs.msg import Vector3
    from gnc_msgs.msg import AttitudeState, DipoleCommand
    from sensor_msgs.msg import MagneticField

    from gnc_sim import lockstep
    states, fields, applied = {}, {}, {}

    def on_tick(t_ns):
        return t_ns in states

    tester = GraphTester(ros_domain.domain_id, on_tick)
    pub = tester.node.create_publisher(DipoleCommand, '/attitude/dipole_command', lockstep.DATA_QOS)

    def on_state(msg):
        t = stamp_ns(msg)
        q = msg.q_orbit_to_body
        states[t] = (vec(msg.angular_velocity_body_radps), [q.x, q.y, q.z, q.w],
                     vec(msg.magnetic_field_body_t))
        for stamp, dipole in SCRIPT.get(t, []) if t % PERIOD_NS == 0 else []:
            cmd = DipoleCommand()
            lockstep.time_msg(stamp, cmd.header.stamp)
            cmd.header.frame_id = 'body'
            cmd.dipole_body_am2 = Vector3(x=dipole[0], y=dipole[1], z=dipole[2])
            pub.publish(cmd)
        if tester.participant.pending_ns == t:
            tester.participant.ack(t)

    tester.node.create_subscription(AttitudeState, '/attitude/state', on_state, lockstep.DATA_QOS)
    tester.node.create_subscription(
        MagneticField, '/attitude/magnetic_field',
        lambda m: fields.__setitem__(stamp_ns(m), vec(m.magnetic_field)), lockstep.DATA_QOS)
    tester.node.create_subscription(
        DipoleCommand, '/attitude/applied_dipole',
        lambda m: applied.__setitem__(stamp_ns(m), (vec(m.dipole_body_am2), list(m.saturated))),
        lockstep.DATA_QOS)
    params = dict(CASE_B, control_period_s=0.4, command_sender='tester')   # this test commands the plant
    try:
        with Processes(tmp_path, ros_env) as procs:
            plant = run_plant_under_tester(procs, tester, params, end_s=2.4)
            tester.spin_for(0.3)
            assert plant.poll() is None, procs.log('attitude_plant')   # still running
            log = procs.log('attitude_plant')
    finally:
        tester.close()
    assert sorted(states) == [k * 200_000_000 for k in range(13)]
    assert fields == {t: s[2] for t, s in states.items()}
    assert applied == APPLIED
    assert 'is not finite' in log and 'zero dipole applied' in log
    assert 'exceeds the coil limit 2.0 A m^2 on axes' in log and "['x']" in log
    assert 'stale command stamped t=0.400000000 s' in log
    assert 'answers no published state' in log
    # the same plant core, advanced with the dipoles that should have been applied (ZOH)
    model, _ = plant_model(params)
    model.start(0)
    held = np.zeros(3)
    for k in range(1, 13):
        t_prev = (k - 1) * 200_000_000
        if t_prev in APPLIED:
            held = np.array(APPLIED[t_prev][0])
        model.advance(k * 200_000_000, held)
        omega, q, b = states[k * 200_000_000]
        assert np.allclose(omega, model.omega, rtol=0, atol=1e-15)
        assert np.allclose(q, model.quaternion, rtol=0, atol=1e-15)
        assert np.allclose(b, model.field_body(k * 0.2), rtol=0, atol=1e-20)
    assert np.all(np.isfinite(model.state))


# -- node: the orbit from an orbit plant's OrbitState ---------------------------------------------

@pytest.mark.parametrize('field_model', ['dipole', 'igrf'])
def test_orbit_from_an_orbit_state_matches_the_parameter_orbit(tmp_path, ros_env, ros_domain,
                                                               field_model):
    """A scripted orbit plant (circular orbit, ECI) and controller in this process; the plant in
    orbit_state mode must give the states of the parameter (Eq. (5)) plant to ~round-off (Eq. (5)
    and the ECI dipole agree to round-off; the Hermite arc errs by ~3e-11 m per 0.2 s); with the
    IGRF, those of the parameter plant's orbit table (tolerances of tests/test_attitude_plant.py)."""
    from geometry_msgs.msg import Vector3
    from gnc_core.attitude import field as geomag
    from gnc_msgs.msg import AttitudeState, DipoleCommand, OrbitState

    from gnc_sim import lockstep
    params = dict(CASE_B, orbit_source='orbit_state', raan_deg=20.0, beta_m_deg=50.0,
                  arg_lat0_deg=30.0, field_model=field_model)
    tol_omega, tol_q, tol_b = ORBIT_STATE_TOLERANCES[field_model]
    _, c = plant_model(params)
    o = c['orbit']
    dipole = [0.5, -0.3, 0.2]
    states = {}

    def orbit_msg(t_ns, spacecraft='servicer', bad=False):
        r, v = geomag.circular_orbit_eci(t_ns / NS, o.radius_m, o.orbit_rate, o.inclination_rad,
                                         o.raan_rad, o.arg_lat0_rad)
        msg = OrbitState(spacecraft=spacecraft)
        lockstep.time_msg(t_ns, msg.header.stamp)
        msg.header.frame_id = 'eci'
        msg.position_eci_m = Vector3(x=float('nan') if bad else r[0], y=r[1], z=r[2])
        msg.velocity_eci_mps = Vector3(x=v[0], y=v[1], z=v[2])
        return msg

    def on_tick(t_ns):
        if t_ns == 400_000_000:
            orbit_pub.publish(orbit_msg(t_ns, spacecraft='target'))      # rejected
        if t_ns == 800_000_000:
            orbit_pub.publish(orbit_msg(t_ns, bad=True))                 # rejected
        orbit_pub.publish(orbit_msg(t_ns))
        return t_ns in states

    tester = GraphTester(ros_domain.domain_id, on_tick)
    orbit_pub = tester.node.create_publisher(OrbitState, '/servicer/orbit_state', lockstep.DATA_QOS)
    cmd_pub = tester.node.create_publisher(DipoleCommand, '/attitude/dipole_command',
                                           lockstep.DATA_QOS)

    def on_state(msg):
        t = stamp_ns(msg)
        q = msg.q_orbit_to_body
        states[t] = (vec(msg.angular_velocity_body_radps), [q.x, q.y, q.z, q.w],
                     vec(msg.magnetic_field_body_t))
        cmd = DipoleCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = 'body'
        cmd.dipole_body_am2 = Vector3(x=dipole[0], y=dipole[1], z=dipole[2])
        cmd_pub.publish(cmd)
        if tester.participant.pending_ns == t:
            tester.participant.ack(t)

    tester.node.create_subscription(AttitudeState, '/attitude/state', on_state, lockstep.DATA_QOS)
    try:
        with Processes(tmp_path, ros_env) as procs:
            run_plant_under_tester(procs, tester, dict(params, command_sender='tester'), end_s=4.0)
            log = procs.log('attitude_plant')
    finally:
        tester.close()
    assert sorted(states) == [k * 200_000_000 for k in range(21)]
    assert "spacecraft 'target' (expected 'servicer')" in log
    assert 'a non-finite position or velocity' in log
    reference, _ = plant_model(dict(params, orbit_source='parameters'))
    reference.start(0)
    assert np.allclose(states[0][2], reference.field_body(0.0), rtol=0, atol=tol_b)
    for k in range(1, 21):
        reference.advance(k * 200_000_000, dipole)
        omega, q, b = states[k * 200_000_000]
        assert np.allclose(omega, reference.omega, rtol=0, atol=tol_omega), k
        assert np.allclose(q, reference.quaternion, rtol=0, atol=tol_q), k
        assert np.allclose(b, reference.field_body(k * 0.2), rtol=0, atol=tol_b), k


def test_sensor_topics_are_sent_on_demand_and_a_late_subscriber_gets_every_sample(tmp_path, ros_env,
                                                                                 ros_domain):
    """The plant sends /attitude/magnetic_field only once something subscribes
    (gnc_sim.on_demand), then the samples kept before that (up to DATA_QOS depth) and every later
    one: a subscriber created at t = 2 s of a 4 s run receives each stamp 0..4 s exactly once, in
    order, each equal to the field of the /attitude/state of the same stamp (ideal sensors). A
    plant that merely skipped unread publishes would lose the first 2 s."""
    from geometry_msgs.msg import Vector3
    from gnc_msgs.msg import AttitudeState, DipoleCommand
    from sensor_msgs.msg import MagneticField

    from gnc_sim import lockstep
    states, fields = {}, []

    def on_tick(t_ns):
        if t_ns == 2 * NS and not late:
            late.append(tester.node.create_subscription(
                MagneticField, '/attitude/magnetic_field',
                lambda msg: fields.append((stamp_ns(msg), vec(msg.magnetic_field))), lockstep.DATA_QOS))
        return t_ns in states

    late = []
    tester = GraphTester(ros_domain.domain_id, on_tick)
    cmd_pub = tester.node.create_publisher(DipoleCommand, '/attitude/dipole_command',
                                           lockstep.DATA_QOS)

    def on_state(msg):
        t = stamp_ns(msg)
        states[t] = vec(msg.magnetic_field_body_t)
        cmd = DipoleCommand()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = 'body'
        cmd.dipole_body_am2 = Vector3(x=0.5, y=-0.3, z=0.2)
        cmd_pub.publish(cmd)
        if tester.participant.pending_ns == t:
            tester.participant.ack(t)

    tester.node.create_subscription(AttitudeState, '/attitude/state', on_state, lockstep.DATA_QOS)
    try:
        with Processes(tmp_path, ros_env) as procs:
            run_plant_under_tester(procs, tester, dict(CASE_B, command_sender='tester'), end_s=4.0)
            tester.spin_until(lambda: len(fields) >= 21, 10.0, 'the last field sample')
    finally:
        tester.close()
    expected = [k * 200_000_000 for k in range(21)]
    assert sorted(states) == expected
    assert [t for t, _ in fields] == expected
    for t, b in fields:
        assert b == states[t], t
