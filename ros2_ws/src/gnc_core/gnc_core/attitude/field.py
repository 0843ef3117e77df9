"""Tilted-dipole geomagnetic field: Eq. (5) of Avanzini & Giulietti (JGCD 2012) in the orbit frame of
a circular orbit, and the same Earth-fixed dipole at an arbitrary ECI position; batched.

Frames. ECI: x to the vernal equinox, z to the north pole (the Earth turns about z at
``earth_rate``). Orbit frame F_O (the paper's): z_O nadir, y_O against the orbital angular
velocity (minus the orbit normal), x_O = y_O x z_O along the velocity of a circular orbit.

Geometry (Sec. III.A). The dipole's northern geomagnetic pole is tilted by ``gamma_m`` from the
north pole; ``beta_m`` is the right ascension, at t = 0, of the ascending node of the geomagnetic
equator on the equator (so the pole's right ascension is ``beta_m - pi/2 + earth_rate t``). The
orbit has inclination ``i``, ascending node ``raan`` and argument of latitude ``u = u0 + Omega t``
(the paper's ``Omega t``, with t counted from the node; ``u0`` is the initial orbit phase).
``beta'_m = beta_m + earth_rate t - raan``. The field's magnitude is ``moment / r^3`` on the
geomagnetic equator (``moment`` = the paper's M_earth, in T m^3).

Units: SI (m, s, rad, T). Arguments broadcast together; vectors have a last axis of 3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ellipe

from .checks import finite_array, nonnegative_array, positive_array
from .quaternion import rotate
from .vector import cross

EARTH_ROTATION_RATE = 7.2921150e-5  # rad/s, IERS sidereal rate (the paper does not state its value)


@dataclass(frozen=True)
class DipoleModel:
    """Earth-fixed tilted dipole: moment (T m^3, field magnitude at the geomagnetic equator times r^3),
    tilt of the dipole axis from the polar axis (rad), Earth rotation rate (rad/s)."""

    moment: float
    tilt: float
    earth_rate: float = EARTH_ROTATION_RATE

    def __post_init__(self):
        positive_array('moment', self.moment)
        nonnegative_array('tilt', self.tilt)
        finite_array('earth_rate', self.earth_rate)


# IGRF-13 at epoch 2020.0, degree 1 (g10, g11, h11 = -29404.8, -1450.9, 4652.5 nT at a = 6371.2 km):
# |B| = 29805.9 nT on the geomagnetic equator at a, tilt acos(29404.8 / 29805.9) = 9.41 deg.
IGRF2020_DIPOLE = DipoleModel(moment=29805.9e-9 * 6371.2e3**3, tilt=np.arccos(29404.8 / 29805.9))
# The paper's constants (Sec. III.A, Table 1): M_earth = 7.8379e6 T km^3, gamma_m = 11.44 deg.
PAPER_DIPOLE = DipoleModel(moment=7.8379e6 * 1e9, tilt=np.radians(11.44))


def equatorial_field(radius, model: DipoleModel = IGRF2020_DIPOLE) -> np.ndarray:
    """B0 = M / r^3 (T): field magnitude on the geomagnetic equator at radius ``radius`` (m)."""
    return model.moment / positive_array('radius', radius) ** 3


def magnetic_geometry(t, inclination, beta_m=0.0, raan=0.0, model: DipoleModel = IGRF2020_DIPOLE):
    """Eq. (5)'s angles at time t (s): (xi_m, eta_m, beta'_m) in rad.

    ``cos xi = cos i cos g + sin i sin g cos b'``, ``sin eta sin xi = -sin g sin b'``,
    ``cos eta sin xi = sin i cos g - cos i sin g cos b'``, ``b' = beta_m + earth_rate t - raan``;
    xi_m in [0, pi] is the inclination of the orbit on the geomagnetic equator and eta_m the arc
    from the equatorial ascending node to the geomagnetic one (undefined, returned 0, when xi = 0).
    """
    beta_prime = beta_m + model.earth_rate * np.asarray(t, dtype=float) - raan
    cos_xi, sin_xi_cos_eta, sin_xi_sin_eta = _plane_terms(inclination, beta_prime, model.tilt)
    xi = np.arctan2(np.hypot(sin_xi_cos_eta, sin_xi_sin_eta), cos_xi)
    eta = np.arctan2(sin_xi_sin_eta, sin_xi_cos_eta)
    return xi, eta, beta_prime


def _plane_terms(inclination, beta_prime, tilt):
    """(cos xi, sin xi cos eta, sin xi sin eta) of Eq. (5), smooth in all arguments."""
    si, ci = np.sin(inclination), np.cos(inclination)
    sg, cg = np.sin(tilt), np.cos(tilt)
    sb, cb = np.sin(beta_prime), np.cos(beta_prime)
    return ci * cg + si * sg * cb, si * cg - ci * sg * cb, -sg * sb


class CircularOrbitField:
    """Eq. (5) on circular orbits, with the per-orbit constants computed once (for integrators).

    ``radius`` (m), ``orbit_rate`` Omega (rad/s), ``inclination``, ``beta_m``, ``raan``, ``arg_lat0``
    (rad) broadcast together (e.g. (N,) for a batch); see the module docstring for the angles.
    :meth:`field` and :meth:`field_rate` return (..., 3) arrays in the orbit frame (T, T/s).
    """

    def __init__(self, radius, orbit_rate, inclination, beta_m=0.0, raan=0.0, arg_lat0=0.0,
                 model: DipoleModel = IGRF2020_DIPOLE):
        self.b0 = equatorial_field(radius, model)
        self.orbit_rate = finite_array('orbit_rate', orbit_rate)
        self.inclination = finite_array('inclination', inclination)
        self.beta0 = finite_array('beta_m', beta_m) - finite_array('raan', raan)
        self.arg_lat0 = finite_array('arg_lat0', arg_lat0)
        self.earth_rate = model.earth_rate
        self.sin_i, self.cos_i = np.sin(self.inclination), np.cos(self.inclination)
        self.sin_g, self.cos_g = np.sin(model.tilt), np.cos(model.tilt)

    def _terms(self, t):
        t = np.asarray(t, dtype=float)
        u = self.arg_lat0 + self.orbit_rate * t
        beta_prime = self.beta0 + self.earth_rate * t
        sb, cb = np.sin(beta_prime), np.cos(beta_prime)
        cos_xi = self.cos_i * self.cos_g + self.sin_i * self.sin_g * cb
        c_term = self.sin_i * self.cos_g - self.cos_i * self.sin_g * cb  # sin xi cos eta
        s_term = -self.sin_g * sb  # sin xi sin eta
        return np.cos(u), np.sin(u), sb, cb, cos_xi, c_term, s_term

    def field(self, t) -> np.ndarray:
        """Eq. (5), expanded with sin xi cos(u - eta) = cos u sin xi cos eta + sin u sin xi sin eta."""
        cu, su, _, _, cos_xi, c_term, s_term = self._terms(t)
        shape = np.broadcast_shapes(np.shape(cu), np.shape(cos_xi), np.shape(self.b0))
        out = np.empty(shape + (3,))
        out[..., 0] = self.b0 * (cu * c_term + su * s_term)
        out[..., 1] = -self.b0 * cos_xi
        out[..., 2] = 2.0 * self.b0 * (su * c_term - cu * s_term)
        return out

    def field_rate(self, t) -> np.ndarray:
        """d b_O/dt of Eq. (5), with the orbital motion and the Earth's rotation (beta'_m) both varying."""
        cu, su, sb, cb, _, c_term, s_term = self._terms(t)
        c_dot = self.cos_i * self.sin_g * sb * self.earth_rate
        s_dot = -self.sin_g * cb * self.earth_rate
        cos_xi_dot = -self.sin_i * self.sin_g * sb * self.earth_rate
        rate = self.orbit_rate
        shape = np.broadcast_shapes(np.shape(cu), np.shape(c_dot), np.shape(self.b0))
        out = np.empty(shape + (3,))
        out[..., 0] = self.b0 * (rate * (-su * c_term + cu * s_term) + cu * c_dot + su * s_dot)
        out[..., 1] = -self.b0 * cos_xi_dot
        out[..., 2] = 2.0 * self.b0 * (rate * (cu * c_term + su * s_term) + su * c_dot - cu * s_dot)
        return out


def field_orbit_frame(t, radius, orbit_rate, inclination, beta_m=0.0, raan=0.0, arg_lat0=0.0,
                      model: DipoleModel = IGRF2020_DIPOLE) -> np.ndarray:
    """Eq. (5): b_O (T), shape (..., 3), at time t (s) on a circular orbit of radius (m) and rate (rad/s).

    ``beta_m`` and ``u0 = arg_lat0`` are their values at t = 0 (see the module docstring).
    """
    orbit = CircularOrbitField(radius, orbit_rate, inclination, beta_m, raan, arg_lat0, model)
    return orbit.field(finite_array('t', t))


def field_orbit_frame_rate(t, radius, orbit_rate, inclination, beta_m=0.0, raan=0.0, arg_lat0=0.0,
                           model: DipoleModel = IGRF2020_DIPOLE) -> np.ndarray:
    """Time derivative of Eq. (5) in the orbit frame, d b_O/dt (T/s), including the Earth's rotation."""
    orbit = CircularOrbitField(radius, orbit_rate, inclination, beta_m, raan, arg_lat0, model)
    return orbit.field_rate(finite_array('t', t))


def dipole_axis_eci(t, beta_m=0.0, model: DipoleModel = IGRF2020_DIPOLE) -> np.ndarray:
    """Unit vector (..., 3) of the northern geomagnetic pole in ECI at time t (s); the moment points opposite."""
    right_ascension = beta_m - 0.5 * np.pi + model.earth_rate * np.asarray(t, dtype=float)
    sg, cg = np.sin(model.tilt), np.cos(model.tilt)
    return np.stack(
        [sg * np.cos(right_ascension), sg * np.sin(right_ascension), cg * np.ones_like(right_ascension)], axis=-1
    )


def field_eci(position_eci, t, beta_m=0.0, model: DipoleModel = IGRF2020_DIPOLE) -> np.ndarray:
    """Field (T) of the Earth-fixed tilted dipole at ECI positions (m), ``(M/r^3)(3 (m.r) r - m)`` with m = -pole."""
    position = finite_array('position_eci', position_eci, last_dim=3)
    r = np.linalg.norm(position, axis=-1, keepdims=True)
    if np.any(r == 0.0):
        raise ValueError('position_eci must not be at the centre of the Earth')
    r_hat = position / r
    moment_dir = -dipole_axis_eci(t, beta_m, model)
    projection = np.sum(moment_dir * r_hat, axis=-1, keepdims=True)
    return (model.moment / r**3) * (3.0 * projection * r_hat - moment_dir)


def circular_orbit_eci(t, radius, orbit_rate, inclination, raan=0.0, arg_lat0=0.0):
    """Position (m) and velocity (m/s) in ECI, each (..., 3), on a circular orbit at argument of latitude u0 + Omega t."""
    u = arg_lat0 + np.asarray(orbit_rate, dtype=float) * np.asarray(t, dtype=float)
    node = np.stack([np.cos(raan), np.sin(raan), 0.0 * np.asarray(raan, dtype=float)], axis=-1)
    in_plane = np.stack(
        [-np.cos(inclination) * np.sin(raan), np.cos(inclination) * np.cos(raan), np.sin(inclination)], axis=-1
    )
    cu, su = np.cos(u)[..., None], np.sin(u)[..., None]
    radius = np.asarray(radius, dtype=float)[..., None]
    speed = radius * np.asarray(orbit_rate, dtype=float)[..., None]
    return radius * (cu * node + su * in_plane), speed * (-su * node + cu * in_plane)


def orbit_frame_from_eci(position_eci, velocity_eci) -> np.ndarray:
    """T_OI (..., 3, 3): rows are x_O, y_O, z_O in ECI (z nadir, y = -orbit normal, x = y x z)."""
    position = finite_array('position_eci', position_eci, last_dim=3)
    velocity = finite_array('velocity_eci', velocity_eci, last_dim=3)
    normal = cross(position, velocity)
    normal_norm = np.linalg.norm(normal, axis=-1, keepdims=True)
    if np.any(normal_norm == 0.0):
        raise ValueError('position_eci and velocity_eci must not be parallel')
    z_axis = -position / np.linalg.norm(position, axis=-1, keepdims=True)
    y_axis = -normal / normal_norm
    x_axis = cross(y_axis, z_axis)
    return np.stack([x_axis, y_axis, z_axis], axis=-2)


def field_body_rate(quaternion, omega_relative_body, field_body, field_orbit_rate) -> np.ndarray:
    """d b_B/dt (T/s) seen in body axes: ``T_BO db_O/dt - w_r x b_B`` (Sec. III.E), w_r from Eq. (7)."""
    return rotate(quaternion, field_orbit_rate) - cross(omega_relative_body, field_body)


def mean_field_magnitude(radius, xi_m, model: DipoleModel = IGRF2020_DIPOLE) -> np.ndarray:
    """Mean of |b| over one orbit (T) for a frozen geometry xi_m (rad), from Eq. (5).

    ``|b|^2 = B0^2 (1 + 3 sin^2 xi sin^2 phi)``, whose mean over phi is ``(2/pi) E(-3 sin^2 xi)``
    with E the complete elliptic integral of the second kind (scipy's ``ellipe(m)``). One reading of
    the paper's ``||b-bar||`` in the B-dot gain ``K = k-bar / ||b-bar||^2`` (Sec. IV.A).
    """
    xi_m = finite_array('xi_m', xi_m)
    return equatorial_field(radius, model) * (2.0 / np.pi) * ellipe(-3.0 * np.sin(xi_m) ** 2)
