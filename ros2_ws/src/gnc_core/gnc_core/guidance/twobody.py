"""Two-body helpers for the reference trajectory: the orbit-plane frame, planar elements (SI); Kepler
propagation (``kepler_propagate``, ``kepler_propagate_fast``) from :mod:`gnc_core.orbit.kepler`.

The reference of Section 3 is designed in the two-body problem, in one orbit plane. Positions in
that plane are described by the polar angle theta measured from the plane's reference direction
x_hat (the ascending node when the plane is inclined), i.e. theta is the argument of latitude.
Kepler propagation goes through the non-singular equinoctial elements of ``gnc_core.orbit.elements``
(circular and equatorial orbits are fine). Every function is vectorised over leading batch axes.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..orbit import elements as el
from ..orbit._checks import as_finite, as_vectors, require
# Kepler propagation lives in gnc_core.orbit.kepler (the attitude plant uses it too); re-exported
# here for the guidance modules that import it from this one.
from ..orbit.kepler import kepler_propagate, kepler_propagate_fast  # noqa: F401

# Below this sin(i) the plane is taken as equatorial and x_hat as the ECI x axis (the node is undefined).
_EQUATORIAL_SIN_I = 1e-9


def specific_energy(rv, mu):
    """Two-body specific orbital energy v^2/2 - mu/r [J/kg] (...,)."""
    rv = as_vectors(rv, 'rv', 6)
    return 0.5 * np.sum(rv[..., 3:] ** 2, axis=-1) - mu / np.linalg.norm(rv[..., :3], axis=-1)


def semi_major_axis(rv, mu):
    """Two-body semi-major axis a = -mu / (2 energy) [m] (...,)."""
    return -mu / (2.0 * specific_energy(rv, mu))


def eccentricity_vector(rv, mu):
    """Eccentricity vector (v x h) / mu - r_hat (..., 3), pointing to periapsis."""
    rv = as_vectors(rv, 'rv', 6)
    r, v = rv[..., :3], rv[..., 3:]
    return np.cross(v, np.cross(r, v)) / mu - r / np.linalg.norm(r, axis=-1, keepdims=True)


def perigee_radius(rv, mu):
    """Perigee radius a (1 - e) [m] (...,) of the two-body orbit through rv (written as p / (1 + e))."""
    rv = as_vectors(rv, 'rv', 6)
    h = np.linalg.norm(np.cross(rv[..., :3], rv[..., 3:]), axis=-1)
    e = np.linalg.norm(eccentricity_vector(rv, mu), axis=-1)
    return h * h / mu / (1.0 + e)


def flight_path_angle(rv):
    """Flight-path angle gamma = asin(r_hat . v_hat) [rad] (...,): angle of v above the local horizontal."""
    rv = as_vectors(rv, 'rv', 6)
    r, v = rv[..., :3], rv[..., 3:]
    return np.arcsin(np.clip(np.sum(r * v, axis=-1) / (np.linalg.norm(r, axis=-1) * np.linalg.norm(v, axis=-1)),
                             -1.0, 1.0))


@dataclasses.dataclass(frozen=True)
class OrbitPlane:
    """An orbit plane: ECI unit vectors x_hat (theta = 0, the ascending node), y_hat = normal x x_hat, normal.

    In-plane coordinates of a state are [X, Y, Z, VX, VY, VZ] along (x_hat, y_hat, normal);
    Z and VZ vanish for states in the plane. theta = atan2(Y, X) is the argument of latitude.
    """

    x_hat: np.ndarray
    y_hat: np.ndarray
    normal: np.ndarray

    @classmethod
    def from_normal(cls, normal):
        """The plane with unit normal ``normal`` (3,), x_hat along the ascending node z x normal."""
        normal = as_vectors(normal, 'normal', 3)
        require(normal.shape == (3,), f'normal must have shape (3,), got {normal.shape}')
        norm = np.linalg.norm(normal)
        require(norm > 0, 'normal must be non-zero')
        normal = normal / norm
        node = np.cross([0.0, 0.0, 1.0], normal)
        if np.linalg.norm(node) < _EQUATORIAL_SIN_I:
            node = np.array([1.0, 0.0, 0.0]) - normal[0] * normal  # equatorial: theta from ECI x
        x_hat = node / np.linalg.norm(node)
        return cls(x_hat=x_hat, y_hat=np.cross(normal, x_hat), normal=normal)

    @classmethod
    def from_state(cls, rv):
        """The plane of the orbit through the ECI state rv (6,) [m, m/s] (normal along r x v)."""
        rv = as_vectors(rv, 'rv', 6)
        require(rv.shape == (6,), f'rv must have shape (6,), got {rv.shape}')
        return cls.from_normal(np.cross(rv[:3], rv[3:]))

    @classmethod
    def from_angles(cls, inclination, raan):
        """The plane of inclination i and right ascension of the ascending node Omega [rad]."""
        i, raan = float(inclination), float(raan)
        return cls.from_normal([np.sin(i) * np.sin(raan), -np.sin(i) * np.cos(raan), np.cos(i)])

    def _basis(self):
        return np.stack([self.x_hat, self.y_hat, self.normal])  # rows: ECI -> plane

    def to_plane(self, rv):
        """ECI state(s) (..., 6) -> in-plane coordinates (..., 6)."""
        rv = as_vectors(rv, 'rv', 6)
        basis = self._basis()
        return np.concatenate([rv[..., :3] @ basis.T, rv[..., 3:] @ basis.T], axis=-1)

    def to_eci(self, rv_plane):
        """In-plane coordinates (..., 6) -> ECI state(s) (..., 6)."""
        rv_plane = as_vectors(rv_plane, 'rv_plane', 6)
        basis = self._basis()
        return np.concatenate([rv_plane[..., :3] @ basis, rv_plane[..., 3:] @ basis], axis=-1)

    def polar_angle(self, rv):
        """theta [rad] in [0, 2 pi) of the ECI position(s) of rv (..., 6) in this plane."""
        plane = self.to_plane(rv)
        return el.wrap_to_2pi(np.arctan2(plane[..., 1], plane[..., 0]))

    def out_of_plane_angle(self, rv):
        """Angle [rad] (...,) between the orbit normal r x v of rv (..., 6) and this plane's normal."""
        rv = as_vectors(rv, 'rv', 6)
        h = np.cross(rv[..., :3], rv[..., 3:])
        cos_angle = h @ self.normal / np.linalg.norm(h, axis=-1)
        return np.arccos(np.clip(cos_angle, -1.0, 1.0))


def planar_state(a, e, argp, theta, mu):
    """In-plane state(s) (..., 6) [m, m/s] at polar angle theta on the orbit (a, e, argp) (classical argp:
    nu = theta - argp), prograde in the plane. a [m], angles [rad]; Z and VZ are zero.
    """
    a, e, argp, theta = (as_finite(v, n) for v, n in zip((a, e, argp, theta), ('a', 'e', 'argp', 'theta')))
    require(a > 0, 'a must be > 0')
    require((e >= 0) & (e < 1), 'e must satisfy 0 <= e < 1')
    a, e, argp, theta = np.broadcast_arrays(a, e, argp, theta)
    nu = theta - argp
    semi_latus = a * (1.0 - e * e)
    ang_mom = np.sqrt(mu * semi_latus)
    radius = semi_latus / (1.0 + e * np.cos(nu))
    v_radial = mu / ang_mom * e * np.sin(nu)
    v_transverse = ang_mom / radius
    c, s = np.cos(theta), np.sin(theta)
    zeros = np.zeros_like(radius)
    return np.stack([radius * c, radius * s, zeros, v_radial * c - v_transverse * s,
                     v_radial * s + v_transverse * c, zeros], axis=-1)


def planar_elements(rv, plane: OrbitPlane, mu):
    """Planar classical elements of ECI states rv (..., 6) in ``plane``: dict of arrays (...,).

    a [m], e [-], argp [rad] (argument of periapsis from x_hat, classical sense: nu = theta - argp;
    0 for a circular orbit), theta [rad] (polar angle of the position), nu [rad] (true anomaly),
    omega_paper [rad] (the paper's omega under its literal convention nu = theta + omega, i.e. -argp),
    r_perigee [m], r_apogee [m]. All angles in [0, 2 pi).
    """
    ecc = eccentricity_vector(rv, mu)
    e = np.linalg.norm(ecc, axis=-1)
    basis_x, basis_y = ecc @ plane.x_hat, ecc @ plane.y_hat
    argp = el.wrap_to_2pi(np.arctan2(basis_y, basis_x))
    argp = np.where(e > 0, argp, 0.0)
    a = semi_major_axis(rv, mu)
    theta = plane.polar_angle(rv)
    return dict(a=a, e=e, argp=argp, theta=theta, nu=el.wrap_to_2pi(theta - argp),
                omega_paper=el.wrap_to_2pi(-argp), r_perigee=a * (1.0 - e), r_apogee=a * (1.0 + e))
