"""Attitude plant on a circular orbit, for a node that advances it between dipole commands.

Rigid body (3)-(7) of Avanzini & Giulietti (JGCD 2012) in the tilted-dipole field (5), with a
dipole held constant over each :meth:`AttitudePlant.advance` (zero-order hold). It uses the same
RK4 step rule as :func:`gnc_core.detumble.simulate.simulate` with a control period (the hold
interval divided into ``ceil(interval / min(max_step, step_angle / max|w|))`` equal steps, the
quaternion rescaled after each), so a node built on it reproduces the batch simulation to
round-off. Batched over N spacecraft; SI units; frames as in :mod:`gnc_core.attitude.field`.
"""

from __future__ import annotations

import math

import numpy as np

from . import field as geomag
from . import quaternion as quat
from . import rigid_body as rb
from .checks import finite_array, positive_array


class AttitudePlant:
    """State [w_B (rad/s, absolute), Q_BO] of N spacecraft and the time t (s) since the start.

    ``moments`` principal inertia (3,) kg m^2; orbit ``radius`` (m), ``period`` (s),
    ``inclination``, ``raan``, ``beta_m``, ``arg_lat0`` (rad, scalar or (N,), as in
    :class:`gnc_core.attitude.field.CircularOrbitField`); ``neglect_field_rotation`` freezes b_O and
    makes the orbit frame inertial (the paper's case A*). ``step_angle`` (rad) and ``max_step`` (s)
    set the integration step.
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
        step = min(self.max_step, self.step_angle / max(fastest, 1e-30), interval)
        substeps = max(1, math.ceil(interval / step - 1e-9))
        h = interval / substeps

        def derivative(t, state):
            torque = rb.magnetic_torque(dipole, self.field_body(t, state))
            return rb.state_derivative(state, torque, self.inertia, self.inertia_inverse, self.orbit_rate)

        state, t0 = self.state, self.t
        for index in range(substeps):
            state = rb.normalize_state(rb.rk4_step(derivative, t0 + index * h, state, h))
        self.state, self.t = state, t0 + interval
