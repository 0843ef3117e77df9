"""Functional core of the attitude plant node (plain numpy, no rclpy): configuration checks and
the plant's integration between two ticks, written over :mod:`gnc_core.attitude` and
:mod:`gnc_core.detumble.laws` (nothing here re-implements their physics).

Model (Avanzini & Giulietti, JGCD 2012, Sec. III.A): Euler's equations (3) with the magnetorquer
torque M = m x b (4), quaternion kinematics (6)-(7) of the body relative to the orbit frame, the
tilted-dipole field (5) of a circular orbit in the orbit frame, rotated into body axes.

State ``[omega_B (rad/s, absolute, body axes), Q_BO (orbit->body, scalar last)]``: the layout of
``gnc_core.attitude.rigid_body`` and of ``gnc_msgs/AttitudeState`` (x, y, z, w).

Integration between two ticks t0 -> t1 with the dipole held (zero-order hold): classical RK4
(``gnc_core.attitude.rigid_body.rk4_step``) on n equal sub-steps,
``n = max(1, ceil((t1 - t0) / h - 1e-9))``, ``h = min(max_step, step_angle / |omega|, t1 - t0)``
(``step_angle = 0``: ``h = min(max_step, t1 - t0)``), the quaternion rescaled to unit length after
each sub-step: the same step rule as ``gnc_core.detumble.simulate`` with a zero-order hold, so
that the node and the core library integrate the same case identically up to round-off.

Small pure helpers the core does not provide (written here, not in gnc_core): the Keplerian
period with the paper's Earth radius for an altitude, the inertia parameter's 3- or 9-element
reading, and :func:`scalar_derivative`: Eqs. (3), (4), (6), (7) for ONE spacecraft on Python
floats, term by term the composition of ``gnc_core.attitude.rigid_body.state_derivative``,
``magnetic_torque`` and ``quaternion.rotate`` (a test checks it against them to round-off). It
exists for speed only: numpy's per-call overhead on 3-vectors made the composed core functions
cost ~140 us per evaluation, the scalar form ~10 us, and the plant's integration was most of
the graph's time per tick. The field (5) stays the core's (``CircularOrbitField``), evaluated
once per sub-step at its three RK4 stage times (it does not depend on the state).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gnc_core.attitude import field as geomag
from gnc_core.attitude import quaternion as quat
from gnc_core.attitude import rigid_body as rb
from gnc_core.detumble import laws

EARTH_MU = 3.986004418e14  # m^3/s^2 (the Keplerian period when none is given)
# The paper's orbit: 650 km altitude, r_c = 7021 km, i.e. a mean Earth radius of 6371 km.
EARTH_RADIUS_M = 6371.0e3
NS_PER_S = 1_000_000_000


def inertia_tensor(values) -> np.ndarray:
    """Inertia (3, 3) kg m^2 in body axes from 3 principal moments or 9 row-major entries.

    Raises ValueError (finite, symmetric, positive definite, triangle inequality: the checks of
    ``gnc_core.attitude.rigid_body.validate_inertia``).
    """
    array = np.asarray(values, dtype=float)
    if array.shape == (3,):
        return rb.inertia_from_principal(array)
    if array.shape == (9,):
        return rb.validate_inertia(array.reshape(3, 3))
    raise ValueError(f'must be 3 principal moments or 9 row-major tensor entries, got {array.size} numbers')


def keplerian_period(radius_m: float) -> float:
    """2 pi sqrt(r^3 / mu) (s) of a circular orbit of radius r (m)."""
    return 2.0 * math.pi * math.sqrt(radius_m**3 / EARTH_MU)


@dataclass(frozen=True)
class OrbitConfig:
    """Circular orbit and tilted dipole of the paper, every unstated angle explicit (SI, rad).

    ``beta_m``: right ascension at t = 0 of the geomagnetic equator's node on the equator;
    ``raan``: the orbit's node; ``arg_lat0``: initial orbit phase from the node (argument of
    latitude); see ``gnc_core.attitude.field``. ``neglect_field_rotation``: the paper's case A*
    (b_O frozen at its t = 0 value, orbit frame taken as inertial).
    """

    radius_m: float
    period_s: float
    inclination_rad: float
    raan_rad: float
    beta_m_rad: float
    arg_lat0_rad: float
    model: geomag.DipoleModel
    neglect_field_rotation: bool = False

    @property
    def orbit_rate(self) -> float:
        """Omega (rad/s) of the orbit (the gain (30) uses it also when the field is frozen)."""
        return 2.0 * math.pi / self.period_s

    @property
    def dynamics_rate(self) -> float:
        """Rate (rad/s) of the orbit frame in the kinematics (7): 0 for case A*."""
        return 0.0 if self.neglect_field_rotation else self.orbit_rate

    def field_model(self) -> geomag.CircularOrbitField:
        """Eq. (5) on this orbit (frozen for case A*: no orbital motion, no Earth rotation)."""
        model = self.model
        if self.neglect_field_rotation:
            model = geomag.DipoleModel(model.moment, model.tilt, 0.0)
        return geomag.CircularOrbitField(self.radius_m, self.dynamics_rate, self.inclination_rad,
                                         self.beta_m_rad, self.raan_rad, self.arg_lat0_rad, model)

    def xi_m(self, t_s: float = 0.0) -> float:
        """Inclination xi_m (rad) of the orbit on the geomagnetic equator at time t (s)."""
        xi, _, _ = geomag.magnetic_geometry(t_s, self.inclination_rad, self.beta_m_rad,
                                            self.raan_rad, self.model)
        return float(xi)

    def as_dict(self) -> dict:
        return {
            'radius_m': self.radius_m, 'period_s': self.period_s,
            'orbit_rate_radps': self.orbit_rate, 'inclination_rad': self.inclination_rad,
            'raan_rad': self.raan_rad, 'beta_m_rad': self.beta_m_rad,
            'arg_lat0_rad': self.arg_lat0_rad, 'dipole_moment_Tm3': self.model.moment,
            'dipole_tilt_rad': self.model.tilt, 'earth_rate_radps': self.model.earth_rate,
            'neglect_field_rotation': self.neglect_field_rotation,
        }


def is_control_instant(t_ns: int, control_period_ns: int) -> bool:
    """True when the controller answers the state stamped t_ns: every state if the period is 0,
    else the states at whole multiples of the period in sim time (t = k * period)."""
    return control_period_ns <= 0 or t_ns % control_period_ns == 0


class AttitudePlantModel:
    """One rigid spacecraft on a circular orbit, advanced tick to tick with a held dipole."""

    def __init__(self, inertia, omega0, q0, orbit: OrbitConfig, step_angle: float = 0.1,
                 max_step: float = 5.0) -> None:
        self.inertia = inertia_tensor(np.asarray(inertia, dtype=float).reshape(-1))
        self.inertia_inverse = np.linalg.inv(self.inertia)
        omega = np.asarray(omega0, dtype=float)
        if omega.shape != (3,) or not np.all(np.isfinite(omega)):
            raise ValueError('omega0 must be 3 finite numbers (rad/s)')
        self.orbit = orbit
        self.field = orbit.field_model()
        self.rate = orbit.dynamics_rate
        self.step_angle = float(step_angle)
        self.max_step = float(max_step)
        self.state = np.concatenate([omega, quat.normalize(q0)])
        self._inertia_rows = tuple(tuple(float(v) for v in row) for row in self.inertia)
        self._inverse_rows = tuple(tuple(float(v) for v in row) for row in self.inertia_inverse)
        self.t_ns: int | None = None
        self.substeps_taken = 0
        # orbit from an orbit plant: (t [s], r_eci [m], v_eci [m/s]) at self.t_ns, else None
        self.orbit_sample: tuple[float, np.ndarray, np.ndarray] | None = None

    # -- outputs -------------------------------------------------------------------------------
    def field_body(self, t_s: float, state: np.ndarray | None = None) -> np.ndarray:
        """b_B (T): the field in the orbit frame rotated into body axes by Q_BO. Orbit from the
        parameters: Eq. (5); from an orbit state (``self.orbit_sample``, at t_s): the dipole at
        that ECI position (``orbit_field``)."""
        y = self.state if state is None else state
        if self.orbit_sample is not None:
            b_orbit = orbit_field(np.array([t_s]), *self.orbit_sample[1:], self.orbit)[0][0]
        else:
            b_orbit = self.field.field(t_s)
        return quat.rotate(y[3:7], b_orbit)

    @property
    def omega(self) -> np.ndarray:
        return self.state[:3]

    @property
    def quaternion(self) -> np.ndarray:
        return self.state[3:7]

    # -- dynamics ------------------------------------------------------------------------------
    def derivative(self, t_s: float, y: np.ndarray, dipole: np.ndarray) -> np.ndarray:
        """d[omega, Q]/dt, Eqs. (3), (4), (6), (7) with the dipole held (A m^2, body axes), composed
        from the core's functions (the reference :func:`scalar_derivative` is checked against)."""
        torque = rb.magnetic_torque(dipole, self.field_body(t_s, y))
        return rb.state_derivative(y, torque, self.inertia, self.inertia_inverse, self.rate)

    def substeps(self, dt: float, y: np.ndarray | None = None) -> int:
        """Number of equal RK4 sub-steps over dt (s) (module docstring; simulate's rule)."""
        y = self.state if y is None else y
        h = self.max_step
        if self.step_angle > 0.0:
            fastest = float(np.sqrt(np.sum(y[:3] ** 2)))
            h = min(h, self.step_angle / max(fastest, 1e-30))
        h = min(h, dt)
        return max(1, math.ceil(dt / h - 1e-9))

    def start(self, t_ns: int) -> None:
        self.t_ns = int(t_ns)

    def advance(self, t_ns: int, dipole, orbit_end=None) -> None:
        """Integrate from self.t_ns to t_ns (integer ns) with the dipole held (A m^2).

        ``orbit_end``: (r_eci, v_eci) at t_ns when the orbit comes from an orbit plant (then
        ``orbit_sample`` holds the state at self.t_ns): position and velocity between the two are
        the cubic Hermite interpolant, the orbit frame and its rate |r x v| / r^2 follow them.
        """
        if self.t_ns is None:
            raise RuntimeError('advance() before start()')
        if t_ns <= self.t_ns:
            raise ValueError(f'cannot integrate backwards or by zero: {self.t_ns} -> {t_ns} ns')
        m = tuple(float(v) for v in dipole)
        t0 = self.t_ns / NS_PER_S
        t1 = t_ns / NS_PER_S
        n = self.substeps(t1 - t0)
        h = (t1 - t0) / n
        y = self.state
        inertia, inverse = self._inertia_rows, self._inverse_rows
        arc = None
        if orbit_end is not None:
            if self.orbit_sample is None:
                raise RuntimeError('advance(orbit_end=...) without an orbit sample at the start')
            arc = (t0, self.orbit_sample[1], self.orbit_sample[2], t1,
                   np.asarray(orbit_end[0], dtype=float), np.asarray(orbit_end[1], dtype=float))
        for index in range(n):
            start = t0 + index * h
            # b_O (and Omega) at the RK4 stage times start, start + h/2, start + h: they do not
            # depend on the attitude state
            times = np.array([start, start + 0.5 * h, start + h])
            if arc is None:
                stages, rates = self.field.field(times).tolist(), [self.rate] * 3
            else:
                r, v = hermite(times, *arc)
                stage_fields, stage_rates = orbit_field(times, r, v, self.orbit)
                stages, rates = stage_fields.tolist(), stage_rates.tolist()
            fields = {start: (stages[0], rates[0]), start + 0.5 * h: (stages[1], rates[1]),
                      start + h: (stages[2], rates[2])}

            def rhs(time, state):
                b_orbit, rate = fields[time]
                return np.array(scalar_derivative(state.tolist(), m, b_orbit, inertia,
                                                  inverse, rate))

            y = rb.rk4_step(rhs, start, y, h)
            y[3:7] /= np.sqrt(np.sum(y[3:7] ** 2))
        if not np.all(np.isfinite(y)):
            raise FloatingPointError(f'non-finite attitude state after integrating to {t1} s')
        self.state = y
        self.t_ns = int(t_ns)
        self.substeps_taken += n
        if arc is not None:
            self.orbit_sample = (t1, arc[4], arc[5])


def hermite(t, t0, r0, v0, t1, r1, v1):
    """Cubic Hermite position (..., 3) m and velocity (..., 3) m/s at times t (s) between the
    orbit states (r0, v0) at t0 and (r1, v1) at t1 (ECI). Its error on a circular orbit is about
    r (Omega dt)^4 / 384: 3e-11 m for 0.2 s on the paper's orbit."""
    dt = t1 - t0
    s = ((np.asarray(t, dtype=float) - t0) / dt)[..., None]
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    d00, d10 = (6 * s**2 - 6 * s) / dt, 3 * s**2 - 4 * s + 1
    d01, d11 = (-6 * s**2 + 6 * s) / dt, 3 * s**2 - 2 * s
    position = h00 * r0 + h10 * dt * v0 + h01 * r1 + h11 * dt * v1
    velocity = d00 * r0 + d10 * v0 + d01 * r1 + d11 * v1
    return position, velocity


def orbit_field(t, position_eci, velocity_eci, orbit: OrbitConfig):
    """(b_O (..., 3) T, Omega (...,) rad/s) at ECI positions/velocities and times t (s): the same
    Earth-fixed tilted dipole as Eq. (5) (``gnc_core.attitude.field.field_eci``, right ascension
    of its pole beta_m - pi/2 + earth_rate t) in the orbit frame of (r, v)
    (``orbit_frame_from_eci``), and the orbit frame's rate |r x v| / r^2 about -y_O (its
    rotation about x_O, from out-of-plane forces, is neglected: ~1e-7 rad/s for J2)."""
    r = np.asarray(position_eci, dtype=float)
    v = np.asarray(velocity_eci, dtype=float)
    frame = geomag.orbit_frame_from_eci(r, v)
    b_eci = geomag.field_eci(r, t, orbit.beta_m_rad, orbit.model)
    b_orbit = np.einsum('...ij,...j->...i', frame, b_eci)
    rate = np.linalg.norm(np.cross(r, v), axis=-1) / np.sum(r * r, axis=-1)
    return b_orbit, rate


def scalar_derivative(y, m, b_orbit, inertia, inverse, orbit_rate) -> list[float]:
    """d[omega, Q]/dt (7 floats) of one spacecraft: Eqs. (3), (4), (6), (7) on Python floats.

    ``y``: [w1, w2, w3 (rad/s, absolute, body), q1, q2, q3, q4 (Q_BO, scalar last)]; ``m``: dipole
    (A m^2, body); ``b_orbit``: field in the orbit frame (T); ``inertia``, ``inverse``: 3x3 row
    tuples (kg m^2 and its inverse); ``orbit_rate``: Omega (rad/s) of the orbit frame.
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


def safe_dipole(dipole, max_dipole: float, mode: str = 'clip'):
    """(dipole to apply (3,), rejected, saturated axes (3,)) for an incoming command.

    NaN/inf: rejected, zero dipole. Over the coil limit: saturated per ``mode`` (``clip``: each
    coil on its own, as real coils saturate; ``scale``: direction kept). ``gnc_core``'s
    ``laws.safe_command`` does the work.
    """
    applied, rejected, saturated = laws.safe_command(np.asarray(dipole, dtype=float), max_dipole, mode)
    return applied, bool(rejected), saturated
