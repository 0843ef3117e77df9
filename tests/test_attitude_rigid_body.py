"""Rigid-body dynamics (3)-(7) and the fixed-step RK4: conservation laws, closed forms, DOP853 truth, order."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gnc_core.attitude import quaternion as quat
from gnc_core.attitude import rigid_body as rb

MOMENTS = np.array([0.33, 0.37, 0.35])  # Table 1, kg m^2
ORBIT_RATE = 2 * np.pi / 5855.0  # Table 1, rad/s
OMEGA0_AB = np.array([0.604, -0.760, -0.384])  # Table 1, rad/s
Q0_AB = quat.normalize([-0.062, 0.925, -0.007, 0.375])


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    omega = rng.normal(size=(n, 3))
    omega *= 1.0 / np.linalg.norm(omega, axis=-1, keepdims=True)  # |w| = 1 rad/s as in the paper
    return np.concatenate([omega, quat.normalize(rng.normal(size=(n, 4)))], axis=-1)


def torque_free(inertia, orbit_rate):
    inverse = np.linalg.inv(inertia)
    return lambda t, y: rb.state_derivative(y, np.zeros(y.shape[:-1] + (3,)), inertia, inverse, orbit_rate)


def constant_dipole(inertia, orbit_rate, dipole, field_orbit):
    """A smooth torque that depends on attitude: fixed body dipole in a fixed orbit-frame field."""
    inverse = np.linalg.inv(inertia)

    def derivative(t, y):
        torque = rb.magnetic_torque(dipole, quat.rotate(y[..., 3:], field_orbit))
        return rb.state_derivative(y, torque, inertia, inverse, orbit_rate)

    return derivative


def test_torque_free_motion_conserves_energy_and_inertial_angular_momentum():
    # 20 random tumbles at 1 rad/s on the paper's orbit, 300 s at 0.05 s per step (0.05 rad of
    # rotation per step, the step the detumbling runs use). Truth: T and h (inertial) are constant.
    # Tolerances are the accuracy the detumbling metrics need, with margin: a momentum error of
    # 1e-6 * 0.37 kg m^2/s is 300x below the t_F threshold J_min * 1e-4 rad/s. A wrong sign in (7)
    # would turn h at 2 Omega (relative error ~0.6 after 300 s), so the test can fail.
    inertia = rb.inertia_from_principal(MOMENTS)
    state0 = random_states(20, seed=11)
    times, states = rb.propagate(torque_free(inertia, ORBIT_RATE), state0, 0.0, 0.05, 6000, record_every=1000)
    energy = rb.kinetic_energy(states[..., :3], inertia)
    momentum = rb.inertial_angular_momentum(times[:, None], states, inertia, ORBIT_RATE)
    energy_drift = np.max(np.abs(energy / energy[0] - 1.0))
    momentum_drift = np.max(np.linalg.norm(momentum - momentum[0], axis=-1) / np.linalg.norm(momentum[0], axis=-1))
    norm_drift = np.max(np.abs(np.linalg.norm(states[..., 3:], axis=-1) - 1.0))
    assert energy_drift < 1e-9
    assert momentum_drift < 1e-6
    # RK4 on the linear kinematics loses norm at O(h^6) per step; 1e-7 keeps |Q| errors far below
    # the attitude accuracy any use here needs (measured ~2e-8).
    assert norm_drift < 1e-7


def test_axisymmetric_torque_free_rates_match_the_closed_form():
    # Closed form from (3) with J1 = J2 = Jt: w3 constant, z = w1 + i w2 obeys dz/dt = i lambda z,
    # lambda = (J3 - Jt) w3 / Jt, so z = z0 exp(i lambda t). Step 0.05 s for 60 s; RK4 global
    # error ~ |w| (lambda h)^4 lambda t / 120 ~ 1e-11 here; 1e-9 rad/s allows for it with margin
    # and fails on any wrong sign or term in (3) (errors of order |w| = 1 rad/s).
    jt, j3 = 0.35, 0.30
    inertia = rb.inertia_from_principal([jt, jt, j3])
    w0 = np.array([0.3, -0.2, 0.9])
    state0 = np.concatenate([w0, quat.IDENTITY])
    times, states = rb.propagate(torque_free(inertia, 0.0), state0, 0.0, 0.05, 1200, record_every=200)
    lam = (j3 - jt) * w0[2] / jt
    transverse = (w0[0] + 1j * w0[1]) * np.exp(1j * lam * times)
    expected = np.stack([transverse.real, transverse.imag, np.full_like(times, w0[2])], axis=-1)
    assert np.max(np.abs(states[:, :3] - expected)) < 1e-9


@pytest.mark.parametrize('case', ['torque_free', 'constant_dipole'])
def test_rk4_is_fourth_order_against_dop853(case):
    # Truth: DOP853 at rtol 1e-12, atol 1e-14 (error ~1e-11, far below the RK4 errors ~1e-4..1e-6).
    # Halving the step must divide the error by 2^4 = 16; the next-order term is of relative size
    # ~|w| h <= 0.2 here, so the measured ratio lies within [13, 19.5] in the asymptotic regime.
    inertia = rb.inertia_from_principal(MOMENTS)
    if case == 'torque_free':
        derivative = torque_free(inertia, ORBIT_RATE)
    else:  # 2 A m^2 dipole in a 2e-5 T field: torques ~4e-5 N m, a smooth attitude-dependent load
        derivative = constant_dipole(inertia, ORBIT_RATE, np.array([2.0, -2.0, 2.0]), np.array([1e-5, -2e-5, 0.5e-5]))
    state0 = np.concatenate([OMEGA0_AB, Q0_AB])
    duration = 100.0
    reference = solve_ivp(derivative, (0.0, duration), state0, method='DOP853', rtol=1e-12, atol=1e-14).y[:, -1]
    errors = []
    for step in (0.2, 0.1, 0.05):
        n_steps = int(round(duration / step))
        final = rb.propagate(derivative, state0, 0.0, step, n_steps, record_every=n_steps)[1][-1]
        errors.append(np.max(np.abs(final - reference)))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 13.0) & (ratios < 19.5)), (errors, ratios)


def test_batch_propagation_equals_one_by_one():
    inertia = rb.inertia_from_principal(MOMENTS)
    derivative = torque_free(inertia, ORBIT_RATE)
    states0 = random_states(4, seed=12)
    _, batch = rb.propagate(derivative, states0, 0.0, 0.1, 50, record_every=50)
    for i in range(4):
        _, single = rb.propagate(derivative, states0[i], 0.0, 0.1, 50, record_every=50)
        assert np.allclose(batch[-1, i], single[-1], rtol=0.0, atol=1e-15)


def test_orbit_frame_rotation_obeys_poisson_and_the_quarter_orbit_geometry():
    # After a quarter orbit the new velocity direction is the old nadir: x_O(t) = z_O(0), so the
    # first row of T_{O(t)O(0)} is (0, 0, 1); and dT/dt = -[w x] T with w = (0, -Omega, 0).
    quarter = 0.25 * 2 * np.pi / ORBIT_RATE
    assert np.allclose(rb.orbit_frame_rotation(quarter, ORBIT_RATE)[0], [0.0, 0.0, 1.0], atol=1e-15)
    t, h = 1234.0, 1e-2
    derivative = (rb.orbit_frame_rotation(t + h, ORBIT_RATE) - rb.orbit_frame_rotation(t - h, ORBIT_RATE)) / (2 * h)
    expected = -quat.skew(quat.orbit_rate_vector(ORBIT_RATE)) @ rb.orbit_frame_rotation(t, ORBIT_RATE)
    # Central-difference truncation (Omega h)^2 / 6 * Omega ~ 2e-14, plus round-off 1e-16 / h.
    assert np.max(np.abs(derivative - expected)) < 1e-13


def test_magnetic_torque_is_m_cross_b():
    m, b = np.array([2.0, 0.0, 0.0]), np.array([0.0, 3e-5, 0.0])
    assert np.allclose(rb.magnetic_torque(m, b), [0.0, 0.0, 6e-5])  # x cross y = z


@pytest.mark.parametrize(
    'tensor, message',
    [
        (np.diag([0.33, -0.37, 0.35]), 'positive definite'),
        (np.diag([0.33, 0.0, 0.35]), 'positive definite'),
        (np.array([[0.33, 0.01, 0.0], [0.0, 0.37, 0.0], [0.0, 0.0, 0.35]]), 'symmetric'),
        (np.diag([0.1, 0.1, 0.35]), 'triangle'),
        (np.diag([np.nan, 0.37, 0.35]), 'finite'),
        (np.ones((2, 2)), 'shape'),
    ],
)
def test_bad_inertia_is_rejected_by_name(tensor, message):
    with pytest.raises(ValueError, match='inertia.*' + message + '|' + message):
        rb.validate_inertia(tensor)


def test_bad_principal_moments_and_propagation_inputs_are_rejected():
    with pytest.raises(ValueError, match='inertia'):
        rb.inertia_from_principal([0.33, 0.37])
    derivative = torque_free(rb.inertia_from_principal(MOMENTS), ORBIT_RATE)
    with pytest.raises(ValueError, match='state0'):
        rb.propagate(derivative, [np.nan, 0, 0, 0, 0, 0, 1], 0.0, 0.1, 1)
    with pytest.raises(ValueError, match='step'):
        rb.propagate(derivative, np.concatenate([OMEGA0_AB, Q0_AB]), 0.0, 0.0, 1)


def test_buffered_rk4_step_is_rk4_step_bit_for_bit():
    """Rk4Buffers (the batch detumbling loop's step) does rk4_step's operations in its order, into
    preallocated arrays: the same bits, for a nonlinear, time-dependent right-hand side, and the
    state it starts from is left untouched."""
    rng = np.random.default_rng(11)
    a = rng.normal(0, 1, (8, 8))
    buffers = rb.Rk4Buffers((8, 50))
    out = np.empty((8, 50))
    for _ in range(50):
        y = rng.normal(0, 1, (8, 50))
        before = y.copy()
        t, h = rng.uniform(0, 1e4), rng.uniform(1e-3, 5.0)
        expected = rb.rk4_step(lambda time, state: np.sin(a @ state + time) * state, t, y, h)
        got = buffers.step(lambda time, state, into: np.multiply(np.sin(a @ state + time), state, into), t, y, h, out)
        assert got is out
        assert np.array_equal(got, expected)
        assert np.array_equal(y, before)
