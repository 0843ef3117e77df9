"""The attitude plant node (attitude_plant) and its functional core.

Core (no ROS): the sub-step rule is gnc_core.detumble.simulate's; torque-free motion conserves
energy and inertial angular momentum. Node (real processes over DDS, a real sim clock): bad
parameters exit 2 naming the parameter; a scripted controller in this process sends good, NaN,
over-saturated, stale and ahead-of-time commands at a 0.4 s control period on a 0.2 s clock, and
the plant's states must equal its core advanced with the dipoles it should have applied.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from _attitude_graph import NS, Processes, GraphTester, clock_params, stamp_ns, vec

CASE_B = {'inertia_kgm2': [0.33, 0.37, 0.35], 'initial_rate_radps': [0.604, -0.760, -0.384],
          'initial_quaternion': [-0.062, 0.925, -0.007, 0.375], 'inclination_deg': 65.0,
          'orbit_radius_m': 7021.0e3, 'orbit_period_s': 5855.0}


def plant_model(params: dict):
    from attitude_plant import core, node
    c = node.plant_config(dict(params))
    return core.AttitudePlantModel(c['inertia'], c['omega0'], c['q0'], c['orbit'],
                                   c['step_angle'], c['max_step']), c


# -- core --------------------------------------------------------------------------------------

def test_substep_rule_is_the_core_simulations():
    model, _ = plant_model(CASE_B)
    rate = float(np.linalg.norm(CASE_B['initial_rate_radps']))   # 1.0440 rad/s
    assert model.substeps(0.2) == math.ceil(0.2 * rate / 0.1) == 3
    assert model.substeps(1.0) == 11
    slow = model.state.copy()
    slow[:3] *= 1e-3
    assert model.substeps(1.0, slow) == 1 and model.substeps(20.0, slow) == 4   # max_step 5 s


def test_scalar_derivative_is_the_core_composition_to_round_off():
    """core.scalar_derivative (speed) against rigid_body.state_derivative + rotate + torque."""
    from attitude_plant import core
    from gnc_core.attitude import quaternion as quat
    rng = np.random.default_rng(4)
    inertia = core.inertia_tensor([0.33, 0.02, -0.01, 0.02, 0.37, 0.005, -0.01, 0.005, 0.35])
    inverse = np.linalg.inv(inertia)
    rows = lambda a: tuple(tuple(float(v) for v in r) for r in a)  # noqa: E731
    for _ in range(200):
        y = np.concatenate([rng.normal(0, 1, 3), quat.normalize(rng.normal(0, 1, 4))])
        m, b_orbit = rng.normal(0, 2, 3), rng.normal(0, 3e-5, 3)
        rate = rng.uniform(0, 2e-3)
        b_body = quat.rotate(y[3:7], b_orbit)
        expected = core.rb.state_derivative(y, core.rb.magnetic_torque(m, b_body), inertia,
                                            inverse, rate)
        got = core.scalar_derivative(y.tolist(), m.tolist(), b_orbit.tolist(), rows(inertia),
                                     rows(inverse), rate)
        assert np.allclose(got, expected, rtol=1e-13, atol=1e-15)


def test_torque_free_motion_conserves_energy_momentum_and_unit_quaternion():
    from gnc_core.attitude import quaternion as quat
    from gnc_core.attitude import rigid_body as rb
    model, c = plant_model(dict(CASE_B, neglect_field_rotation=True))   # inertial orbit frame
    inertia = c['inertia']
    h0 = inertia @ model.omega
    energy0 = rb.kinetic_energy(model.omega, inertia)
    model.start(0)
    for k in range(1, 601):
        model.advance(k * NS // 5, np.zeros(3))      # 120 s at 0.2 s ticks, 3 sub-steps each
    h_inertial = quat.to_dcm(model.quaternion).T @ (inertia @ model.omega)
    q0 = np.asarray(CASE_B['initial_quaternion']) / np.linalg.norm(CASE_B['initial_quaternion'])
    h_inertial0 = quat.to_dcm(q0).T @ h0
    # measured: 2e-11 in energy, 5e-9 in |h| (0.1 rad per RK4 step, 1.04 rad/s, 120 s)
    assert abs(rb.kinetic_energy(model.omega, inertia) / energy0 - 1.0) < 1e-9
    assert np.max(np.abs(h_inertial - h_inertial0)) < 2e-8 * np.linalg.norm(h0)
    assert abs(np.linalg.norm(model.quaternion) - 1.0) < 1e-15


def test_plant_core_agrees_with_gnc_core_attitude_plant():
    """The node's core (scalar derivative, integer-ns time) against gnc_core.attitude.plant (the
    core library's own ZOH plant, numpy composition) on case B, 0.2 s holds for 120 s."""
    plant_module = pytest.importorskip('gnc_core.attitude.plant')
    from gnc_core.attitude import field as geomag
    model, c = plant_model(CASE_B)
    o = c['orbit']
    reference = plant_module.AttitudePlant(
        c['omega0'], c['q0'], np.diag(c['inertia']), radius=o.radius_m, period=o.period_s,
        inclination=o.inclination_rad, raan=o.raan_rad, beta_m=o.beta_m_rad,
        arg_lat0=o.arg_lat0_rad, dipole_model=geomag.PAPER_DIPOLE)
    rng = np.random.default_rng(7)
    model.start(0)
    for k in range(1, 601):
        dipole = rng.uniform(-2.0, 2.0, 3)
        model.advance(k * 200_000_000, dipole)
        reference.advance(0.2, dipole[None, :])
    assert np.max(np.abs(model.state - reference.state[0])) < 1e-12


def test_core_rejects_bad_inertia():
    from attitude_plant import core
    for bad in ([0.33, -0.37, 0.35], [0.33, 0.01, 0, 0, 0.37, 0, 0, 0, 0.35], [1.0, 1.0]):
        with pytest.raises(ValueError):
            core.inertia_tensor(bad)
    assert np.allclose(core.inertia_tensor([1, 0.1, 0, 0.1, 2, 0, 0, 0, 2.5]),
                       [[1, 0.1, 0], [0.1, 2, 0], [0, 0, 2.5]])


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
]


def test_bad_parameters_exit_2_naming_the_parameter(tmp_path, ros_env):
    with Processes(tmp_path, ros_env) as procs:
        started = [(name, text, procs.start(f'attitude_plant_{i}', 'attitude_plant', None, params))
                   for i, (name, params, text) in enumerate(BAD_PARAMETERS)]
        for i, (name, text, proc) in enumerate(started):
            assert proc.wait(timeout=30) == 2, procs.log(f'attitude_plant_{i}')
            log = procs.log(f'attitude_plant_{i}')
            assert f"parameter '{name}'" in log and text in log, log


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
    params = dict(CASE_B, control_period_s=0.4)
    try:
        with Processes(tmp_path, ros_env) as procs:
            plant = procs.start('attitude_plant', 'attitude_plant', None, params)
            clock = procs.start('sim_clock', 'gnc_sim', 'sim_clock',
                                clock_params(2.4, ['attitude_plant', 'tester']))
            tester.spin_until(lambda: clock.poll() is not None, 40.0, 'the clock to finish')
            assert clock.returncode == 0, procs.log('sim_clock') + procs.log('attitude_plant')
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

def test_orbit_from_an_orbit_state_matches_the_parameter_orbit(tmp_path, ros_env, ros_domain):
    """A scripted orbit plant (circular orbit, ECI) and controller in this process; the plant in
    orbit_state mode must give the states of the parameter (Eq. (5)) plant to ~round-off (Eq. (5)
    and the ECI dipole agree to round-off; the Hermite arc errs by ~3e-11 m per 0.2 s)."""
    from geometry_msgs.msg import Vector3
    from gnc_core.attitude import field as geomag
    from gnc_msgs.msg import AttitudeState, DipoleCommand, OrbitState

    from gnc_sim import lockstep
    params = dict(CASE_B, orbit_source='orbit_state', raan_deg=20.0, beta_m_deg=50.0,
                  arg_lat0_deg=30.0)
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
        cmd.dipole_body_am2 = Vector3(x=dipole[0], y=dipole[1], z=dipole[2])
        cmd_pub.publish(cmd)
        if tester.participant.pending_ns == t:
            tester.participant.ack(t)

    tester.node.create_subscription(AttitudeState, '/attitude/state', on_state, lockstep.DATA_QOS)
    try:
        with Processes(tmp_path, ros_env) as procs:
            procs.start('attitude_plant', 'attitude_plant', None, params)
            clock = procs.start('sim_clock', 'gnc_sim', 'sim_clock',
                                clock_params(4.0, ['attitude_plant', 'tester']))
            tester.spin_until(lambda: clock.poll() is not None, 40.0, 'the clock to finish')
            assert clock.returncode == 0, procs.log('sim_clock') + procs.log('attitude_plant')
            log = procs.log('attitude_plant')
    finally:
        tester.close()
    assert sorted(states) == [k * 200_000_000 for k in range(21)]
    assert "spacecraft 'target' (expected 'servicer')" in log
    assert 'a non-finite position or velocity' in log
    reference, _ = plant_model(dict(params, orbit_source='parameters'))
    reference.start(0)
    assert np.allclose(states[0][2], reference.field_body(0.0), rtol=0, atol=1e-17)
    for k in range(1, 21):
        reference.advance(k * 200_000_000, dipole)
        omega, q, b = states[k * 200_000_000]
        assert np.allclose(omega, reference.omega, rtol=0, atol=1e-13), k
        assert np.allclose(q, reference.quaternion, rtol=0, atol=1e-12), k
        assert np.allclose(b, reference.field_body(k * 0.2), rtol=0, atol=1e-17), k
