"""Fused closed-loop right-hand side for the batch detumbling simulation (internal to simulate.py).

The same equations as the validated modules, written out on a structure-of-arrays state ``y`` of
shape (8, N): rows ``w1 w2 w3`` (absolute body rate, rad/s), ``q1 q2 q3 q4`` (orbit->body
quaternion, scalar last), ``E`` (running integral of sum|m_i|, A m^2 s). Writing it out removes
most of numpy's per-call overhead (the batch is small next to it); a test checks it against the
composition of :mod:`gnc_core.attitude.quaternion`, ``rigid_body``, ``field`` and
:mod:`gnc_core.detumble.laws` to round-off.

- Field: Eq. (5) expanded (see ``CircularOrbitField``), with the sines and cosines of
  ``u0 + Omega t`` and ``beta'_0 + omega_e t`` formed by angle addition from per-member constants;
  or, when ``orbit_field`` is set (an object with ``field(t)`` and ``field_rate(t)`` returning
  (N, 3) in the orbit frame, e.g. ``gnc_core.attitude.igrf.IgrfCircularOrbitField``), that field.
- Dynamics: Euler (3) for principal axes, torque (4), kinematics (6)-(7).
- Laws: rate feedback (14), standard B-dot, modified B-dot (15); saturation clip or scale.

Speed (issue 11): every operation is one numpy call on a contiguous (3, N) (or (2, N), (4, N))
block written into a preallocated buffer given as a positional ``out`` (numpy parses an ``out=``
keyword at about 0.6 us a call), instead of three calls on (N,) rows with a fresh array each:
numpy's cost per call (about 1 us) dominates a batch of 1000, and a (3, N) call costs about what
an (N,) one does (``np.maximum`` / ``np.minimum`` keep ``out=``: a positional one is deprecated).
Cross products a x b are ``A[1:4] * B[2:5] - A[2:5] * B[1:4]`` on "extended" (5, N) copies
``(a1, a2, a3, a1, a2)``. The orbit-frame field depends on t alone and is kept for the last few
times (RK4's two mid-point stages share a time, and a step's last stage is the next step's first). Each floating-point operation and its order is the one of the plain
component formulas (the comments give them), so the results are the same bit for bit
(tests/test_detumble_simulate.py compares the derivative with those formulas with
``np.array_equal``, and the kernel with the module composition to round-off).
"""

from __future__ import annotations

import math

import numpy as np

FIELD_CACHE = 4   # orbit-frame field values kept (by exact time)


class _Work:
    """Preallocated buffers and their views for a batch of n (internal)."""

    def __init__(self, n: int) -> None:
        self.n = n
        e = np.empty
        self.we, self.qe = e((5, n)), e((5, n))                       # (w1 w2 w3 w1 w2), (q1 q2 q3 q1 q2)
        self.be, self.de = e((5, n)), e((5, n))                       # body field, body field rate (extended)
        self.me, self.re = e((5, n)), e((5, n))                       # dipole, relative rate (extended)
        self.sq = e((4, n))                                           # q_i^2
        self.diff, self.scale, self.tq4 = e(n), e(n), e(n)            # q4^2 - q1^2, rotation's q4^2 - q.q, 2 q4
        self.dot, self.norm2, self.gain_scale, self.total = e(n), e(n), e(n), e(n)
        self.v3, self.t3, self.u3 = e((3, n)), e((3, n)), e((3, n))
        self.pa, self.pb = e((2, n)), e((2, n))
        # views, made once (a slice costs ~0.3 us)
        self.we_head, self.we_tail = self.we[0:3], self.we[3:5]
        self.we_1, self.we_2 = self.we[1:4], self.we[2:5]
        self.qe_head, self.qe_tail = self.qe[0:3], self.qe[3:5]
        self.qe_1, self.qe_2, self.qe_31 = self.qe[1:4], self.qe[2:5], self.qe[2:4]
        self.views = {}
        for name in ('be', 'de', 'me', 're'):
            buffer = getattr(self, name)
            self.views[name] = (buffer[0:3], buffer[3:5], buffer[0:2], buffer[1:4], buffer[2:5])

    def extend(self, name: str):
        """Copy rows 0-1 of the extended buffer ``name`` into rows 3-4."""
        head, tail, first2 = self.views[name][:3]
        tail[...] = first2


class ClosedLoop:
    """Per-batch constants and the fused right-hand side; all arrays are (N,) unless noted."""

    orbit_field = None  # None: Eq. (5); else b_O(t), db_O/dt(t) from orbit_field.field / .field_rate

    def __init__(self, *, moments, orbit_rate, radius_field, inclination, beta0, arg_lat0, tilt, earth_rate,
                 law, gain, bdot_gain, max_dipole, saturation):
        self.j1, self.j2, self.j3 = (float(x) for x in moments)
        self.orbit_rate = float(orbit_rate)
        self.b0 = float(radius_field)
        arg_lat0, beta0, inclination = (np.atleast_1d(x).astype(float) for x in
                                        np.broadcast_arrays(arg_lat0, beta0, inclination))
        sin_a0, cos_a0 = np.sin(arg_lat0), np.cos(arg_lat0)
        sin_beta0, cos_beta0 = np.sin(beta0), np.cos(beta0)
        sin_i, cos_i = np.sin(inclination), np.cos(inclination)
        self.sin_g, cos_g = math.sin(tilt), math.cos(tilt)
        self.ci_cg, self.si_sg = cos_i * cos_g, sin_i * self.sin_g
        self.si_cg, self.ci_sg = sin_i * cos_g, cos_i * self.sin_g
        # angle addition as one call per pair: [cu, su] = [cos a0, sin a0] c - [sin a0, -cos a0] s
        # (x - (-y) s is x + y s exactly), the same for [cb, sb] with beta0
        self.orbit_cs, self.orbit_sc = np.stack([cos_a0, sin_a0]), np.stack([sin_a0, -cos_a0])
        self.earth_cs, self.earth_sc = np.stack([cos_beta0, sin_beta0]), np.stack([sin_beta0, -cos_beta0])
        self.earth_rate = float(earth_rate)
        self.law, self.saturation = law, saturation
        self.gain, self.bdot_gain = np.asarray(gain, dtype=float), np.asarray(bdot_gain, dtype=float)
        self.neg_gain, self.neg_bdot_gain = -self.gain, -self.bdot_gain
        self.max_dipole = float(max_dipole)
        self.clip_low, self.clip_high = np.float64(-self.max_dipole), np.float64(self.max_dipole)
        self._work_n: _Work | None = None
        self._fields: dict = {}
        self._field_rates: dict = {}

    # --- buffers -----------------------------------------------------------------------------
    def _work(self, n: int) -> _Work:
        work = self._work_n
        if work is None or work.n != n:
            work = self._work_n = _Work(n)
            j = (self.j1, self.j2, self.j3)
            # Euler's (j2 - j3, j3 - j1, j1 - j2) and j_i, relative rate's (2 Omega, Omega, 2 Omega),
            # as full (3, n) arrays (a (3, 1) column broadcast costs twice a plain call)
            self.inertia_terms = np.repeat(np.array([[j[1] - j[2]], [j[2] - j[0]], [j[0] - j[1]]]), n, axis=1)
            self.inertia_rows = np.repeat(np.array([[j[0]], [j[1]], [j[2]]]), n, axis=1)
            rate = self.orbit_rate
            self.rate_rows = np.repeat(np.array([[rate * 2.0], [rate], [rate * 2.0]]), n, axis=1)
        return work

    # --- field (orbit frame, extended (5, N) arrays; read-only) -------------------------------
    def _field_terms(self, t):
        """(cu, su, cb, sb) as a (4, N) array, c_term = sin xi cos eta, s_term = sin xi sin eta."""
        c_orbit, s_orbit = math.cos(self.orbit_rate * t), math.sin(self.orbit_rate * t)
        c_earth, s_earth = math.cos(self.earth_rate * t), math.sin(self.earth_rate * t)
        n = self.orbit_cs.shape[1]
        angles = np.empty((4, n))
        orbit, earth = angles[0:2], angles[2:4]
        np.multiply(self.orbit_cs, c_orbit, orbit)                    # cu = cos a0 c - sin a0 s
        np.subtract(orbit, self.orbit_sc * s_orbit, orbit)            # su = sin a0 c + cos a0 s
        np.multiply(self.earth_cs, c_earth, earth)                    # cb, sb the same with beta0
        np.subtract(earth, self.earth_sc * s_earth, earth)
        c_term = self.si_cg - self.ci_sg * angles[2]                  # sin xi cos eta
        s_term = -self.sin_g * angles[3]                              # sin xi sin eta
        return angles, c_term, s_term

    def _cached(self, cache: dict, t, method: str, dipole) -> np.ndarray:
        """The orbit-frame vector ``method`` ('field' or 'field_rate') at t, extended (5, N): from
        ``orbit_field`` if set, else Eq. (5) by ``dipole(t)``; kept for the last FIELD_CACHE times."""
        cached = cache.get(t)
        if cached is not None:
            return cached
        if self.orbit_field is not None:
            value = np.asarray(getattr(self.orbit_field, method)(t), dtype=float)
            out = np.empty((5, value.shape[0]))
            out[0:3] = value.T
        else:
            out = dipole(t)
        out[3:5] = out[0:2]
        cache[t] = out
        if len(cache) > FIELD_CACHE:
            del cache[next(iter(cache))]
        return out

    def _orbit_field(self, t) -> np.ndarray:
        return self._cached(self._fields, t, 'field', self._dipole_field)

    def _orbit_field_rate(self, t) -> np.ndarray:
        return self._cached(self._field_rates, t, 'field_rate', self._dipole_field_rate)

    def _dipole_field(self, t) -> np.ndarray:
        """b_O of Eq. (5) in rows 0-2 of a new (5, N) array (T)."""
        angles, c_term, s_term = self._field_terms(t)
        b0 = self.b0
        out = np.empty((5, angles.shape[1]))
        with_c = angles[0:2] * c_term                                 # cu c_term, su c_term
        with_s = angles[0:2] * s_term                                 # cu s_term, su s_term
        np.add(with_c[0], with_s[1], out[0])
        np.multiply(out[0], b0, out[0])                               # b0 (cu c + su s)
        np.multiply(self.si_sg, angles[2], out[1])
        np.add(out[1], self.ci_cg, out[1])
        np.multiply(out[1], -b0, out[1])                              # -b0 (ci cg + si sg cb)
        np.subtract(with_c[1], with_s[0], out[2])
        np.multiply(out[2], 2.0 * b0, out[2])                         # 2 b0 (su c - cu s)
        return out

    def _dipole_field_rate(self, t) -> np.ndarray:
        """d b_O/dt of Eq. (5) in rows 0-2 of a new (5, N) array (T/s)."""
        angles, c_term, s_term = self._field_terms(t)
        cu, su, cb, sb = angles
        we, rate, b0 = self.earth_rate, self.orbit_rate, self.b0
        c_dot = self.ci_sg * sb * we
        s_dot = -self.sin_g * cb * we
        cos_xi_dot = -self.si_sg * sb * we
        out = np.empty((5, angles.shape[1]))
        out[0] = b0 * (rate * (cu * s_term - su * c_term) + cu * c_dot + su * s_dot)
        out[1] = -b0 * cos_xi_dot
        out[2] = 2.0 * b0 * (rate * (cu * c_term + su * s_term) + su * c_dot - cu * s_dot)
        return out

    def field_orbit(self, t):
        """b_O components (3 arrays, T) at time t (s)."""
        b = self._orbit_field(t)
        return b[0].copy(), b[1].copy(), b[2].copy()

    def field_orbit_rate(self, t):
        """d b_O/dt components (3 arrays, T/s) at time t (s)."""
        rate = self._orbit_field_rate(t)
        return rate[0].copy(), rate[1].copy(), rate[2].copy()

    # --- state terms and rotations (into the buffers) -----------------------------------------
    def _prepare(self, y) -> _Work:
        """Extended copies of w and q, and the quaternion terms shared by the rotations and (7)."""
        work = self._work(y.shape[1])
        work.we_head[...] = y[0:3]
        work.we_tail[...] = y[0:2]
        work.qe_head[...] = y[3:6]
        work.qe_tail[...] = y[3:5]
        np.multiply(y[3:7], y[3:7], work.sq)                          # q1^2 q2^2 q3^2 q4^2
        np.subtract(work.sq[3], work.sq[0], work.diff)                # q4^2 - q1^2
        np.subtract(work.diff, work.sq[1], work.scale)
        np.subtract(work.scale, work.sq[2], work.scale)               # q4^2 - q1^2 - q2^2 - q3^2
        np.multiply(y[6], 2.0, work.tq4)                              # 2 q4
        return work

    def _rotate(self, work: _Work, y, v, name: str) -> None:
        """T_BO v = (q4^2 - q.q) v + 2 q (q.v) - 2 q4 (q x v) into the extended buffer ``name``."""
        head, _, _, one, two = work.views[name]
        q = work.qe_head
        np.multiply(q, v[0:3], work.t3)                               # q_i v_i
        np.add(work.t3[0], work.t3[1], work.dot)
        np.add(work.dot, work.t3[2], work.dot)
        np.multiply(work.dot, 2.0, work.dot)                          # 2 (q1 v1 + q2 v2 + q3 v3)
        np.multiply(work.scale, v[0:3], head)                         # scale v_i
        np.multiply(work.dot, q, work.t3)
        np.add(head, work.t3, head)                                   # + twice_dot q_i
        np.multiply(work.qe_1, v[2:5], work.u3)
        np.multiply(work.qe_2, v[1:4], work.t3)
        np.subtract(work.u3, work.t3, work.u3)                        # q x v: q2 v3 - q3 v2, ...
        np.multiply(work.u3, work.tq4, work.u3)
        np.subtract(head, work.u3, head)                              # - 2 q4 (q x v)
        work.extend(name)

    def _relative_rate(self, work: _Work, y) -> None:
        """Eq. (7): w_r = w - T_BO (0, -Omega, 0) into the extended buffer 're'."""
        head = work.views['re'][0]
        np.multiply(y[3:5], y[4:6], work.pa)                          # q1 q2, q2 q3
        np.multiply(work.qe_31, y[6], work.pb)                        # q3 q4, q1 q4
        np.add(work.pa[0], work.pb[0], head[0])                       # q1 q2 + q3 q4
        np.add(work.diff, work.sq[1], head[1])
        np.subtract(head[1], work.sq[2], head[1])                     # q4^2 - q1^2 + q2^2 - q3^2
        np.subtract(work.pa[1], work.pb[1], head[2])                  # q2 q3 - q1 q4
        np.multiply(head, self.rate_rows, head)                       # (2 Omega, Omega, 2 Omega) *
        np.add(head, work.we_head, head)                              # w +
        work.extend('re')

    def _control(self, t, y) -> _Work:
        """The saturated dipole into 'me' and the body field into 'be' at (t, y)."""
        work = self._prepare(y)
        self._rotate(work, y, self._orbit_field(t), 'be')
        b, _, _, b_1, b_2 = work.views['be']
        m = work.views['me'][0]
        np.multiply(b, b, work.t3)
        np.add(work.t3[0], work.t3[1], work.norm2)
        np.add(work.norm2, work.t3[2], work.norm2)                    # |b|^2
        if self.law == 'rate':
            np.divide(self.neg_gain, work.norm2, work.gain_scale)     # -k / |b|^2
            np.multiply(b_1, work.we_2, m)
            np.multiply(b_2, work.we_1, work.t3)
            np.subtract(m, work.t3, m)                                # b x w
            np.multiply(m, work.gain_scale, m)                        # m = -(k/|b|^2) b x w
        else:
            self._relative_rate(work, y)
            self._rotate(work, y, self._orbit_field_rate(t), 'de')
            d = work.views['de'][0]
            r_1, r_2 = work.views['re'][3:5]
            np.multiply(r_1, b_2, work.u3)
            np.multiply(r_2, b_1, work.t3)
            np.subtract(work.u3, work.t3, work.u3)                    # w_r x b_B
            np.subtract(d, work.u3, d)                                # db_B/dt = T_BO db_O/dt - w_r x b_B
            if self.law == 'bdot':
                np.multiply(self.neg_bdot_gain, d, m)                 # m = -K db/dt
            else:  # modified B-dot (15): -(k/|b|^2) (db/dt - b (b.db/dt)/|b|^2)
                np.multiply(b, d, work.t3)
                np.add(work.t3[0], work.t3[1], work.dot)
                np.add(work.dot, work.t3[2], work.dot)
                np.divide(work.dot, work.norm2, work.dot)             # radial = b.db/dt / |b|^2
                np.divide(self.neg_gain, work.norm2, work.gain_scale)
                np.multiply(b, work.dot, work.t3)
                np.subtract(d, work.t3, m)
                np.multiply(m, work.gain_scale, m)
        self._saturate(m, work)
        return work

    def _saturate(self, m, work: _Work) -> None:
        limit = self.max_dipole
        if self.saturation == 'clip':
            np.maximum(m, self.clip_low, out=m)                       # numpy scalars: a Python float
            np.minimum(m, self.clip_high, out=m)                      # costs a conversion per call
            return
        np.abs(m, work.t3)
        peak = np.maximum(work.t3[0], work.t3[1])
        np.maximum(peak, work.t3[2], out=peak)
        np.maximum(peak, 1e-300, out=peak)
        np.divide(limit, peak, peak)
        np.minimum(1.0, peak, out=peak)                                   # min(1, limit / max_i |m_i|)
        np.multiply(m, peak, m)

    # --- public helpers ----------------------------------------------------------------------
    def field_body(self, t, y):
        """b_B components (3 arrays, T) at (t, y)."""
        work = self._prepare(y)
        self._rotate(work, y, self._orbit_field(t), 'be')
        b = work.views['be'][0]
        return b[0].copy(), b[1].copy(), b[2].copy()

    def command(self, t, y):
        """(saturated dipole (3 arrays, A m^2), field in body axes (3 arrays, T)) at (t, y)."""
        work = self._control(t, y)
        m, b = work.views['me'][0], work.views['be'][0]
        return (m[0].copy(), m[1].copy(), m[2].copy()), (b[0].copy(), b[1].copy(), b[2].copy())

    def saturate(self, m):
        """The saturated dipole (3 arrays, A m^2) of a dipole (3 arrays)."""
        out = np.array(np.stack(np.broadcast_arrays(*m)), dtype=float)
        self._saturate(out, self._work(out.shape[1]))
        return out[0], out[1], out[2]

    # --- right-hand side ---------------------------------------------------------------------
    def derivative(self, t, y, held=None, peak=None, out=None):
        """dy/dt (8, N), into ``out`` if given. ``held``: a zero-order-held dipole (3 arrays) or None
        for continuous control, in which case ``peak`` (N,) is raised to the largest sum|m_i|
        evaluated."""
        if out is None:
            out = np.empty_like(y)
        if held is None:
            work = self._control(t, y)
            m_head = work.views['me'][0]
        else:
            work = self._prepare(y)
            self._rotate(work, y, self._orbit_field(t), 'be')
            m_head = work.views['me'][0]
            for index in range(3):
                m_head[index] = held[index]
        work.extend('me')
        _, _, _, m_1, m_2 = work.views['me']
        _, _, _, b_1, b_2 = work.views['be']
        np.abs(m_head, work.t3)
        np.add(work.t3[0], work.t3[1], out[7])
        np.add(out[7], work.t3[2], out[7])                            # sum |m_i|
        if held is None:
            np.maximum(peak, out[7], out=peak)
        # Euler (3) in principal axes with M = m x b (4): ((m x b)_i + (j_j - j_k) w_j w_k) / j_i
        np.multiply(m_1, b_2, work.u3)
        np.multiply(m_2, b_1, work.t3)
        np.subtract(work.u3, work.t3, work.u3)                        # m2 b3 - m3 b2, ...
        np.multiply(self.inertia_terms, work.we_1, work.t3)
        np.multiply(work.t3, work.we_2, work.t3)                      # (j2 - j3) w2 w3, ...
        np.add(work.u3, work.t3, work.u3)
        np.divide(work.u3, self.inertia_rows, out[0:3])
        # kinematics (6) with the relative rate (7)
        if held is None and self.law != 'rate':
            pass                                                      # 're' already holds w_r of this y
        else:
            self._relative_rate(work, y)
        r = work.views['re'][0]
        _, _, _, r_1, r_2 = work.views['re']
        np.multiply(r_1, work.qe_2, work.u3)
        np.multiply(r_2, work.qe_1, work.t3)
        np.subtract(work.u3, work.t3, work.u3)                        # r x q: r2 q3 - r3 q2, ...
        np.multiply(y[6], r, work.t3)                                 # q4 r_i
        np.subtract(work.t3, work.u3, out[3:6])
        np.multiply(out[3:6], 0.5, out[3:6])                          # 0.5 (q4 r - r x q)
        np.multiply(r, work.qe_head, work.t3)
        np.add(work.t3[0], work.t3[1], out[6])
        np.add(out[6], work.t3[2], out[6])
        np.multiply(out[6], -0.5, out[6])                             # -0.5 (r . q)
        return out
