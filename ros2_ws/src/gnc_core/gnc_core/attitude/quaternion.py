"""Attitude quaternions in the convention of Avanzini & Giulietti, "Magnetic Detumbling of a Rigid
Spacecraft" (JGCD 2012), Sec. III.A; vectorised over any leading batch axes.

Convention (the paper's, Table 1 and Eqs. (6)-(7)):

- Storage order is **scalar last**: ``Q = (q1, q2, q3, q4)`` with vector part ``q = Q[..., :3]`` and
  scalar part ``q4 = Q[..., 3]`` (the paper's q-bar). This is also the order of
  ``geometry_msgs/Quaternion`` (x, y, z, w), so ``AttitudeState.q_orbit_to_body`` carries the same
  four numbers without reordering.
- ``Q`` describes the body frame F_B relative to the orbit frame F_O. Its coordinate transformation
  matrix (the paper's T_BO, a *passive* rotation) is
  ``T_BO = (q4**2 - q.q) I + 2 q q^T - 2 q4 [q x]``; it maps orbit-frame components to body-frame
  components: ``v_B = T_BO v_O``.
- The same four numbers, read as a Hamilton quaternion (ROS tf2, scipy ``Rotation.from_quat``), are
  the *active* rotation that carries the orbit axes onto the body axes (the orientation of the
  body in the orbit frame, i.e. tf2's transform with parent ``orbit`` and child ``body``):
  ``T_BO = R_Hamilton(Q)^T``.
- Composition: ``multiply(Q_cb, Q_ba)`` is the attitude of C relative to A, so that
  ``to_dcm(multiply(Q_cb, Q_ba)) == to_dcm(Q_cb) @ to_dcm(Q_ba)``.
- Kinematics (6): ``dq/dt = (q4 w - w x q) / 2``, ``dq4/dt = -w.q / 2`` with ``w`` the angular
  velocity of F_B relative to F_O in body axes (rad/s), from (7):
  ``w = omega - T_BO omega_orb_O``, ``omega_orb_O = (0, -Omega, 0)`` on a circular orbit
  (x_O along the velocity, y_O against the orbital angular velocity, z_O nadir).

Dimensionless quaternions; angular rates in rad/s.
"""

from __future__ import annotations

import numpy as np

from .checks import finite_array
from .vector import cross

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def skew(vector) -> np.ndarray:
    """Cross-product matrix [v x] of (..., 3) vectors, shape (..., 3, 3): ``skew(v) @ u == v x u``."""
    v = np.asarray(vector, dtype=float)
    zero = np.zeros_like(v[..., 0])
    rows = (
        np.stack([zero, -v[..., 2], v[..., 1]], axis=-1),
        np.stack([v[..., 2], zero, -v[..., 0]], axis=-1),
        np.stack([-v[..., 1], v[..., 0], zero], axis=-1),
    )
    return np.stack(rows, axis=-2)


def normalize(quaternion) -> np.ndarray:
    """Unit quaternion(s) parallel to ``quaternion`` (..., 4); raise on NaN or zero length."""
    q = finite_array('quaternion', quaternion, last_dim=4)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm == 0.0):
        raise ValueError('quaternion must not have zero length')
    return q / norm


def conjugate(quaternion) -> np.ndarray:
    """Inverse of unit quaternion(s): the attitude of F_O relative to F_B (vector part negated)."""
    q = np.array(quaternion, dtype=float)
    q[..., :3] *= -1.0
    return q


def multiply(q_cb, q_ba) -> np.ndarray:
    """Attitude of F_C relative to F_A from Q_CB and Q_BA (..., 4), with T_CA = T_CB T_BA.

    Vector part ``p4 q + q4 p - q x p``, scalar ``q4 p4 - q.p`` for ``q = Q_CB``, ``p = Q_BA``.
    """
    q = np.asarray(q_cb, dtype=float)
    p = np.asarray(q_ba, dtype=float)
    qv, q4 = q[..., :3], q[..., 3:]
    pv, p4 = p[..., :3], p[..., 3:]
    vector = p4 * qv + q4 * pv - cross(qv, pv)
    scalar = q4 * p4 - np.sum(qv * pv, axis=-1, keepdims=True)
    return np.concatenate([vector, scalar], axis=-1)


def to_dcm(quaternion) -> np.ndarray:
    """T_BO of Sec. III.A, shape (..., 3, 3): ``v_B = T_BO v_O``. The quaternion must be unit length."""
    q = np.asarray(quaternion, dtype=float)
    qv, q4 = q[..., :3], q[..., 3]
    identity = np.eye(3)
    scale = (q4**2 - np.sum(qv * qv, axis=-1))[..., None, None]
    outer = qv[..., :, None] * qv[..., None, :]
    return scale * identity + 2.0 * outer - 2.0 * q4[..., None, None] * skew(qv)


def from_dcm(dcm) -> np.ndarray:
    """Unit quaternion(s) with ``to_dcm(Q) == dcm`` for proper orthogonal (..., 3, 3) matrices.

    Shepperd's method: divide by the largest of the four squared components, so the result is
    accurate for every rotation. The sign is chosen with q4 >= 0 where possible.
    """
    c = finite_array('dcm', dcm)
    if c.shape[-2:] != (3, 3):
        raise ValueError(f'dcm must have shape (..., 3, 3), got {c.shape}')
    trace = np.trace(c, axis1=-2, axis2=-1)
    # squares[..., i] = q_i^2 (i = 1, 2, 3, 4) from the diagonal; divide by the largest one.
    diag = np.stack([c[..., 0, 0], c[..., 1, 1], c[..., 2, 2], trace], axis=-1)
    squares = np.stack(
        [1 + 2 * diag[..., 0] - trace, 1 + 2 * diag[..., 1] - trace, 1 + 2 * diag[..., 2] - trace, 1 + trace],
        axis=-1,
    ) / 4.0
    pick = np.argmax(squares, axis=-1)
    # Off-diagonal combinations of T_BO, each 4 q_i q_j.
    s23 = c[..., 1, 2] - c[..., 2, 1]  # 4 q1 q4
    s31 = c[..., 2, 0] - c[..., 0, 2]  # 4 q2 q4
    s12 = c[..., 0, 1] - c[..., 1, 0]  # 4 q3 q4
    p12 = c[..., 0, 1] + c[..., 1, 0]  # 4 q1 q2
    p13 = c[..., 0, 2] + c[..., 2, 0]  # 4 q1 q3
    p23 = c[..., 1, 2] + c[..., 2, 1]  # 4 q2 q3
    candidates = np.stack(
        [
            np.stack([4 * squares[..., 0], p12, p13, s23], axis=-1),
            np.stack([p12, 4 * squares[..., 1], p23, s31], axis=-1),
            np.stack([p13, p23, 4 * squares[..., 2], s12], axis=-1),
            np.stack([s23, s31, s12, 4 * squares[..., 3]], axis=-1),
        ],
        axis=-2,
    )
    chosen = np.take_along_axis(candidates, pick[..., None, None], axis=-2)[..., 0, :]
    q = chosen / np.linalg.norm(chosen, axis=-1, keepdims=True)
    return np.where(q[..., 3:] < 0.0, -q, q)


def rotate(quaternion, vector_orbit) -> np.ndarray:
    """Body-frame components ``T_BO v_O`` of orbit-frame vectors (..., 3), without forming T_BO.

    ``T_BO v = (q4^2 - q.q) v + 2 q (q.v) - 2 q4 (q x v)``, term by term the matrix of :func:`to_dcm`.
    """
    q = np.asarray(quaternion, dtype=float)
    v = np.asarray(vector_orbit, dtype=float)
    qv, q4 = q[..., :3], q[..., 3:]
    scale = q4 * q4 - np.sum(qv * qv, axis=-1, keepdims=True)
    return scale * v + 2.0 * qv * np.sum(qv * v, axis=-1, keepdims=True) - 2.0 * q4 * cross(qv, v)


def orbit_rate_vector(orbit_rate) -> np.ndarray:
    """Angular velocity of F_O relative to inertial space in orbit axes, (0, -Omega, 0) (Eq. (7)); rad/s."""
    rate = np.asarray(orbit_rate, dtype=float)
    zero = np.zeros_like(rate)
    return np.stack([zero, -rate, zero], axis=-1)


def relative_rate(omega_body, quaternion, orbit_rate) -> np.ndarray:
    """Eq. (7): angular velocity of F_B relative to F_O, body axes (rad/s), on a circular orbit of rate Omega.

    ``w_r = w - T_BO (0, -Omega, 0) = w + Omega * (second column of T_BO)``.
    """
    q = np.asarray(quaternion, dtype=float)
    q1, q2, q3, q4 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rate = np.asarray(orbit_rate, dtype=float)
    omega = np.asarray(omega_body, dtype=float)
    shape = q.shape[:-1] + (3,)
    out = omega.copy() if omega.shape == shape else np.array(np.broadcast_to(omega, np.broadcast_shapes(omega.shape, shape)))
    out[..., 0] += rate * 2.0 * (q1 * q2 + q3 * q4)
    out[..., 1] += rate * (q4 * q4 - q1 * q1 + q2 * q2 - q3 * q3)
    out[..., 2] += rate * 2.0 * (q2 * q3 - q1 * q4)
    return out


def kinematics(quaternion, omega_relative_body) -> np.ndarray:
    """Eq. (6): time derivative of Q (1/s) for the relative angular velocity (7) in body axes (rad/s)."""
    q = np.asarray(quaternion, dtype=float)
    w = np.asarray(omega_relative_body, dtype=float)
    qv, q4 = q[..., :3], q[..., 3:]
    batch = q.shape[:-1] if q.shape[:-1] == w.shape[:-1] else np.broadcast_shapes(q.shape[:-1], w.shape[:-1])
    out = np.empty(batch + (4,))
    out[..., :3] = 0.5 * (q4 * w - cross(w, qv))
    out[..., 3] = -0.5 * np.sum(w * qv, axis=-1)
    return out
