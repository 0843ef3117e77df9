"""IGRF-14 geomagnetic field (the maintained ``ppigrf`` package) in ECI, beside the tilted dipole of
:mod:`gnc_core.attitude.field`; batched over positions, no rclpy.

Frames. ECI as in :mod:`gnc_core.attitude.field` (x to the vernal equinox, z to the north pole);
ECEF: x to the Greenwich meridian, z to the north pole. ECEF = R_z(theta(t)) ECI with the
Earth angle ``theta(t) = theta_0 + earth_rate * t``: the same uniform rotation about z at
``earth_rate`` (default 7.2921150e-5 rad/s, IERS) as the dipole of ``field.py``, whose pole has the
right ascension ``beta_m - pi/2 + earth_rate t``. ``theta_0`` defaults to the Greenwich mean
sidereal time of the epoch (IAU 1982, :func:`gmst`, UT1 taken as UTC).

Why that Earth angle is good enough. Precession since J2000 (0.35 deg by 2025), nutation
(< 0.005 deg), UT1 - UTC (< 0.9 s, 0.004 deg) and polar motion (< 1e-4 deg) are neglected: they turn
the field pattern about z by at most ~0.36 deg. Measured along case B's orbit (7021 km, 65 deg,
2 orbits from 2025-01-01): 0.36 deg of Earth angle changes b by 69 nT rms, 134 nT at most, i.e.
0.2 % of |b| (22,000 to 48,000 nT there) and 0.6 % of the difference between the IGRF and the
paper's dipole on that orbit (11,100 nT rms). That is the size of the IGRF's own omission error at
LEO (external and crustal fields: tens of nT on quiet days, hundreds in storms), and the same as
turning the orbit's node by 0.36 deg, a parameter the paper leaves free anyway.

Time. ``t`` is seconds from the epoch (the simulation's t = 0). The Gauss coefficients are taken
at the epoch (ppigrf interpolates IGRF-14 linearly in time between its 5-year models, and
extrapolates with the secular variation after 2025) and held over the run: the secular variation
is < 100 nT/year, i.e. < 0.3 nT a day.

Speed. ``ppigrf.igrf_gc`` costs ~10 ms a call (it re-reads its coefficient file) and little per
point (~0.02 ms), so evaluate it on batches: :class:`IgrfModel.field_eci` takes any number of
positions; :class:`IgrfCircularOrbitField` tabulates the field along circular orbits once per
``chunk_nodes`` nodes and interpolates between them (the plant's every-step evaluation). For
positions known only step by step (an orbit plant's states) :func:`expansion_field_ecef`
evaluates the same expansion here from the coefficients of ppigrf's file (:func:`gauss_coefficients`,
ppigrf's time interpolation): ~0.2 ms for a few points, equal to ppigrf to ~1e-10 nT.

Units SI: m, s, rad, T (ppigrf works in km, degrees and nT; converted here).
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, field as dataclass_field
from functools import lru_cache

import numpy as np

from . import field as geomag
from .checks import finite_array, positive_array

NT = 1e-9                    # T per nT
REFERENCE_RADIUS_KM = 6371.2  # IGRF reference radius a
MAX_DEGREE = 13
_COLATITUDE_LIMIT_DEG = 1e-7  # ppigrf divides B_phi by sin(colatitude): keep off the exact poles (~0.01 m)


@lru_cache(maxsize=1)
def validity() -> tuple[_dt.datetime, _dt.datetime]:
    """(first, last) date of the IGRF model ppigrf ships (IGRF-14: 1900-01-01 to 2030-01-01)."""
    import ppigrf.ppigrf as model
    g, _ = model.read_shc(model.shc_fn)
    return g.index[0].to_pydatetime(), g.index[-1].to_pydatetime()


def utc_naive(epoch) -> _dt.datetime:
    """``epoch`` (datetime, naive = UTC, or aware) as a naive UTC datetime."""
    if not isinstance(epoch, _dt.datetime):
        raise ValueError(f'epoch must be a datetime (UTC), got {epoch!r}')
    if epoch.tzinfo is not None:
        epoch = epoch.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    return epoch


def parse_epoch(text: str) -> _dt.datetime:
    """An ISO 8601 date or date-time (UTC unless an offset is given), e.g. '2025-01-01T00:00:00'."""
    try:
        return utc_naive(_dt.datetime.fromisoformat(str(text).replace('Z', '+00:00')))
    except ValueError:
        raise ValueError(f"must be an ISO 8601 UTC date or date-time like '2025-01-01T00:00:00', "
                         f'got {text!r}') from None


def gmst(epoch: _dt.datetime) -> float:
    """Greenwich mean sidereal time (rad, in [0, 2 pi)) at ``epoch`` (UTC taken as UT1), IAU 1982:
    ``67310.54841 s + (876600 h + 8640184.812866 s) T + 0.093104 s T^2 - 6.2e-6 s T^3`` with T in
    Julian centuries of UT1 from J2000.0 (Vallado, Fundamentals of Astrodynamics, Eq. 3-47)."""
    epoch = utc_naive(epoch)
    j2000 = _dt.datetime(2000, 1, 1, 12, 0, 0)
    centuries = (epoch - j2000).total_seconds() / 86400.0 / 36525.0
    seconds = (67310.54841 + (876600.0 * 3600.0 + 8640184.812866) * centuries
               + 0.093104 * centuries**2 - 6.2e-6 * centuries**3)
    return math.radians((seconds % 86400.0) / 240.0)


def rotate_z(vectors, angle) -> np.ndarray:
    """R_z(angle) v for (..., 3) vectors: the frame turned by +angle about z (ECI -> ECEF for theta)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y = vectors[..., 0], vectors[..., 1]
    return np.stack([c * x + s * y, -s * x + c * y, vectors[..., 2] + 0.0 * c], axis=-1)


@lru_cache(maxsize=1)
def _coefficient_table() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times [ns since 1970, UTC], g, h [nT], each (T, 14, 14) indexed [model, n, m]) of the
    IGRF-14 file ppigrf ships, read with ppigrf's own reader (its model dates included)."""
    import ppigrf.ppigrf as model
    g_frame, h_frame = model.read_shc(model.shc_fn)
    times = g_frame.index.values.astype('datetime64[ns]').astype(np.int64)
    g = np.zeros((len(times), MAX_DEGREE + 1, MAX_DEGREE + 1))
    h = np.zeros_like(g)
    for (n, m) in g_frame.columns:
        g[:, n, m] = g_frame[(n, m)].to_numpy(dtype=float)
        h[:, n, m] = h_frame[(n, m)].to_numpy(dtype=float)
    return times, g, h


@lru_cache(maxsize=16)
def gauss_coefficients(epoch: _dt.datetime) -> tuple[np.ndarray, np.ndarray]:
    """(g, h) Schmidt semi-normalised Gauss coefficients (nT, (14, 14) indexed [n, m]) at the UTC
    ``epoch``, by ppigrf's rule: linear in calendar time between the file's model dates (its
    last column, 2030, is 2025 + 5 years of secular variation, so after 2025 this is the secular
    variation's extrapolation)."""
    times, g, h = _coefficient_table()
    t = np.datetime64(utc_naive(epoch), 'ns').astype(np.int64)
    k = int(np.clip(np.searchsorted(times, t, side='right') - 1, 0, len(times) - 2))
    weight = float(t - times[k]) / float(times[k + 1] - times[k])
    return g[k] + weight * (g[k + 1] - g[k]), h[k] + weight * (h[k + 1] - h[k])


@lru_cache(maxsize=None)
def _legendre_constants(degree: int) -> tuple[np.ndarray, np.ndarray]:
    """(K, S) (degree+1, degree+1): the recursion's K[n, m] = ((n-1)^2 - m^2) / ((2n-1)(2n-3))
    and the Schmidt factors S[n, m] of ppigrf's ``get_legendre`` (Wertz's recursion)."""
    k = np.zeros((degree + 1, degree + 1))
    schmidt = np.zeros((degree + 1, degree + 1))
    schmidt[0, 0] = 1.0
    for n in range(1, degree + 1):
        for m in range(n + 1):
            if n > 1 and m < n:
                k[n, m] = ((n - 1) ** 2 - m ** 2) / ((2 * n - 1) * (2 * n - 3))
            schmidt[n, m] = (schmidt[n - 1, 0] * (2.0 * n - 1) / n if m == 0 else
                             schmidt[n, m - 1] * math.sqrt((n - m + 1) * ((m == 1) + 1.0) / (n + m)))
    return k, schmidt


def _legendre(cos_t: np.ndarray, sin_t: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Schmidt semi-normalised P_n^m(cos theta) and dP_n^m/dtheta, (points, degree+1, degree+1)
    [., n, m], by the recursion over n (vectorised over points and orders m)."""
    k, schmidt = _legendre_constants(degree)
    c, s = cos_t[:, None], sin_t[:, None]
    p = np.zeros((cos_t.shape[0], degree + 1, degree + 1))
    dp = np.zeros_like(p)
    p[:, 0, 0] = 1.0
    for n in range(1, degree + 1):
        inner = slice(0, n)                      # orders m < n: the three-term recursion
        p[:, n, inner] = c * p[:, n - 1, inner] - k[n, inner] * p[:, n - 2, inner]
        dp[:, n, inner] = (c * dp[:, n - 1, inner] - s * p[:, n - 1, inner]
                           - k[n, inner] * dp[:, n - 2, inner])
        p[:, n, n] = sin_t * p[:, n - 1, n - 1]  # sectoral m = n
        dp[:, n, n] = sin_t * dp[:, n - 1, n - 1] + cos_t * p[:, n - 1, n - 1]
    return p * schmidt, dp * schmidt


def expansion_field_ecef(position_ecef, g: np.ndarray, h: np.ndarray, degree: int = MAX_DEGREE) -> np.ndarray:
    """Internal field (T), (N, 3) in ECEF, of the Gauss coefficients g, h (nT, [n, m]) up to
    ``degree`` at ECEF positions (N, 3) m: B = -grad V, V = a sum_n (a/r)^(n+1) sum_m
    (g cos m phi + h sin m phi) P_n^m(cos theta), the expansion ppigrf's ``igrf_gc`` evaluates,
    here for a batch of points without its ~10 ms of file reading per call. Within 1e-7 deg of
    the poles sin(theta) is held at that angle's (B_phi divides by it; ppigrf is undefined there)."""
    x, y, z = position_ecef[:, 0], position_ecef[:, 1], position_ecef[:, 2]
    rho = np.hypot(x, y)
    r = np.hypot(rho, z)
    cos_t = z / r
    sin_t = np.maximum(rho / r, math.sin(math.radians(_COLATITUDE_LIMIT_DEG)))
    on_axis = rho == 0.0
    cos_p = np.where(on_axis, 1.0, x / np.where(on_axis, 1.0, rho))
    sin_p = np.where(on_axis, 0.0, y / np.where(on_axis, 1.0, rho))
    orders = np.arange(degree + 1)
    angle = np.arctan2(sin_p, cos_p)[:, None] * orders          # m phi
    cos_m, sin_m = np.cos(angle)[:, None, :], np.sin(angle)[:, None, :]
    p, dp = _legendre(cos_t, sin_t, degree)
    g, h = g[:degree + 1, :degree + 1], h[:degree + 1, :degree + 1]
    ratio = (REFERENCE_RADIUS_KM * 1e3 / r)[:, None] ** (orders + 2)   # (a/r)^(n+2), n = orders
    ratio[:, 0] = 0.0                                                   # no n = 0 term
    in_phase = g * cos_m + h * sin_m                                    # (N, n, m)
    b_r = np.sum(ratio * (orders + 1) * np.sum(in_phase * p, axis=-1), axis=-1)
    b_theta = -np.sum(ratio * np.sum(in_phase * dp, axis=-1), axis=-1)
    b_phi = -np.sum(ratio * np.sum(orders * (h * cos_m - g * sin_m) * p, axis=-1), axis=-1) / sin_t
    return np.stack(_spherical_to_ecef(b_r, b_theta, b_phi, cos_t, sin_t, cos_p, sin_p), axis=-1) * NT


def _spherical_to_ecef(b_r, b_theta, b_phi, ct, st, cp, sp):
    """ECEF components of (B_r, B_theta (south), B_phi (east)) at colatitude/longitude (ct, st, cp,
    sp): r-hat = (st cp, st sp, ct), theta-hat = (ct cp, ct sp, -st), phi-hat = (-sp, cp, 0)."""
    return (b_r * st * cp + b_theta * ct * cp - b_phi * sp,
            b_r * st * sp + b_theta * ct * sp + b_phi * cp,
            b_r * ct - b_theta * st)


@dataclass(frozen=True)
class IgrfModel:
    """IGRF-14 (ppigrf) at the UTC ``epoch`` (t = 0 of the simulation) with a uniformly rotating Earth.

    ``earth_rate`` (rad/s) as the dipole's; ``earth_angle0`` (rad): the ECI -> ECEF angle at t = 0
    (default None: :func:`gmst` of the epoch); ``max_degree`` 1..13 of the expansion;
    ``table_step`` (s): node spacing of :class:`IgrfCircularOrbitField` tabulations.
    Raises ValueError (naming the argument) for an epoch outside the model's validity.
    """

    epoch: _dt.datetime
    earth_rate: float = geomag.EARTH_ROTATION_RATE
    earth_angle0: float | None = None
    max_degree: int = MAX_DEGREE
    table_step: float = 10.0
    theta0: float = dataclass_field(init=False, repr=False)

    def __post_init__(self):
        epoch = utc_naive(self.epoch)
        first, last = validity()
        if not first <= epoch <= last:
            raise ValueError(f'epoch {epoch.isoformat()} is outside the IGRF validity '
                             f'{first.date().isoformat()} to {last.date().isoformat()}')
        object.__setattr__(self, 'epoch', epoch)
        finite_array('earth_rate', self.earth_rate)
        if not (isinstance(self.max_degree, int) and 1 <= self.max_degree <= MAX_DEGREE):
            raise ValueError(f'max_degree must be an integer in 1..{MAX_DEGREE}, got {self.max_degree!r}')
        positive_array('table_step', self.table_step)
        angle = gmst(epoch) if self.earth_angle0 is None else float(finite_array('earth_angle0', self.earth_angle0))
        object.__setattr__(self, 'theta0', angle)

    def earth_angle(self, t) -> np.ndarray:
        """theta(t) = theta_0 + earth_rate t (rad): ECEF = R_z(theta) ECI."""
        return self.theta0 + self.earth_rate * np.asarray(t, dtype=float)

    def field_ecef(self, position_ecef) -> np.ndarray:
        """IGRF (T), (..., 3) in ECEF, at ECEF positions (..., 3) m: one ppigrf call for all of them."""
        import ppigrf
        position = finite_array('position_ecef', position_ecef, last_dim=3)
        shape = position.shape
        flat = position.reshape(-1, 3)
        r = np.linalg.norm(flat, axis=-1)
        if np.any(r == 0.0):
            raise ValueError('position must not be at the centre of the Earth')
        colatitude = np.clip(np.degrees(np.arccos(np.clip(flat[:, 2] / r, -1.0, 1.0))),
                             _COLATITUDE_LIMIT_DEG, 180.0 - _COLATITUDE_LIMIT_DEG)
        longitude = np.degrees(np.arctan2(flat[:, 1], flat[:, 0]))
        b_r, b_theta, b_phi = (component[0] for component in ppigrf.igrf_gc(
            r / 1e3, colatitude, longitude, self.epoch, max_degree=self.max_degree))
        th, ph = np.radians(colatitude), np.radians(longitude)
        st, ct, sp, cp = np.sin(th), np.cos(th), np.sin(ph), np.cos(ph)
        # r-hat = (st cp, st sp, ct), theta-hat (south) = (ct cp, ct sp, -st), phi-hat (east) = (-sp, cp, 0)
        b = np.stack([b_r * st * cp + b_theta * ct * cp - b_phi * sp,
                      b_r * st * sp + b_theta * ct * sp + b_phi * cp,
                      b_r * ct - b_theta * st], axis=-1)
        return (b * NT).reshape(shape)

    def expansion_ecef(self, position_ecef) -> np.ndarray:
        """The same field as :meth:`field_ecef` (to < 1e-6 nT, a test against ppigrf) from this
        module's own evaluation of the expansion (:func:`expansion_field_ecef`): ~0.1 ms for a
        few points instead of ppigrf's ~10 ms a call, for arbitrary positions every step."""
        position = finite_array('position_ecef', position_ecef, last_dim=3)
        flat = position.reshape(-1, 3)
        if np.any(np.all(flat == 0.0, axis=-1)):
            raise ValueError('position must not be at the centre of the Earth')
        g, h = gauss_coefficients(self.epoch)
        return expansion_field_ecef(flat, g, h, self.max_degree).reshape(position.shape)

    def field_eci(self, position_eci, t, method: str = 'ppigrf') -> np.ndarray:
        """IGRF (T), (..., 3) in ECI, at ECI positions (..., 3) m and times t (s from the epoch,
        broadcast with the positions' leading axes); ``method`` 'ppigrf' (:meth:`field_ecef`) or
        'expansion' (:meth:`expansion_ecef`)."""
        position = finite_array('position_eci', position_eci, last_dim=3)
        angle = self.earth_angle(finite_array('t', t))
        shape = np.broadcast_shapes(angle.shape, position.shape[:-1])
        position, angle = np.broadcast_to(position, shape + (3,)), np.broadcast_to(angle, shape)
        evaluate = {'ppigrf': self.field_ecef, 'expansion': self.expansion_ecef}[method]
        return rotate_z(evaluate(rotate_z(position, angle)), -angle)

    def as_dict(self) -> dict:
        return {'field_model': 'igrf', 'igrf_epoch_utc': self.epoch.isoformat(),
                'igrf_earth_angle0_rad': self.theta0, 'igrf_max_degree': self.max_degree,
                'igrf_table_step_s': self.table_step, 'igrf_earth_rate_radps': self.earth_rate}


def orbit_frame_field(model: IgrfModel, t, position_eci, velocity_eci, method: str = 'ppigrf') -> np.ndarray:
    """IGRF (T), (..., 3) in the orbit frame of (r, v) (``field.orbit_frame_from_eci``) at times t
    (s); ``method`` as in :meth:`IgrfModel.field_eci`."""
    frame = geomag.orbit_frame_from_eci(position_eci, velocity_eci)
    return np.einsum('...ij,...j->...i', frame, model.field_eci(position_eci, t, method))


class IgrfCircularOrbitField:
    """IGRF in the orbit frame along circular orbits, tabulated and interpolated (for integrators).

    The same interface as :class:`gnc_core.attitude.field.CircularOrbitField` (``field(t)`` T,
    ``field_rate(t)`` T/s, orbit frame), for the same circular orbits (``radius`` m, ``orbit_rate``
    rad/s, ``inclination``, ``raan``, ``arg_lat0`` rad; scalars or (N,) for a batch) and the field
    of ``model`` (the dipole's ``beta_m`` has no counterpart: the Earth's orientation is the
    model's Earth angle). Nodes every ``model.table_step`` s at t_j = j h, computed lazily in
    chunks of ``chunk_nodes`` consecutive nodes (one ppigrf call per chunk; fixed chunk bounds, so
    the values do not depend on the order of the calls). Between nodes: the cubic through the four
    nearest nodes (Lagrange, local), continuous in value; ``field_rate`` is its derivative
    (continuous within a node interval, jumping by O(h^3) at nodes). Interpolation error at the
    default 10 s on the paper's orbit (case B, 2 orbits, 400 random times): 3e-4 nT at most in b,
    1e-4 nT/s in db/dt (20 s: 5e-3 nT; 60 s: 0.4 nT); ``tests/test_attitude_igrf.py`` checks < 0.01 nT.

    ``t`` a scalar or (T,) array of times (s); the result is (T..., N..., 3).
    """

    def __init__(self, radius, orbit_rate, inclination, raan=0.0, arg_lat0=0.0, *,
                 model: IgrfModel, chunk_nodes: int = 360):
        self.model = model
        self.radius = positive_array('radius', radius)
        self.orbit_rate = finite_array('orbit_rate', orbit_rate)
        if np.any(self.orbit_rate == 0.0):
            raise ValueError('orbit_rate must be non-zero (a frozen field is defined for the dipole only)')
        self.inclination = finite_array('inclination', inclination)
        self.raan = finite_array('raan', raan)
        self.arg_lat0 = finite_array('arg_lat0', arg_lat0)
        self.batch_shape = np.broadcast_shapes(*(np.shape(a) for a in (
            self.radius, self.orbit_rate, self.inclination, self.raan, self.arg_lat0)))
        self.step = float(model.table_step)
        self.chunk_nodes = int(chunk_nodes)
        self._chunks: dict[int, np.ndarray] = {}
        self.ppigrf_calls = 0

    def _chunk(self, index: int) -> np.ndarray:
        """Node values (chunk_nodes, N..., 3) of chunk ``index`` (nodes index*C .. index*C + C - 1)."""
        chunk = self._chunks.get(index)
        if chunk is None:
            times = self.step * np.arange(index * self.chunk_nodes, (index + 1) * self.chunk_nodes, dtype=float)
            t = times.reshape((-1,) + (1,) * len(self.batch_shape))
            position, velocity = geomag.circular_orbit_eci(t, self.radius, self.orbit_rate, self.inclination,
                                                           self.raan, self.arg_lat0)
            shape = np.broadcast_shapes(position.shape, (len(times),) + self.batch_shape + (3,))
            position, velocity = np.broadcast_to(position, shape), np.broadcast_to(velocity, shape)
            chunk = orbit_frame_field(self.model, np.broadcast_to(t, shape[:-1]), position, velocity)
            self._chunks[index] = chunk
            self.ppigrf_calls += 1
        return chunk

    def _nodes(self, j: np.ndarray) -> np.ndarray:
        """Node values (j.shape + N... + (3,)) at integer node indices j."""
        out = np.empty(j.shape + self.batch_shape + (3,))
        chunk_index, offset = np.divmod(j, self.chunk_nodes)
        for index in np.unique(chunk_index):
            mask = chunk_index == index
            out[mask] = self._chunk(int(index))[offset[mask]]
        return out

    def _interpolate(self, t, derivative: bool) -> np.ndarray:
        t = finite_array('t', t)
        u = t / self.step
        j = np.floor(u).astype(np.int64)
        s = u - j
        if derivative:
            weights = ((-(3 * s**2 - 6 * s + 2) / 6), ((3 * s**2 - 4 * s - 1) / 2),
                       (-(3 * s**2 - 2 * s - 2) / 2), ((3 * s**2 - 1) / 6))
        else:
            weights = ((-s * (s - 1) * (s - 2) / 6), ((s + 1) * (s - 1) * (s - 2) / 2),
                       (-(s + 1) * s * (s - 2) / 2), ((s + 1) * s * (s - 1) / 6))
        nodes = self._nodes(j[..., None] + np.arange(-1, 3))          # t.shape + (4,) + N... + (3,)
        expand = (Ellipsis,) + (None,) * (len(self.batch_shape) + 1)
        out = sum(w[expand] * nodes[(Ellipsis, k) + (slice(None),) * (len(self.batch_shape) + 1)]
                  for k, w in enumerate(weights))
        return out / self.step if derivative else out

    def field(self, t) -> np.ndarray:
        """b_O (T) at time(s) t (s): (T..., N..., 3)."""
        return self._interpolate(t, derivative=False)

    def field_rate(self, t) -> np.ndarray:
        """d b_O/dt (T/s) at time(s) t (s), the derivative of the interpolating cubic."""
        return self._interpolate(t, derivative=True)
