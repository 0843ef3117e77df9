"""Rigid-body attitude dynamics on a circular orbit and a fixed-step RK4 integrator, batched.

Avanzini & Giulietti (JGCD 2012), Sec. III.A: Euler's equations (3) ``I dw/dt = M - w x (I w)``
with the magnetorquer torque (4) ``M = m x b``, and the quaternion kinematics (6)-(7) relative to
the orbit frame (see :mod:`gnc_core.attitude.quaternion` for the convention).

State layout, shape (..., 7): ``[omega_B (rad/s), Q_BO (scalar last)]`` where ``omega_B`` is the
absolute (inertial) angular velocity in body axes and ``Q_BO`` the attitude of the body frame
relative to the orbit frame. Inertia in kg m^2, torque in N m, dipole in A m^2, field in T.
Any leading axes are a batch of spacecraft.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from . import quaternion as quat
from .checks import finite_array
from .vector import cross

StateDerivative = Callable[[float, np.ndarray], np.ndarray]


def inertia_from_principal(moments) -> np.ndarray:
    """Diagonal inertia tensors (..., 3, 3) in kg m^2 from principal moments (..., 3), validated."""
    array = finite_array('inertia', moments, last_dim=3)
    return validate_inertia(array[..., :, None] * np.eye(3))


def validate_inertia(tensor) -> np.ndarray:
    """Return inertia tensor(s) (..., 3, 3) in kg m^2 (body axes) after checking them.

    Raises ValueError unless each tensor is finite, symmetric, positive definite and satisfies the
    triangle inequality of the principal moments (J_i + J_j >= J_k), which every rigid body does.
    """
    matrix = finite_array('inertia', tensor)
    if matrix.ndim < 2 or matrix.shape[-2:] != (3, 3):
        raise ValueError(f'inertia must have shape (..., 3, 3), got {matrix.shape}')
    scale = np.max(np.abs(matrix))
    if not np.allclose(matrix, np.swapaxes(matrix, -1, -2), rtol=0.0, atol=1e-12 * scale):
        raise ValueError('inertia must be symmetric')
    moments = np.linalg.eigvalsh(matrix)
    if np.any(moments <= 0.0):
        raise ValueError('inertia must be positive definite (all principal moments > 0)')
    if np.any(moments[..., 0] + moments[..., 1] < moments[..., 2] * (1.0 - 1e-12)):
        raise ValueError('inertia violates the triangle inequality J1 + J2 >= J3 of a rigid body')
    return matrix


def magnetic_torque(dipole_body, field_body) -> np.ndarray:
    """Eq. (4): torque M = m x b (N m) of a dipole m (A m^2) in a field b (T), both in body axes."""
    return cross(dipole_body, field_body)


def _matvec(matrix, vector):
    """M v over the last axis: one shared (3, 3) matrix or a batch (..., 3, 3)."""
    if matrix.ndim == 2:
        return vector @ matrix.T
    return np.einsum('...ij,...j->...i', matrix, vector)


def euler_rate(omega_body, torque_body, inertia, inertia_inverse) -> np.ndarray:
    """Eq. (3): dw/dt = I^-1 (M - w x I w) in body axes (rad/s^2); inertia (3, 3) or (..., 3, 3)."""
    net = torque_body - cross(omega_body, _matvec(inertia, omega_body))
    return _matvec(inertia_inverse, net)


def state_derivative(state, torque_body, inertia, inertia_inverse, orbit_rate) -> np.ndarray:
    """Time derivative of the (..., 7) state [omega_B, Q_BO] under a body torque, Eqs. (3), (6), (7).

    ``orbit_rate`` is Omega (rad/s) of the circular orbit (0 makes the orbit frame inertial).
    Extra trailing state columns (beyond 7) get a zero derivative.
    """
    omega, q = state[..., :3], state[..., 3:7]
    out = np.zeros(state.shape)
    out[..., :3] = euler_rate(omega, torque_body, inertia, inertia_inverse)
    out[..., 3:7] = quat.kinematics(q, quat.relative_rate(omega, q, orbit_rate))
    return out


def rk4_step(derivative: StateDerivative, t: float, state: np.ndarray, step: float) -> np.ndarray:
    """One classical fourth-order Runge-Kutta step of size ``step`` (s) for ``dy/dt = derivative(t, y)``."""
    k1 = derivative(t, state)
    k2 = derivative(t + 0.5 * step, state + 0.5 * step * k1)
    k3 = derivative(t + 0.5 * step, state + 0.5 * step * k2)
    k4 = derivative(t + step, state + step * k3)
    return state + (step / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


class Rk4Buffers:
    """:func:`rk4_step` into preallocated arrays of one shape: the same operations in the same
    order (the same bits; a test checks it), without a fresh array per operation, for loops of
    many steps on a small batch where numpy's per-array cost dominates.

    ``derivative(t, y, out)`` must write dy/dt into ``out`` (and not keep ``y``).
    """

    def __init__(self, shape) -> None:
        self.k1, self.k2, self.k3, self.k4 = (np.empty(shape) for _ in range(4))
        self.stage, self.scratch = np.empty(shape), np.empty(shape)

    def step(self, derivative, t: float, state: np.ndarray, step: float, out: np.ndarray) -> np.ndarray:
        """One step of size ``step`` (s) from ``state`` at ``t`` into ``out`` (not ``state``)."""
        k1, k2, k3, k4, stage, scratch = self.k1, self.k2, self.k3, self.k4, self.stage, self.scratch
        derivative(t, state, k1)
        np.multiply(k1, 0.5 * step, scratch)
        np.add(state, scratch, stage)                                  # state + 0.5 h k1
        derivative(t + 0.5 * step, stage, k2)
        np.multiply(k2, 0.5 * step, scratch)
        np.add(state, scratch, stage)                                  # state + 0.5 h k2
        derivative(t + 0.5 * step, stage, k3)
        np.multiply(k3, step, scratch)
        np.add(state, scratch, stage)                                  # state + h k3
        derivative(t + step, stage, k4)
        np.multiply(k2, 2.0, stage)
        np.add(k1, stage, stage)                                       # k1 + 2 k2
        np.multiply(k3, 2.0, scratch)
        np.add(stage, scratch, stage)                                  # + 2 k3
        np.add(stage, k4, stage)                                       # + k4
        np.multiply(stage, step / 6.0, stage)
        return np.add(state, stage, out)


def normalize_state(state: np.ndarray) -> np.ndarray:
    """The state with its quaternion part rescaled to unit length (removes the integrator's norm drift)."""
    out = np.array(state, dtype=float)
    out[..., 3:] /= np.linalg.norm(out[..., 3:], axis=-1, keepdims=True)
    return out


def propagate(
    derivative: StateDerivative,
    state0,
    t0: float,
    step: float,
    n_steps: int,
    record_every: int = 1,
    renormalize: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate with fixed RK4 steps; return (times (K,), states (K, ..., 7)) every ``record_every`` steps.

    ``renormalize`` rescales the quaternion after every step (default False: the raw integrator,
    whose norm drift the tests measure). The first record is the initial state.
    """
    state = finite_array('state0', state0, last_dim=7)
    if not (np.isfinite(step) and step > 0.0):
        raise ValueError(f'step must be a finite positive time in s, got {step!r}')
    if int(n_steps) < 0 or int(record_every) < 1:
        raise ValueError('n_steps must be >= 0 and record_every >= 1')
    times, states = [t0], [state]
    for index in range(1, int(n_steps) + 1):
        state = rk4_step(derivative, t0 + (index - 1) * step, state, step)
        if renormalize:
            state = normalize_state(state)
        if index % record_every == 0:
            times.append(t0 + index * step)
            states.append(state)
    return np.asarray(times), np.stack(states)


def kinetic_energy(omega_body, inertia) -> np.ndarray:
    """Rotational kinetic energy w.I.w / 2 (J), Eq. (9); inertia matrices (..., 3, 3)."""
    return 0.5 * np.einsum('...i,...ij,...j->...', omega_body, inertia, omega_body)


def orbit_frame_rotation(t, orbit_rate) -> np.ndarray:
    """T_{O(t)O(0)}: components in the orbit frame at time t of vectors given in the orbit frame at 0.

    The orbit frame turns at (0, -Omega, 0) about its own y axis, so T = exp(-[w x] t), a rotation
    by Omega t about y. ``t`` in s and ``orbit_rate`` in rad/s broadcast together.
    """
    angle = np.asarray(orbit_rate, dtype=float) * np.asarray(t, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    zero, one = np.zeros_like(angle), np.ones_like(angle)
    return np.stack(
        [np.stack([c, zero, s], -1), np.stack([zero, one, zero], -1), np.stack([-s, zero, c], -1)], -2
    )


def inertial_angular_momentum(t, state, inertia, orbit_rate) -> np.ndarray:
    """Angular momentum (kg m^2/s) in the inertial frame that coincides with the orbit frame at t = 0."""
    omega, q = state[..., :3], state[..., 3:]
    h_body = np.einsum('...ij,...j->...i', inertia, omega)
    h_orbit_now = np.einsum('...ji,...j->...i', quat.to_dcm(q), h_body)
    return np.einsum('...ji,...j->...i', orbit_frame_rotation(t, orbit_rate), h_orbit_now)
