"""Batch closed-loop detumbling: the fused kernel against the validated modules, the closed loop
against DOP853, zero-order hold, and the paper's qualitative results (Sec. IV.A, Table 1).

Tests that need many orbits at ~1 rad/s (the step-halving run here; cases A and A* in
test_detumble_case_a.py, a file of their own so that they run beside this one) take minutes on
this machine. They are part of the suite (the issue asks for each); GNC_QUICK=1 skips them in a
development loop.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from gnc_core.attitude import field
from gnc_core.attitude import quaternion as quat
from gnc_core.attitude import rigid_body as rb
from gnc_core.detumble import laws, metrics, paper_cases
from gnc_core.detumble import simulate as sim
from gnc_core.detumble.kernel import ClosedLoop

from _detumble_runs import LONG, MAX_STEP, STEP_ANGLE, run

pytestmark = pytest.mark.heavy     # the step-halving run and case B's fixture: minutes

ORBIT_RATE = 2 * np.pi / paper_cases.PERIOD


# --- the fused kernel and the closed loop --------------------------------------------------------

def module_closed_loop(law, saturation, gain, bdot_gain, geometry, frozen=False):
    """The closed-loop right-hand side composed from the separately validated public modules."""
    inertia = rb.inertia_from_principal(paper_cases.MOMENTS)
    inverse = np.linalg.inv(inertia)
    rate = 0.0 if frozen else ORBIT_RATE
    model = field.PAPER_DIPOLE if not frozen else field.DipoleModel(field.PAPER_DIPOLE.moment, field.PAPER_DIPOLE.tilt, 0.0)
    args = (paper_cases.RADIUS, rate, geometry['inclination'], geometry['beta_m'], geometry['raan'], geometry['arg_lat0'], model)

    def command(t, state):
        omega, q = state[..., :3], state[..., 3:7]
        b_body = quat.rotate(q, field.field_orbit_frame(t, *args))
        b_rate = field.field_body_rate(q, quat.relative_rate(omega, q, rate), b_body, field.field_orbit_frame_rate(t, *args))
        raw = {'rate': lambda: laws.rate_feedback(omega, b_body, gain),
               'bdot': lambda: laws.bdot(b_rate, bdot_gain),
               'modified_bdot': lambda: laws.modified_bdot(b_body, b_rate, gain)}[law]()
        return laws.saturate(raw, paper_cases.MAX_DIPOLE, saturation)[0], b_body

    def derivative(t, state, held=None):
        dipole, b_body = command(t, state)
        if held is not None:
            dipole = held
        out = rb.state_derivative(state, rb.magnetic_torque(dipole, b_body), inertia, inverse, rate)
        out[..., 7] = np.sum(np.abs(dipole), axis=-1)
        return out

    return derivative, command


def random_batch(n, seed):
    rng = np.random.default_rng(seed)
    geometry = dict(inclination=rng.uniform(0, np.pi, n), beta_m=rng.uniform(-np.pi, np.pi, n),
                    raan=rng.uniform(-np.pi, np.pi, n), arg_lat0=rng.uniform(-np.pi, np.pi, n))
    state = np.zeros((n, 8))
    state[:, :3] = rng.normal(size=(n, 3)) * rng.choice([1e-3, 1.0], size=(n, 1))
    state[:, 3:7] = quat.normalize(rng.normal(size=(n, 4)))
    return geometry, state


@pytest.mark.parametrize('law', sim.LAWS)
@pytest.mark.parametrize('saturation', laws.SATURATION_MODES)
def test_kernel_equals_the_composition_of_the_validated_modules(law, saturation):
    # Same equations, written out: agreement to round-off (1e-12 of each row's scale), for random
    # orbits, attitudes and rates from 1e-3 to 1 rad/s (saturated and unsaturated coils), at t = 1 day.
    n = 60
    geometry, state = random_batch(n, seed=41)
    gain, bdot_gain = np.full(n, 1.35e-3), np.full(n, 2.5e6)
    loop = ClosedLoop(moments=paper_cases.MOMENTS, orbit_rate=ORBIT_RATE,
                      radius_field=field.equatorial_field(paper_cases.RADIUS, field.PAPER_DIPOLE),
                      inclination=geometry['inclination'], beta0=geometry['beta_m'] - geometry['raan'],
                      arg_lat0=geometry['arg_lat0'], tilt=field.PAPER_DIPOLE.tilt,
                      earth_rate=field.PAPER_DIPOLE.earth_rate, law=law, gain=gain, bdot_gain=bdot_gain,
                      max_dipole=paper_cases.MAX_DIPOLE, saturation=saturation)
    derivative, _ = module_closed_loop(law, saturation, gain, bdot_gain, geometry)
    t = 86400.0
    fused = loop.derivative(t, state.T.copy(), None, np.zeros(n)).T
    expected = derivative(t, state)
    scale = np.max(np.abs(expected), axis=0)
    assert np.all(np.abs(fused - expected) <= 1e-12 * scale + 1e-300)


def componentwise_derivative(loop, geometry, t, y, held=None):
    """The kernel's equations one component at a time, as the kernel was written before issue 11's
    speed work (each operation a fresh (N,) array): the oracle that the buffered, stacked kernel
    does the same floating-point operations in the same order."""
    c_orbit, s_orbit = math.cos(loop.orbit_rate * t), math.sin(loop.orbit_rate * t)
    c_earth, s_earth = math.cos(loop.earth_rate * t), math.sin(loop.earth_rate * t)
    a0, beta0 = geometry['arg_lat0'], geometry['beta_m'] - geometry['raan']
    sin_i, cos_i = np.sin(geometry['inclination']), np.cos(geometry['inclination'])
    sin_g, cos_g = math.sin(field.PAPER_DIPOLE.tilt), math.cos(field.PAPER_DIPOLE.tilt)
    ci_cg, si_sg, si_cg, ci_sg = cos_i * cos_g, sin_i * sin_g, sin_i * cos_g, cos_i * sin_g
    cu, su = np.cos(a0) * c_orbit - np.sin(a0) * s_orbit, np.sin(a0) * c_orbit + np.cos(a0) * s_orbit
    cb = np.cos(beta0) * c_earth - np.sin(beta0) * s_earth
    sb = np.sin(beta0) * c_earth + np.cos(beta0) * s_earth
    c_term, s_term, b0, we, rate = si_cg - ci_sg * cb, -sin_g * sb, loop.b0, loop.earth_rate, loop.orbit_rate
    bo = (b0 * (cu * c_term + su * s_term), -b0 * (ci_cg + si_sg * cb), 2.0 * b0 * (su * c_term - cu * s_term))
    c_dot, s_dot, cos_xi_dot = ci_sg * sb * we, -sin_g * cb * we, -si_sg * sb * we
    do = (b0 * (rate * (cu * s_term - su * c_term) + cu * c_dot + su * s_dot), -b0 * cos_xi_dot,
          2.0 * b0 * (rate * (cu * c_term + su * s_term) + su * c_dot - cu * s_dot))
    w1, w2, w3 = y[0], y[1], y[2]
    q1, q2, q3, q4 = y[3], y[4], y[5], y[6]

    def rotate(v):
        scale = q4 * q4 - q1 * q1 - q2 * q2 - q3 * q3
        dot, tq4 = 2.0 * (q1 * v[0] + q2 * v[1] + q3 * v[2]), 2.0 * q4
        return (scale * v[0] + dot * q1 - tq4 * (q2 * v[2] - q3 * v[1]),
                scale * v[1] + dot * q2 - tq4 * (q3 * v[0] - q1 * v[2]),
                scale * v[2] + dot * q3 - tq4 * (q1 * v[1] - q2 * v[0]))

    r1, r2, r3 = (w1 + rate * 2.0 * (q1 * q2 + q3 * q4), w2 + rate * (q4 * q4 - q1 * q1 + q2 * q2 - q3 * q3),
                  w3 + rate * 2.0 * (q2 * q3 - q1 * q4))
    b1, b2, b3 = rotate(bo)
    norm2 = b1 * b1 + b2 * b2 + b3 * b3
    if held is not None:
        m = held
    elif loop.law == 'rate':
        k = -loop.gain / norm2
        m = (k * (b2 * w3 - b3 * w2), k * (b3 * w1 - b1 * w3), k * (b1 * w2 - b2 * w1))
    else:
        d1, d2, d3 = rotate(do)
        d1, d2, d3 = d1 - (r2 * b3 - r3 * b2), d2 - (r3 * b1 - r1 * b3), d3 - (r1 * b2 - r2 * b1)
        if loop.law == 'bdot':
            m = (-loop.bdot_gain * d1, -loop.bdot_gain * d2, -loop.bdot_gain * d3)
        else:
            radial, k = (b1 * d1 + b2 * d2 + b3 * d3) / norm2, -loop.gain / norm2
            m = (k * (d1 - b1 * radial), k * (d2 - b2 * radial), k * (d3 - b3 * radial))
    if held is None and loop.saturation == 'clip':
        m = tuple(np.minimum(np.maximum(c, -loop.max_dipole), loop.max_dipole) for c in m)
    elif held is None:
        peak = np.maximum(np.maximum(np.abs(m[0]), np.abs(m[1])), np.abs(m[2]))
        factor = np.minimum(1.0, loop.max_dipole / np.maximum(peak, 1e-300))
        m = (m[0] * factor, m[1] * factor, m[2] * factor)
    (m1, m2, m3), (j1, j2, j3) = m, (loop.j1, loop.j2, loop.j3)
    return np.array([((m2 * b3 - m3 * b2) + (j2 - j3) * w2 * w3) / j1, ((m3 * b1 - m1 * b3) + (j3 - j1) * w3 * w1) / j2,
                     ((m1 * b2 - m2 * b1) + (j1 - j2) * w1 * w2) / j3, 0.5 * (q4 * r1 - (r2 * q3 - r3 * q2)),
                     0.5 * (q4 * r2 - (r3 * q1 - r1 * q3)), 0.5 * (q4 * r3 - (r1 * q2 - r2 * q1)),
                     -0.5 * (r1 * q1 + r2 * q2 + r3 * q3), np.abs(m1) + np.abs(m2) + np.abs(m3)])


@pytest.mark.parametrize('law', sim.LAWS)
@pytest.mark.parametrize('saturation', laws.SATURATION_MODES)
def test_buffered_kernel_is_the_componentwise_formulas_bit_for_bit(law, saturation):
    # The speed-up (issue 11) reorders no operation: the same bits as the component formulas, at
    # several times (field cache hits and misses), for continuous control and a held dipole.
    n = 60
    geometry, state = random_batch(n, seed=43)
    loop = ClosedLoop(moments=paper_cases.MOMENTS, orbit_rate=ORBIT_RATE,
                      radius_field=field.equatorial_field(paper_cases.RADIUS, field.PAPER_DIPOLE),
                      inclination=geometry['inclination'], beta0=geometry['beta_m'] - geometry['raan'],
                      arg_lat0=geometry['arg_lat0'], tilt=field.PAPER_DIPOLE.tilt,
                      earth_rate=field.PAPER_DIPOLE.earth_rate, law=law, gain=np.full(n, 1.35e-3),
                      bdot_gain=np.full(n, 2.5e6), max_dipole=paper_cases.MAX_DIPOLE, saturation=saturation)
    y, out = state.T.copy(), np.empty((8, n))
    held = tuple(np.random.default_rng(5).normal(0, 2, (3, n)))
    for t in (0.0, 86400.0, 12.5, 86400.0, 0.0, 3.0e5):
        peak = np.zeros(n)
        got = loop.derivative(t, y, None, peak, out)
        expected = componentwise_derivative(loop, geometry, t, y)
        assert np.array_equal(got, expected), t
        assert np.array_equal(peak, expected[7])
        assert np.array_equal(loop.derivative(t, y, held), componentwise_derivative(loop, geometry, t, y, held))


def test_continuous_closed_loop_matches_dop853_of_the_module_composition():
    # Case B for 20 s from Table 1's state (coils saturated, per-axis clip kinks included). Truth:
    # DOP853 at rtol 1e-10 on the module composition (agrees with rtol 1e-12 to 4e-11). RK4 at
    # 0.01 rad per step: measured errors 2e-9 rad/s and 6e-9 in Q (the clip kinks cost order, not
    # accuracy, at this step); tolerance 1e-7 rad/s and 1e-7 in Q.
    duration = 20.0
    case = paper_cases.case_b(duration / paper_cases.PERIOD)
    result = run(case, step_angle=0.01)
    geometry = {k: case[k] for k in ('inclination', 'beta_m', 'raan', 'arg_lat0')}
    derivative, _ = module_closed_loop('rate', 'clip', result.gain, result.bdot_gain, geometry)
    state0 = np.concatenate([paper_cases.OMEGA0_AB, quat.normalize(paper_cases.Q0_AB), [0.0]])
    truth = solve_ivp(lambda t, y: derivative(t, y[None, :])[0], (0.0, duration), state0, method='DOP853',
                      rtol=1e-10, atol=1e-13).y[:, -1]
    assert np.max(np.abs(result.final_omega_body[0] - truth[:3])) < 1e-7
    assert np.max(np.abs(result.final_quaternion[0] - truth[3:7] / np.linalg.norm(truth[3:7]))) < 1e-7
    # Energy index: sum |m_i| has narrow V-shaped dips (~0.07 s wide at 1 rad/s) each time an
    # unsaturated coil crosses zero, which the RK4 stages sample coarsely: measured 4e-6 relative;
    # tolerance 1e-4 (E is a 3-digit engineering index).
    assert result.energy_total_Am2s[0] == pytest.approx(truth[7], rel=1e-4)


def test_zero_order_hold_holds_the_sampled_command_over_each_period():
    # Truth: per period, DOP853 with the dipole frozen at the command of the period's start state.
    # Two 5 s periods of case B; RK4 (0.05 s) error ~1e-9 per period; tolerance 1e-7.
    case = paper_cases.case_b(10.0 / paper_cases.PERIOD)
    result = run(case, control_period=5.0, step=0.05, step_angle=None, record_interval=5.0)
    geometry = {k: case[k] for k in ('inclination', 'beta_m', 'raan', 'arg_lat0')}
    derivative, command = module_closed_loop('rate', 'clip', result.gain, result.bdot_gain, geometry)
    state = np.concatenate([paper_cases.OMEGA0_AB, quat.normalize(paper_cases.Q0_AB), [0.0]])
    for start in (0.0, 5.0):
        held, _ = command(start, state[None, :])
        state = solve_ivp(lambda t, y: derivative(t, y[None, :], held)[0], (start, start + 5.0), state,
                          method='DOP853', rtol=1e-12, atol=1e-14).y[:, -1]
    assert np.max(np.abs(result.final_omega_body[0] - state[:3])) < 1e-7
    # The recorded commands are the held ones: the metrics' zoh energy equals the integrated one.
    history = result.history
    energy = metrics.energy_index(history['t'], history['dipole'][0], hold='zoh')
    assert energy == pytest.approx(result.energy_total_Am2s[0], rel=1e-12)


def test_batch_equals_one_by_one():
    # Members only interact through the shared (fixed) step: a batch [B, C] must give each
    # member's single run to round-off.
    b, c = paper_cases.case_b(100.0 / paper_cases.PERIOD), paper_cases.case_c(100.0 / paper_cases.PERIOD)
    batch = dict(b, omega0=np.concatenate([b['omega0'], c['omega0']]), q0=np.concatenate([b['q0'], c['q0']]),
                 beta_m=np.array([b['beta_m'], c['beta_m']]), arg_lat0=np.array([b['arg_lat0'], c['arg_lat0']]))
    together = run(batch, step=0.1, step_angle=None)
    for index, single in enumerate((b, c)):
        alone = run(single, step=0.1, step_angle=None)
        assert np.allclose(together.final_omega_body[index], alone.final_omega_body[0], rtol=0, atol=1e-15)
        assert together.gain[index] == alone.gain[0]


# --- the paper's examples ----------------------------------------------------------------------------

@pytest.fixture(scope='module')
def case_b_result():
    return run(paper_cases.case_b(2.0), stop_when_at_rest=True)


def test_case_b_is_stopped_in_a_little_under_one_and_a_half_orbits(case_b_result):
    # Paper: "stopped in little more than one orbit"; errata (independent simulation and Basilisk):
    # "a little under 1.5 orbits". Ours with the documented geometry (beta_m = raan = u0 = 0): 1.484.
    result = case_b_result
    assert 1.0 < result.tF_orbits[0] < 1.5
    assert 0.5 < result.t95_orbits[0] < result.tF_orbits[0]
    # Per-axis clipping: all three coils saturated at the start, peak sum |m_i| = 3 m_max = 6.0.
    assert result.peak_dipole_sum_Am2[0] == pytest.approx(6.0, abs=1e-12)
    # E cannot exceed 6 A m^2 for t_F seconds, and is most of it (saturated for most of the run).
    assert 0.5 * 6.0 * result.tF_orbits[0] * paper_cases.PERIOD < result.energy_Am2s[0] < 6.0 * result.tF_orbits[0] * paper_cases.PERIOD


def test_case_b_initial_angular_momentum_matches_the_paper():
    # |h0| = |I w0| = 0.37 kg m^2/s (errata: 0.36995) for cases A and B.
    assert np.linalg.norm(paper_cases.MOMENTS * paper_cases.OMEGA0_AB) == pytest.approx(0.36995, abs=5e-6)


def test_case_c_field_geometry_and_horizontal_tangent():
    # Errata: b along the spin axis e1 needs beta'_m = 87.14 deg, start 0.100 orbit after the node.
    beta_prime, arg_lat0 = paper_cases.case_c_geometry()
    assert np.degrees(beta_prime) == pytest.approx(87.14, abs=0.005)
    assert arg_lat0 / (2 * np.pi) == pytest.approx(0.100, abs=0.0005)
    # Independent check of the alignment with scipy's rotation (T_BO = R^T).
    b_orbit = field.field_orbit_frame(0.0, paper_cases.RADIUS, ORBIT_RATE, paper_cases.INCLINATION_BC, beta_prime,
                                      0.0, arg_lat0, field.PAPER_DIPOLE)
    b_body = Rotation.from_quat(quat.normalize(paper_cases.Q0_C)).inv().apply(b_orbit)
    assert np.allclose(b_body / np.linalg.norm(b_body), [1.0, 0.0, 0.0], atol=1e-10)
    # Horizontal tangent: with w along b and along a principal axis, dw/dt(0) = 0. The dissipated
    # power k |w_perp|^2 then grows from zero as b drifts off the spin axis, so |w| leaves 1 rad/s
    # faster than linearly. Over the first 10 s case C loses < 1 % of what case B loses (B starts
    # saturated with a linear slope), and its loss by 20 s is > 3x its loss by 10 s (linear: 2x).
    c = run(paper_cases.case_c(20.0 / paper_cases.PERIOD), record_interval=10.0)
    b = run(paper_cases.case_b(10.0 / paper_cases.PERIOD))
    rates_c = np.linalg.norm(c.history['omega'][0], axis=-1)
    drop_b = np.linalg.norm(paper_cases.OMEGA0_AB) - b.final_rate_radps[0]
    assert 0.0 < 1.0 - rates_c[1] < 0.01 * drop_b
    assert (1.0 - rates_c[2]) / (1.0 - rates_c[1]) > 3.0


@pytest.fixture(scope='module')
def low_rate_runs():
    # The final regime of Fig. 6, from case B's geometry and attitude at |w0| = 0.02 rad/s (the
    # saturated transient before it is the same for all laws): 4 orbits, history every 10 s.
    case = paper_cases.case_b(4.0)
    case['omega0'] = [0.02 * paper_cases.OMEGA0_AB / np.linalg.norm(paper_cases.OMEGA0_AB)]
    return {law: run(case, law=law, record_interval=10.0) for law in sim.LAWS}


def orbit_mean_rates(result, from_orbit):
    history = result.history
    t = history['t']
    select = t >= from_orbit * paper_cases.PERIOD
    omega, q = history['omega'][0][select], history['q'][0][select]
    absolute = np.linalg.norm(omega, axis=-1)
    relative = np.linalg.norm(quat.relative_rate(omega, q, ORBIT_RATE), axis=-1)
    return t[select], absolute, relative


def test_rate_feedback_converges_to_zero_absolute_rate(low_rate_runs):
    assert low_rate_runs['rate'].final_rate_radps[0] < 1e-6


@pytest.mark.parametrize('law', ['bdot', 'modified_bdot'])
def test_bdot_laws_settle_into_the_two_per_orbit_limit_cycle(low_rate_runs, law):
    # Paper, Fig. 6: limit cycle with two oscillations per orbit, absolute rate ~2 Omega on
    # average, rate relative to F_O ~Omega. Ours (last 2 of 4 orbits): ~2.0 and ~1.05 Omega.
    # Bands of +-15 % around the paper's round numbers; the 2-orbit window resolves the frequency
    # to 0.5 per orbit, so the peak must be the bin at 2 per orbit.
    t, absolute, relative = orbit_mean_rates(low_rate_runs[law], from_orbit=2.0)
    assert absolute.mean() / ORBIT_RATE == pytest.approx(2.0, rel=0.15)
    assert relative.mean() / ORBIT_RATE == pytest.approx(1.0, rel=0.15)
    uniform = np.linspace(t[0], t[-1], 2048)
    signal = np.interp(uniform, t, absolute)
    spectrum = np.abs(np.fft.rfft(signal - signal.mean()))
    frequency = np.fft.rfftfreq(uniform.size, d=uniform[1] - uniform[0]) * paper_cases.PERIOD
    assert frequency[np.argmax(spectrum)] == pytest.approx(2.0, abs=0.34)


def test_results_record_every_unstated_parameter(case_b_result):
    parameters = case_b_result.parameters
    for key in ('beta_m_rad', 'raan_rad', 'arg_lat0_rad', 'saturation', 'control_period_s', 'gain_xi',
                'xi_m_for_gain_rad', 'gain_Nms', 'mean_field_T', 'earth_rate_radps', 'step_angle_rad',
                'inclination_rad', 'period_s', 'dipole_moment_Tm3', 'dipole_tilt_rad'):
        assert key in parameters


@pytest.mark.parametrize(
    'override, name',
    [
        (dict(omega0=[[np.nan, 0.0, 0.0]]), 'omega0'),
        (dict(q0=[[0.0, 0.0, 0.0, 0.0]]), 'quaternion'),
        (dict(moments=[0.33, -0.37, 0.35]), 'inertia'),
        (dict(law='pd'), 'law'),
        (dict(saturation='round'), 'saturation'),
        (dict(control_period=-1.0), 'control_period'),
        (dict(gain=-1e-3), 'gain'),
        (dict(q0=[paper_cases.Q0_AB, paper_cases.Q0_AB]), 'same N'),
        (dict(gain_xi='largest'), 'gain_xi'),
        (dict(max_dipole=0.0), 'max_dipole'),
    ],
)
def test_bad_inputs_raise_naming_the_argument(override, name):
    with pytest.raises(ValueError, match=name):
        sim.simulate(**dict(paper_cases.case_b(0.01), **override))


# --- long: the step-halving test --------------------------------------------------

@LONG
def test_step_halving_moves_t95_and_tf_by_less_than_1e_3_orbit(case_b_result):
    # The criterion for the integrator step: halve both the rotation per step and the
    # longest step. Measured: 3e-6 (t_95) and 3e-5 (t_F) orbit.
    fine = run(paper_cases.case_b(2.0), step_angle=STEP_ANGLE / 2, max_step=MAX_STEP / 2, stop_when_at_rest=True)
    assert abs(fine.t95_orbits[0] - case_b_result.t95_orbits[0]) < 1e-3
    assert abs(fine.tF_orbits[0] - case_b_result.tF_orbits[0]) < 1e-3
