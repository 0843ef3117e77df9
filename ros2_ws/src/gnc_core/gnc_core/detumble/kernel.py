"""Fused closed-loop right-hand side for the batch detumbling simulation (internal to simulate.py).

The same equations as the validated modules, written component by component on a
structure-of-arrays state ``y`` of shape (8, N): rows ``w1 w2 w3`` (absolute body rate, rad/s),
``q1 q2 q3 q4`` (orbit->body quaternion, scalar last), ``E`` (running integral of sum|m_i|, A m^2 s).
Writing it out removes most of numpy's per-call overhead (the batch is small next to it); a test
checks it against the composition of :mod:`gnc_core.attitude.quaternion`, ``rigid_body``,
``field`` and :mod:`gnc_core.detumble.laws` to round-off.

- Field: Eq. (5) expanded (see ``CircularOrbitField``), with the sines and cosines of
  ``u0 + Omega t`` and ``beta'_0 + omega_e t`` formed by angle addition from per-member constants;
  or, when ``orbit_field`` is set (an object with ``field(t)`` and ``field_rate(t)`` returning
  (N, 3) in the orbit frame, e.g. ``gnc_core.attitude.igrf.IgrfCircularOrbitField``), that field.
- Dynamics: Euler (3) for principal axes, torque (4), kinematics (6)-(7).
- Laws: rate feedback (14), standard B-dot, modified B-dot (15); saturation clip or scale.
"""

from __future__ import annotations

import math

import numpy as np


class ClosedLoop:
    """Per-batch constants and the fused right-hand side; all arrays are (N,) unless noted."""

    orbit_field = None  # None: Eq. (5); else b_O(t), db_O/dt(t) from orbit_field.field / .field_rate

    def __init__(self, *, moments, orbit_rate, radius_field, inclination, beta0, arg_lat0, tilt, earth_rate,
                 law, gain, bdot_gain, max_dipole, saturation):
        self.j1, self.j2, self.j3 = (float(x) for x in moments)
        self.orbit_rate = float(orbit_rate)
        self.b0 = float(radius_field)
        self.sin_a0, self.cos_a0 = np.sin(arg_lat0), np.cos(arg_lat0)
        self.sin_beta0, self.cos_beta0 = np.sin(beta0), np.cos(beta0)
        sin_i, cos_i = np.sin(inclination), np.cos(inclination)
        self.sin_g, cos_g = math.sin(tilt), math.cos(tilt)
        self.ci_cg, self.si_sg = cos_i * cos_g, sin_i * self.sin_g
        self.si_cg, self.ci_sg = sin_i * cos_g, cos_i * self.sin_g
        self.earth_rate = float(earth_rate)
        self.law, self.saturation = law, saturation
        self.gain, self.bdot_gain = np.asarray(gain, dtype=float), np.asarray(bdot_gain, dtype=float)
        self.max_dipole = float(max_dipole)

    # --- field -----------------------------------------------------------------------------
    def _field_terms(self, t):
        c_orbit, s_orbit = math.cos(self.orbit_rate * t), math.sin(self.orbit_rate * t)
        cu = self.cos_a0 * c_orbit - self.sin_a0 * s_orbit
        su = self.sin_a0 * c_orbit + self.cos_a0 * s_orbit
        c_earth, s_earth = math.cos(self.earth_rate * t), math.sin(self.earth_rate * t)
        cb = self.cos_beta0 * c_earth - self.sin_beta0 * s_earth
        sb = self.sin_beta0 * c_earth + self.cos_beta0 * s_earth
        c_term = self.si_cg - self.ci_sg * cb  # sin xi cos eta
        s_term = -self.sin_g * sb  # sin xi sin eta
        return cu, su, cb, sb, c_term, s_term

    def field_orbit(self, t):
        """b_O components (3 arrays, T) at time t (s)."""
        if self.orbit_field is not None:
            b = self.orbit_field.field(t)
            return b[..., 0], b[..., 1], b[..., 2]
        cu, su, cb, _, c_term, s_term = self._field_terms(t)
        b0 = self.b0
        return (b0 * (cu * c_term + su * s_term), -b0 * (self.ci_cg + self.si_sg * cb),
                2.0 * b0 * (su * c_term - cu * s_term))

    def field_orbit_rate(self, t):
        """d b_O/dt components (3 arrays, T/s) at time t (s)."""
        if self.orbit_field is not None:
            rate = self.orbit_field.field_rate(t)
            return rate[..., 0], rate[..., 1], rate[..., 2]
        cu, su, cb, sb, c_term, s_term = self._field_terms(t)
        we, rate, b0 = self.earth_rate, self.orbit_rate, self.b0
        c_dot = self.ci_sg * sb * we
        s_dot = -self.sin_g * cb * we
        cos_xi_dot = -self.si_sg * sb * we
        return (b0 * (rate * (cu * s_term - su * c_term) + cu * c_dot + su * s_dot), -b0 * cos_xi_dot,
                2.0 * b0 * (rate * (cu * c_term + su * s_term) + su * c_dot - cu * s_dot))

    # --- kinematics helpers ------------------------------------------------------------------
    @staticmethod
    def rotate(y, v):
        """T_BO v for the quaternion rows of y: (q4^2 - q.q) v + 2 q (q.v) - 2 q4 (q x v)."""
        q1, q2, q3, q4 = y[3], y[4], y[5], y[6]
        v1, v2, v3 = v
        scale = q4 * q4 - q1 * q1 - q2 * q2 - q3 * q3
        twice_dot = 2.0 * (q1 * v1 + q2 * v2 + q3 * v3)
        twice_q4 = 2.0 * q4
        return (scale * v1 + twice_dot * q1 - twice_q4 * (q2 * v3 - q3 * v2),
                scale * v2 + twice_dot * q2 - twice_q4 * (q3 * v1 - q1 * v3),
                scale * v3 + twice_dot * q3 - twice_q4 * (q1 * v2 - q2 * v1))

    def relative_rate(self, y):
        """Eq. (7): w - T_BO (0, -Omega, 0) = w + Omega * (second column of T_BO)."""
        q1, q2, q3, q4 = y[3], y[4], y[5], y[6]
        rate = self.orbit_rate
        return (y[0] + rate * 2.0 * (q1 * q2 + q3 * q4),
                y[1] + rate * (q4 * q4 - q1 * q1 + q2 * q2 - q3 * q3),
                y[2] + rate * 2.0 * (q2 * q3 - q1 * q4))

    # --- control -----------------------------------------------------------------------------
    def field_body(self, t, y):
        return self.rotate(y, self.field_orbit(t))

    def command(self, t, y):
        """(saturated dipole (3 arrays, A m^2), field in body axes (3 arrays, T)) at (t, y)."""
        b1, b2, b3 = self.field_body(t, y)
        norm2 = b1 * b1 + b2 * b2 + b3 * b3
        if self.law == 'rate':
            w1, w2, w3 = y[0], y[1], y[2]
            scale = -self.gain / norm2  # m = -(k/|b|^2) b x w
            m = (scale * (b2 * w3 - b3 * w2), scale * (b3 * w1 - b1 * w3), scale * (b1 * w2 - b2 * w1))
        else:
            r1, r2, r3 = self.relative_rate(y)
            d1, d2, d3 = self.rotate(y, self.field_orbit_rate(t))
            # db_B/dt = T_BO db_O/dt - w_r x b_B
            d1, d2, d3 = d1 - (r2 * b3 - r3 * b2), d2 - (r3 * b1 - r1 * b3), d3 - (r1 * b2 - r2 * b1)
            if self.law == 'bdot':
                k = -self.bdot_gain
                m = (k * d1, k * d2, k * d3)
            else:  # modified B-dot (15): -(k/|b|^2) (db/dt - b (b.db/dt)/|b|^2)
                radial = (b1 * d1 + b2 * d2 + b3 * d3) / norm2
                scale = -self.gain / norm2
                m = (scale * (d1 - b1 * radial), scale * (d2 - b2 * radial), scale * (d3 - b3 * radial))
        return self.saturate(m), (b1, b2, b3)

    def saturate(self, m):
        limit = self.max_dipole
        if self.saturation == 'clip':
            return tuple(np.minimum(np.maximum(component, -limit), limit) for component in m)
        peak = np.maximum(np.maximum(np.abs(m[0]), np.abs(m[1])), np.abs(m[2]))
        factor = np.minimum(1.0, limit / np.maximum(peak, 1e-300))
        return m[0] * factor, m[1] * factor, m[2] * factor

    # --- right-hand side ---------------------------------------------------------------------
    def derivative(self, t, y, held=None, peak=None):
        """dy/dt (8, N). ``held``: a zero-order-held dipole (3 arrays) or None for continuous control,
        in which case ``peak`` (N,) is raised to the largest sum|m_i| evaluated."""
        if held is None:
            m, b = self.command(t, y)
            total = np.abs(m[0]) + np.abs(m[1]) + np.abs(m[2])
            np.maximum(peak, total, out=peak)
        else:
            m, b = held, self.field_body(t, y)
            total = np.abs(m[0]) + np.abs(m[1]) + np.abs(m[2])
        m1, m2, m3 = m
        b1, b2, b3 = b
        w1, w2, w3 = y[0], y[1], y[2]
        q1, q2, q3, q4 = y[3], y[4], y[5], y[6]
        out = np.empty_like(y)
        # Euler (3) in principal axes with M = m x b (4)
        out[0] = ((m2 * b3 - m3 * b2) + (self.j2 - self.j3) * w2 * w3) / self.j1
        out[1] = ((m3 * b1 - m1 * b3) + (self.j3 - self.j1) * w3 * w1) / self.j2
        out[2] = ((m1 * b2 - m2 * b1) + (self.j1 - self.j2) * w1 * w2) / self.j3
        # kinematics (6) with the relative rate (7)
        r1, r2, r3 = self.relative_rate(y)
        out[3] = 0.5 * (q4 * r1 - (r2 * q3 - r3 * q2))
        out[4] = 0.5 * (q4 * r2 - (r3 * q1 - r1 * q3))
        out[5] = 0.5 * (q4 * r3 - (r1 * q2 - r2 * q1))
        out[6] = -0.5 * (r1 * q1 + r2 * q2 + r3 * q3)
        out[7] = total
        return out
