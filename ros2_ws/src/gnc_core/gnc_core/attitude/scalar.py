"""Eqs. (3), (4), (6), (7) of Avanzini & Giulietti (JGCD 2012) for ONE spacecraft on Python floats.

The fast path of :class:`gnc_core.attitude.plant.SpacecraftPlant`: term by term the composition
of :func:`gnc_core.attitude.rigid_body.state_derivative`, :func:`~gnc_core.attitude.rigid_body.
magnetic_torque` and :func:`gnc_core.attitude.quaternion.rotate` (a test checks it against them
to round-off). It exists for speed only: numpy's per-call overhead on 3-vectors made the composed
functions cost ~140 us per evaluation for one spacecraft, this form ~10 us. For a batch use the
vectorised functions.
"""

from __future__ import annotations

import math


def rows(matrix) -> tuple[tuple[float, ...], ...]:
    """A (3, 3) array as a tuple of row tuples of Python floats (the form :func:`derivative` takes)."""
    return tuple(tuple(float(v) for v in row) for row in matrix)


def derivative(y, m, b_orbit, inertia, inverse, orbit_rate) -> list[float]:
    """d[omega, Q]/dt (7 floats) of one spacecraft.

    ``y``: [w1, w2, w3 (rad/s, absolute, body), q1, q2, q3, q4 (Q_BO, scalar last)]; ``m``: dipole
    (A m^2, body); ``b_orbit``: field in the orbit frame (T); ``inertia``, ``inverse``: 3x3 row
    tuples (kg m^2 and its inverse, :func:`rows`); ``orbit_rate``: Omega (rad/s) of the orbit frame.
    Term by term: b_B = (q4^2 - q.q) b_O + 2 q (q.b_O) - 2 q4 (q x b_O) (``quaternion.rotate``),
    M = m x b_B (4), I dw/dt = M - w x I w (3), w_r = w - T_BO (0, -Omega, 0) (7),
    dq/dt = (q4 w_r - w_r x q) / 2, dq4/dt = -w_r.q / 2 (6).
    """
    w1, w2, w3, q1, q2, q3, q4 = y[0], y[1], y[2], y[3], y[4], y[5], y[6]
    v1, v2, v3 = b_orbit
    scale = q4 * q4 - (q1 * q1 + q2 * q2 + q3 * q3)
    dot2 = 2.0 * (q1 * v1 + q2 * v2 + q3 * v3)
    q4x2 = 2.0 * q4
    b1 = scale * v1 + dot2 * q1 - q4x2 * (q2 * v3 - q3 * v2)
    b2 = scale * v2 + dot2 * q2 - q4x2 * (q3 * v1 - q1 * v3)
    b3 = scale * v3 + dot2 * q3 - q4x2 * (q1 * v2 - q2 * v1)
    m1, m2, m3 = m
    (i11, i12, i13), (i21, i22, i23), (i31, i32, i33) = inertia
    h1 = i11 * w1 + i12 * w2 + i13 * w3
    h2 = i21 * w1 + i22 * w2 + i23 * w3
    h3 = i31 * w1 + i32 * w2 + i33 * w3
    n1 = (m2 * b3 - m3 * b2) - (w2 * h3 - w3 * h2)
    n2 = (m3 * b1 - m1 * b3) - (w3 * h1 - w1 * h3)
    n3 = (m1 * b2 - m2 * b1) - (w1 * h2 - w2 * h1)
    (j11, j12, j13), (j21, j22, j23), (j31, j32, j33) = inverse
    r1 = w1 + orbit_rate * 2.0 * (q1 * q2 + q3 * q4)
    r2 = w2 + orbit_rate * (q4 * q4 - q1 * q1 + q2 * q2 - q3 * q3)
    r3 = w3 + orbit_rate * 2.0 * (q2 * q3 - q1 * q4)
    return [j11 * n1 + j12 * n2 + j13 * n3, j21 * n1 + j22 * n2 + j23 * n3,
            j31 * n1 + j32 * n2 + j33 * n3,
            0.5 * (q4 * r1 - (r2 * q3 - r3 * q2)), 0.5 * (q4 * r2 - (r3 * q1 - r1 * q3)),
            0.5 * (q4 * r3 - (r1 * q2 - r2 * q1)), -0.5 * (r1 * q1 + r2 * q2 + r3 * q3)]


def rk4_step(rhs, t: float, y: list[float], h: float) -> list[float]:
    """One RK4 step of size h (s) on Python floats: :func:`gnc_core.attitude.rigid_body.rk4_step`
    operation for operation (the same products and sums in the same order, so the same bits; a
    test checks), without numpy's per-call cost on 7 numbers. ``rhs(t, y)`` returns a list."""
    half = 0.5 * h
    k1 = rhs(t, y)
    k2 = rhs(t + half, [a + half * b for a, b in zip(y, k1)])
    k3 = rhs(t + half, [a + half * b for a, b in zip(y, k2)])
    k4 = rhs(t + h, [a + h * b for a, b in zip(y, k3)])
    sixth = h / 6.0
    return [a + sixth * (((b1 + 2.0 * b2) + 2.0 * b3) + b4)
            for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]


def normalized(y: list[float]) -> list[float]:
    """y with its quaternion part y[3:7] divided by its norm; the sum of squares in numpy's order
    for 4 elements (sequential), so the same bits as ``y[3:7] /= np.sqrt(np.sum(y[3:7] ** 2))``."""
    norm = math.sqrt(((y[3] * y[3] + y[4] * y[4]) + y[5] * y[5]) + y[6] * y[6])
    return y[:3] + [y[3] / norm, y[4] / norm, y[5] / norm, y[6] / norm]


def norm3(v) -> float:
    """|v| of 3 floats, the squares summed in numpy's order (sequential): ``np.sqrt(np.sum(v**2))``."""
    return math.sqrt((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2])
