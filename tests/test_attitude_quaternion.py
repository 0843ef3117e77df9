"""Quaternion convention of the detumbling paper (scalar last, T_BO passive), checked against scipy and identities."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gnc_core.attitude import quaternion as quat

# Round-off bound for products of a few unit-size terms in double precision (~50 ulp).
ROUND_OFF = 1e-14


def random_unit_quaternions(n, seed=1):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def test_dcm_is_the_transpose_of_scipys_active_rotation():
    # Independent truth: scipy reads (x, y, z, w) as a Hamilton active rotation R; the paper's
    # T_BO = (q4^2 - q.q) I + 2 q q^T - 2 q4 [q x] must be R^T. Tolerance: round-off.
    q = random_unit_quaternions(200)
    expected = Rotation.from_quat(q).as_matrix().transpose(0, 2, 1)
    assert np.max(np.abs(quat.to_dcm(q) - expected)) < ROUND_OFF


def test_dcm_is_proper_orthogonal_and_rotates_orbit_components_into_body():
    q = random_unit_quaternions(50, seed=2)
    dcm = quat.to_dcm(q)
    assert np.max(np.abs(dcm @ dcm.transpose(0, 2, 1) - np.eye(3))) < ROUND_OFF
    assert np.max(np.abs(np.linalg.det(dcm) - 1.0)) < ROUND_OFF
    # Hand-derived: body axes = orbit axes turned by +90 deg about z_O (Q = (0, 0, sin45, cos45)),
    # so body x = orbit y and body y = -orbit x: the orbit x axis has body components (0, -1, 0).
    q_z90 = np.array([0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)])
    assert np.allclose(quat.rotate(q_z90, [1.0, 0.0, 0.0]), [0.0, -1.0, 0.0], atol=ROUND_OFF)


def test_product_composes_transformations_in_order():
    q_cb, q_ba = random_unit_quaternions(100, seed=3), random_unit_quaternions(100, seed=4)
    composed = quat.to_dcm(quat.multiply(q_cb, q_ba))
    assert np.max(np.abs(composed - quat.to_dcm(q_cb) @ quat.to_dcm(q_ba))) < ROUND_OFF
    # scipy's Hamilton product of the active rotations in reverse order is the same quaternion (up to sign).
    scipy_q = (Rotation.from_quat(q_ba) * Rotation.from_quat(q_cb)).as_quat()
    ours = quat.multiply(q_cb, q_ba)
    sign = np.sign(np.sum(scipy_q * ours, axis=-1, keepdims=True))
    assert np.max(np.abs(ours - sign * scipy_q)) < ROUND_OFF


def test_conjugate_inverts_and_identity_is_neutral():
    q = random_unit_quaternions(20, seed=5)
    assert np.allclose(quat.multiply(q, quat.conjugate(q)), quat.IDENTITY, atol=ROUND_OFF)
    assert np.allclose(quat.multiply(quat.IDENTITY, q), q, atol=ROUND_OFF)


def test_from_dcm_inverts_to_dcm_for_every_branch():
    # Include rotations by ~180 deg about each axis, where the naive trace formula fails.
    q = np.concatenate([random_unit_quaternions(200, seed=6), np.eye(4), quat.normalize(np.eye(4) + 1e-9)])
    recovered = quat.from_dcm(quat.to_dcm(q))
    sign = np.sign(np.sum(recovered * q, axis=-1, keepdims=True))
    assert np.max(np.abs(recovered - sign * q)) < 1e-13


def test_kinematics_satisfy_the_poisson_equation_exactly():
    # Independent truth: for the relative angular velocity w of F_B w.r.t. F_O in body axes,
    # dT_BO/dt = -[w x] T_BO. T is quadratic in Q, so the central difference of T(Q +/- h dQ/dt)
    # equals the exact derivative; the only error is round-off amplified by 1/h (h = 1e-3: ~1e-13).
    q = random_unit_quaternions(50, seed=7)
    w = np.random.default_rng(8).normal(size=(50, 3))
    q_dot = quat.kinematics(q, w)
    h = 1e-3
    dcm_dot = (quat.to_dcm(q + h * q_dot) - quat.to_dcm(q - h * q_dot)) / (2 * h)
    assert np.max(np.abs(dcm_dot + quat.skew(w) @ quat.to_dcm(q))) < 1e-12
    # The kinematics keep the norm constant: Q . dQ/dt = 0.
    assert np.max(np.abs(np.sum(q * q_dot, axis=-1))) < ROUND_OFF


def test_relative_rate_of_a_body_at_rest_in_the_orbit_frame_axes():
    # Hand-derived from (7): a body aligned with F_O with zero inertial rate turns relative to F_O at
    # -omega_orb = (0, +Omega, 0) in orbit axes. With body x = orbit y (body turned +90 deg about
    # z_O) the same vector has body components (Omega, 0, 0).
    omega_orbit = 1.07e-3
    assert np.allclose(quat.relative_rate(np.zeros(3), quat.IDENTITY, omega_orbit), [0.0, omega_orbit, 0.0])
    q_z90 = np.array([0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)])
    assert np.allclose(quat.relative_rate(np.zeros(3), q_z90, omega_orbit), [omega_orbit, 0.0, 0.0], atol=1e-18)


def test_batch_results_equal_one_by_one_results():
    q = random_unit_quaternions(7, seed=9)
    w = np.random.default_rng(10).normal(size=(7, 3))
    batch = quat.kinematics(q, w)
    single = np.stack([quat.kinematics(q[i], w[i]) for i in range(7)])
    assert np.array_equal(batch, single)
    assert quat.to_dcm(q.reshape(7, 1, 4)).shape == (7, 1, 3, 3)


def test_table1_quaternions_are_not_unit_and_normalize_fixes_them():
    # Errata claim: Table 1's quaternions have norms 1.00007 (cases A/B) and 0.99979 (case C).
    table1 = np.array([[-0.062, 0.925, -0.007, 0.375], [0.525, -0.514, 0.206, 0.646]])
    assert np.allclose(np.linalg.norm(table1, axis=-1), [1.00007, 0.99979], atol=5e-6)
    assert np.allclose(np.linalg.norm(quat.normalize(table1), axis=-1), 1.0, atol=ROUND_OFF)


@pytest.mark.parametrize('bad', [[0.0, 0.0, 0.0, 0.0], [np.nan, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
def test_normalize_rejects_bad_quaternions(bad):
    with pytest.raises(ValueError, match='quaternion'):
        quat.normalize(bad)
