"""Attitude plant on a circular orbit, advanced between dipole commands (zero-order hold).

Rigid body (3)-(7) of Avanzini & Giulietti (JGCD 2012) in the tilted-dipole field (5), with a
dipole held constant over each advance. Both plants here use the step rule of
:func:`gnc_core.detumble.simulate.simulate` with a control period (:func:`substep_count`: the hold
interval divided into ``ceil(interval / min(max_step, step_angle / |w|max, interval))`` equal RK4
steps, the quaternion rescaled after each), so a node built on them reproduces the batch
simulation to round-off. SI units; frames as in :mod:`gnc_core.attitude.field`.

- :class:`AttitudePlant`: N spacecraft, numpy composition of :mod:`rigid_body`, time in float s.
- :class:`SpacecraftPlant`: ONE spacecraft for a node: time in integer ns (the lockstep clock's),
  the derivative and the RK4 step on Python floats (:func:`gnc_core.attitude.scalar.derivative`,
  :func:`~gnc_core.attitude.scalar.rk4_step`: numpy's per-call cost on 7 numbers dominated; the
  two plants agree to round-off, a test), the field of every distinct stage instant of a tick
  from one batched evaluation (:meth:`SpacecraftPlant._stage_fields`), and the
  orbit either the circular orbit of an :class:`OrbitConfig` (Eq. (5)) or sampled orbit states
  (r, v) in ECI from an orbit plant, joined by the cubic Hermite arc (:func:`hermite`,
  :func:`orbit_field`); between samples further apart than a tick, the states at the ticks are
  predicted from the last sample by two-body motion (:meth:`SpacecraftPlant.advance_on_orbit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..orbit.constants import STANDARD
from ..orbit.kepler import kepler_elements, kepler_propagate_elements
from . import field as geomag
from . import igrf as igrf_field
from . import quaternion as quat
from . import rigid_body as rb
from . import scalar
from .checks import finite_array, positive_array

# The paper's orbit: 650 km altitude, r_c = 7021 km, i.e. a mean Earth radius of 6371 km.
EARTH_RADIUS_M = 6371.0e3
NS_PER_S = 1_000_000_000


def inertia_tensor(values) -> np.ndarray:
    """Inertia (3, 3) kg m^2 in body axes from 3 principal moments or 9 row-major entries.

    Raises ValueError (finite, symmetric, positive definite, triangle inequality: the checks of
    :func:`gnc_core.attitude.rigid_body.validate_inertia`).
    """
    array = np.asarray(values, dtype=float)
    if array.shape == (3,):
        return rb.inertia_from_principal(array)
    if array.shape == (9,):
        return rb.validate_inertia(array.reshape(3, 3))
    raise ValueError(f'must be 3 principal moments or 9 row-major tensor entries, got {array.size} numbers')


def substep_count(interval: float, fastest: float, step_angle: float, max_step: float) -> int:
    """Equal RK4 sub-steps over ``interval`` (s) at the fastest rate |w| (rad/s): the step is
    ``min(max_step, step_angle / |w|, interval)`` (``step_angle`` 0: ``min(max_step, interval)``)."""
    h = max_step
    if step_angle > 0.0:
        h = min(h, step_angle / max(fastest, 1e-30))
    h = min(h, interval)
    return max(1, math.ceil(interval / h - 1e-9))


@dataclass(frozen=True)
class OrbitConfig:
    """Circular orbit and tilted dipole of the paper, every unstated angle explicit (SI, rad).

    ``beta_m``: right ascension at t = 0 of the geomagnetic equator's node on the equator;
    ``raan``: the orbit's node; ``arg_lat0``: initial orbit phase from the node (argument of
    latitude); see ``gnc_core.attitude.field``. ``neglect_field_rotation``: the paper's case A*
    (b_O frozen at its t = 0 value, orbit frame taken as inertial). ``igrf``: None for the tilted
    dipole ``model`` (Eq. (5)), or an :class:`gnc_core.attitude.igrf.IgrfModel` whose field
    replaces it (``beta_m`` then unused: the Earth's orientation is the model's Earth angle;
    ``model`` still serves the controller's gain design, :meth:`xi_m`).
    """

    radius_m: float
    period_s: float
    inclination_rad: float
    raan_rad: float
    beta_m_rad: float
    arg_lat0_rad: float
    model: geomag.DipoleModel
    neglect_field_rotation: bool = False
    igrf: igrf_field.IgrfModel | None = None

    def __post_init__(self):
        if self.igrf is not None and self.neglect_field_rotation:
            raise ValueError('neglect_field_rotation (case A*) is defined for the dipole field only')

    @property
    def orbit_rate(self) -> float:
        """Omega (rad/s) of the orbit (the gain (30) uses it also when the field is frozen)."""
        return 2.0 * math.pi / self.period_s

    @property
    def dynamics_rate(self) -> float:
        """Rate (rad/s) of the orbit frame in the kinematics (7): 0 for case A*."""
        return 0.0 if self.neglect_field_rotation else self.orbit_rate

    def field_model(self) -> geomag.CircularOrbitField | igrf_field.IgrfCircularOrbitField:
        """Eq. (5) on this orbit (frozen for case A*: no orbital motion, no Earth rotation), or the
        IGRF tabulated along it."""
        if self.igrf is not None:
            return igrf_field.IgrfCircularOrbitField(self.radius_m, self.orbit_rate, self.inclination_rad,
                                                     self.raan_rad, self.arg_lat0_rad, model=self.igrf)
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
            **({'field_model': 'dipole'} if self.igrf is None else self.igrf.as_dict()),
        }


class AttitudePlant:
    """State [w_B (rad/s, absolute), Q_BO] of N spacecraft and the time t (s) since the start.

    ``moments`` principal inertia (3,) kg m^2 (a full tensor: :class:`SpacecraftPlant`); orbit
    ``radius`` (m), ``period`` (s), ``inclination``, ``raan``, ``beta_m``, ``arg_lat0`` (rad,
    scalar or (N,), as in :class:`gnc_core.attitude.field.CircularOrbitField`);
    ``neglect_field_rotation`` freezes b_O and makes the orbit frame inertial (the paper's case A*).
    ``step_angle`` (rad) and ``max_step`` (s) set the integration step.
    """

    def __init__(self, omega0, q0, moments, *, radius, period, inclination, raan=0.0, beta_m=0.0, arg_lat0=0.0,
                 dipole_model: geomag.DipoleModel = geomag.IGRF2020_DIPOLE, neglect_field_rotation=False,
                 step_angle=0.1, max_step=5.0):
        omega = np.atleast_2d(finite_array('omega0', omega0, last_dim=3))
        q = np.atleast_2d(quat.normalize(q0))
        if q.shape[0] != omega.shape[0] or omega.ndim != 2:
            raise ValueError(f'omega0 (N, 3) and q0 (N, 4) must have the same N, got {omega.shape}, {q.shape}')
        self.inertia = rb.inertia_from_principal(moments)
        self.inertia_inverse = np.linalg.inv(self.inertia)
        rate = 2.0 * math.pi / float(positive_array('period', period))
        model = dipole_model
        if neglect_field_rotation:
            rate, model = 0.0, geomag.DipoleModel(model.moment, model.tilt, 0.0)
        self.orbit_rate = rate
        self.orbit = geomag.CircularOrbitField(radius, rate, inclination, beta_m, raan, arg_lat0, model)
        self.step_angle = float(positive_array('step_angle', step_angle))
        self.max_step = float(positive_array('max_step', max_step))
        self.state = np.concatenate([omega, q], axis=-1)
        self.t = 0.0

    @property
    def omega_body(self) -> np.ndarray:
        return self.state[:, :3]

    @property
    def quaternion(self) -> np.ndarray:
        return self.state[:, 3:7]

    def field_body(self, t=None, state=None) -> np.ndarray:
        """b_B (N, 3) in T at time t (default now)."""
        t = self.t if t is None else t
        state = self.state if state is None else state
        return quat.rotate(state[:, 3:7], self.orbit.field(t))

    def field_body_rate(self) -> np.ndarray:
        """d b_B/dt (N, 3) in T/s now, as a perfect differentiating magnetometer would see it."""
        omega_rel = quat.relative_rate(self.omega_body, self.quaternion, self.orbit_rate)
        return geomag.field_body_rate(self.quaternion, omega_rel, self.field_body(), self.orbit.field_rate(self.t))

    def advance(self, interval: float, dipole_body) -> None:
        """Integrate over ``interval`` (s) with the dipole (N, 3) A m^2 held constant (zero-order hold)."""
        interval = float(positive_array('interval', interval))
        dipole = finite_array('dipole_body', dipole_body, last_dim=3)
        fastest = float(np.max(np.linalg.norm(self.omega_body, axis=-1)))
        substeps = substep_count(interval, fastest, self.step_angle, self.max_step)
        h = interval / substeps

        def derivative(t, state):
            torque = rb.magnetic_torque(dipole, self.field_body(t, state))
            return rb.state_derivative(state, torque, self.inertia, self.inertia_inverse, self.orbit_rate)

        state, t0 = self.state, self.t
        for index in range(substeps):
            state = rb.normalize_state(rb.rk4_step(derivative, t0 + index * h, state, h))
        self.state, self.t = state, t0 + interval


class SpacecraftPlant:
    """One rigid spacecraft on an orbit, advanced tick to tick (integer ns) with a held dipole.

    ``inertia``: 3 principal moments, 9 row-major entries or (3, 3) (kg m^2, body axes;
    :func:`inertia_tensor`);
    ``omega0`` (rad/s, absolute, body), ``q0`` (Q_BO, scalar last, normalised here); ``orbit``:
    the circular orbit and dipole (:class:`OrbitConfig`); ``step_angle`` (rad, 0 = fixed step
    ``max_step``) and ``max_step`` (s): :func:`substep_count`. State ``[omega_B, Q_BO]`` (7,).
    Call :meth:`start` with the first time, then :meth:`advance` to each next time. The orbit is
    Eq. (5) of ``orbit`` unless ``orbit_sample`` (t [s], r_eci [m], v_eci [m/s]) at ``t_ns`` is set
    and :meth:`advance` gets ``orbit_end``: then the field is the same Earth-fixed dipole at the
    ECI positions of the Hermite arc between the two samples (:func:`orbit_field`).
    An orbit plant that publishes less often than the ticks: :meth:`set_orbit_sample` at the
    start, then :meth:`advance_on_orbit` (its sample at a tick where there is one, else the
    two-body prediction from the last sample with ``orbit_mu`` [m^3/s^2]).
    """

    def __init__(self, inertia, omega0, q0, orbit: OrbitConfig, step_angle: float = 0.1,
                 max_step: float = 5.0, orbit_mu: float = STANDARD.mu) -> None:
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
        self._inertia_rows = scalar.rows(self.inertia)
        self._inverse_rows = scalar.rows(self.inertia_inverse)
        self.t_ns: int | None = None
        self.substeps_taken = 0
        # orbit from an orbit plant: (t [s], r_eci [m], v_eci [m/s]) at self.t_ns, else None
        self.orbit_sample: tuple[float, np.ndarray, np.ndarray] | None = None
        # the last state an orbit plant published (t [s], r_eci [m], v_eci [m/s]): the start of
        # the two-body prediction between its samples
        self.orbit_measured: tuple[float, np.ndarray, np.ndarray] | None = None
        self.orbit_mu = float(orbit_mu)
        self._orbit_elements = None     # (orbit_measured, its equinoctial elements): predict_orbit
        # (t [s], b_O [T]) at self.t_ns, from the last advance (field_body's published value)
        self._field_now: tuple[float, list[float]] | None = None

    # -- outputs -------------------------------------------------------------------------------
    def field_body(self, t_s: float, state: np.ndarray | None = None) -> np.ndarray:
        """b_B (T): the field in the orbit frame rotated into body axes by Q_BO. Orbit from the
        parameters: Eq. (5); from an orbit state (``self.orbit_sample``, at t_s): the dipole at
        that ECI position (:func:`orbit_field`)."""
        y = self.state if state is None else state
        if state is None and self._field_now is not None and self._field_now[0] == t_s:
            b_orbit = self._field_now[1]      # evaluated with the step (_stage_fields)
        elif self.orbit_sample is not None:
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
    def substeps(self, dt: float, y: np.ndarray | None = None) -> int:
        """Number of equal RK4 sub-steps over dt (s) from the state y (default now)."""
        y = self.state if y is None else y
        return substep_count(dt, scalar.norm3(y), self.step_angle, self.max_step)

    def start(self, t_ns: int) -> None:
        self.t_ns = int(t_ns)

    def set_orbit_sample(self, t_ns: int, position_eci, velocity_eci) -> None:
        """An orbit plant's state (m, m/s, ECI) at t_ns = self.t_ns (the start)."""
        sample = (t_ns / NS_PER_S, np.asarray(position_eci, dtype=float),
                  np.asarray(velocity_eci, dtype=float))
        self.orbit_sample = self.orbit_measured = sample

    def predict_orbit(self, t_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """(r, v) (m, m/s, ECI) at t_ns by two-body (Kepler) motion from the last orbit-plant
        sample. Its error is the neglected J2 (and any other force) acceleration a: about a dt^2 / 2,
        with a = 0.011-0.022 m/s^2 at 650 km: 5-11 mm after 1 s."""
        t0, r, v = self.orbit_measured
        cached = self._orbit_elements
        if cached is None or cached[0] is not self.orbit_measured:   # once per orbit-plant sample
            cached = self._orbit_elements = (self.orbit_measured,
                                             kepler_elements(np.concatenate([r, v]), self.orbit_mu))
        rv = kepler_propagate_elements(cached[1], t_ns / NS_PER_S - t0, self.orbit_mu)
        return rv[:3], rv[3:]

    def advance_on_orbit(self, t_ns: int, dipole, measured=None) -> None:
        """:meth:`advance` to t_ns with the orbit from an orbit plant: ``measured`` (r, v) is its
        state at t_ns if it published one there; else the state at t_ns is the two-body
        prediction from its last one. Between the tick states, the Hermite arc as always."""
        end = self.predict_orbit(t_ns) if measured is None else measured
        self.advance(t_ns, dipole, orbit_end=end)
        if measured is not None:
            self.orbit_measured = self.orbit_sample

    def advance(self, t_ns: int, dipole, orbit_end=None) -> None:
        """Integrate from self.t_ns to t_ns (integer ns) with the dipole held (A m^2, body).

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
        arc = None
        if orbit_end is not None:
            if self.orbit_sample is None:
                raise RuntimeError('advance(orbit_end=...) without an orbit sample at the start')
            arc = (t0, self.orbit_sample[1], self.orbit_sample[2], t1,
                   np.asarray(orbit_end[0], dtype=float), np.asarray(orbit_end[1], dtype=float))
        starts = [t0 + index * h for index in range(n)]
        stages, now = self._stage_fields(starts, h, t1, arc)
        inertia, inverse = self._inertia_rows, self._inverse_rows

        def rhs(time, state):
            b_orbit, rate = stages[time]
            return scalar.derivative(state, m, b_orbit, inertia, inverse, rate)

        y = self.state.tolist()
        for start in starts:
            y = scalar.normalized(scalar.rk4_step(rhs, start, y, h))
        if not all(math.isfinite(v) for v in y):
            raise FloatingPointError(f'non-finite attitude state after integrating to {t1} s')
        self.state = np.array(y)
        self.t_ns = int(t_ns)
        self.substeps_taken += n
        if arc is not None:
            self.orbit_sample = (t1, arc[4], arc[5])
        self._field_now = (t1, now)

    def _stage_fields(self, starts: list[float], h: float, t1: float, arc):
        """({t: (b_O (3 floats, T), Omega (rad/s))} at every RK4 stage time of the sub-steps
        starting at ``starts`` (s), step h (s); b_O at t1 (3 floats)), from ONE batched field
        evaluation: each distinct instant once (stage times shared by neighbouring sub-steps
        included), and the orbit sample at t1 itself (not the arc) for the published field."""
        times = list(dict.fromkeys(t for start in starts for t in (start, start + 0.5 * h, start + h)))
        if arc is None:
            fields = self.field.field(np.array(times + [t1])).tolist()
            rates = [self.rate] * len(times)
        else:
            r, v = hermite(np.array(times), *arc)
            b, rate = orbit_field(np.array(times + [t1]), np.vstack([r, arc[4]]),
                                  np.vstack([v, arc[5]]), self.orbit)
            fields, rates = b.tolist(), rate.tolist()
        return dict(zip(times, zip(fields, rates))), fields[-1]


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
    rotation about x_O, from out-of-plane forces, is neglected: ~1e-7 rad/s for J2). With
    ``orbit.igrf`` the field is the IGRF at those positions instead (``igrf.orbit_frame_field``
    with gnc_core's own evaluation of the expansion, ~0.2 ms a call, not ppigrf's ~10 ms)."""
    r = np.asarray(position_eci, dtype=float)
    v = np.asarray(velocity_eci, dtype=float)
    if orbit.igrf is not None:       # the IGRF at those positions, all of them in one batch
        b_orbit = igrf_field.orbit_frame_field(orbit.igrf, np.asarray(t, dtype=float), r, v,
                                               method='expansion')
    else:
        frame = geomag.orbit_frame_from_eci(r, v)
        b_eci = geomag.field_eci(r, t, orbit.beta_m_rad, orbit.model)
        b_orbit = np.einsum('...ij,...j->...i', frame, b_eci)
    rate = np.linalg.norm(np.cross(r, v), axis=-1) / np.sum(r * r, axis=-1)
    return b_orbit, rate
