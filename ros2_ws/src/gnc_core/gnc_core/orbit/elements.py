"""Element conversions: equinoctial <-> classical <-> Cartesian ECI, and Kepler's equation (SI, rad).

Element arrays have shape (..., 6); every function is vectorised over the leading axes.

- Equinoctial (paper eqs. 1-2, Broucke & Cefola 1972): ``[a, h, k, p, q, lam]`` with
  h = e sin(omega+Omega), k = e cos(omega+Omega), p = tan(i/2) sin(Omega), q = tan(i/2) cos(Omega),
  lam = M + omega + Omega (mean longitude). Non-singular for e = 0 and i = 0 (singular only for
  the retrograde equatorial orbit i = pi, which is refused).
- Classical (paper eqs. 3-5): ``[a, e, i, Omega, omega, M]`` with the mean anomaly M. Where an angle is
  undefined the convention of (3)-(5) with atan2(0, 0) = 0 applies: Omega = 0 for i = 0,
  omega + Omega = 0 (longitude of perigee) for e = 0, so M then carries the argument of latitude.
- Cartesian: ``[x, y, z, vx, vy, vz]`` in ECI [m, m/s].

a [m]; angles [rad]; mu [m^3/s^2]. Only elliptic orbits (0 <= e < 1, a > 0) are supported.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_finite, as_vectors, require

TWO_PI = 2.0 * np.pi
_KEPLER_TOL = 1e-14
_KEPLER_ERROR = 1e-15   # [rad] bound on the error Newton's last step leaves (equinoctial solver)
_KEPLER_MAX_ITER = 60


def wrap_to_pi(angle):
    """Angle(s) wrapped to (-pi, pi] [rad]."""
    wrapped = wrap_to_2pi(np.asarray(angle, dtype=float) + np.pi) - np.pi
    return np.where(wrapped == -np.pi, np.pi, wrapped)


def wrap_to_2pi(angle):
    """Angle(s) wrapped to [0, 2 pi) [rad].

    angle - 2 pi floor(angle / 2 pi): the same numbers as numpy's ``mod`` for angles in [-2 pi, 4 pi)
    (one correctly rounded addition of 0 or +-2 pi), beyond it within the angle's own round-off; a
    quarter of ``mod``'s time on arrays.
    """
    angle = np.asarray(angle, dtype=float)
    return angle - TWO_PI * np.floor(angle / TWO_PI)


# --- Kepler's equation ---------------------------------------------------------------------------

def _check_eccentricity(e, name='e'):
    e = as_finite(e, name)
    require((e >= 0) & (e < 1), f'{name} must satisfy 0 <= {name} < 1 (elliptic orbits only)')
    return e


def eccentric_from_mean_anomaly(mean_anomaly, e):
    """Solve Kepler's equation E - e sin E = M for E by vectorised Newton iteration [rad].

    The start E0 = M + e sin M (or pi for e > 0.8) converges for every 0 <= e < 1; the result
    satisfies the equation to ~1e-15 rad and lies in the same 2 pi branch as M wrapped to (-pi, pi].
    """
    e = _check_eccentricity(e)
    m = wrap_to_pi(as_finite(mean_anomaly, 'mean_anomaly'))
    m, e = np.broadcast_arrays(m, e)
    big_e = np.where(e > 0.8, np.pi * np.sign(m + (m == 0)), m + e * np.sin(m))
    for _ in range(_KEPLER_MAX_ITER):
        step = (big_e - e * np.sin(big_e) - m) / (1.0 - e * np.cos(big_e))
        big_e = big_e - step
        if np.all(np.abs(step) < _KEPLER_TOL):
            break
    return big_e


def true_from_eccentric_anomaly(eccentric_anomaly, e):
    """True anomaly nu from the eccentric anomaly E [rad] (half-angle form, no quadrant loss)."""
    e = _check_eccentricity(e)
    big_e = as_finite(eccentric_anomaly, 'eccentric_anomaly')
    beta = np.sqrt(1.0 - e * e)
    return np.arctan2(beta * np.sin(big_e), np.cos(big_e) - e)


def eccentric_from_true_anomaly(true_anomaly, e):
    """Eccentric anomaly E from the true anomaly nu [rad]."""
    e = _check_eccentricity(e)
    nu = as_finite(true_anomaly, 'true_anomaly')
    beta = np.sqrt(1.0 - e * e)
    return np.arctan2(beta * np.sin(nu), e + np.cos(nu))


def true_from_mean_anomaly(mean_anomaly, e):
    """True anomaly nu [rad] in (-pi, pi] from the mean anomaly M [rad]."""
    return true_from_eccentric_anomaly(eccentric_from_mean_anomaly(mean_anomaly, e), e)


def mean_from_true_anomaly(true_anomaly, e):
    """Mean anomaly M [rad] in (-pi, pi] from the true anomaly nu [rad]."""
    big_e = eccentric_from_true_anomaly(true_anomaly, e)
    return wrap_to_pi(big_e - e * np.sin(big_e))


def eccentric_longitude(h, k, mean_longitude):
    """Solve the equinoctial Kepler equation lam = F + h cos F - k sin F for F [rad] (vectorised Newton).

    F = E + omega + Omega (modulo 2 pi); defined for e = 0 (then F = lam), which is why the
    equinoctial conversions use it instead of E.
    """
    h, k = as_finite(h, 'h'), as_finite(k, 'k')
    require(h * h + k * k < 1.0, 'h, k must satisfy h^2 + k^2 < 1 (elliptic orbits only)')
    lam = as_finite(mean_longitude, 'mean_longitude')
    lam, h, k = np.broadcast_arrays(lam, h, k)
    return _kepler_longitude(h, k, lam)[0]


def _kepler_longitude(h, k, lam):
    """(F, cos F, sin F) solving lam = F + h cos F - k sin F, without input checks (elliptic h, k).

    Newton's iteration in F is the classical one in E = F - varpi (varpi = omega + Omega), from the
    same start: E0 = M + e sin M, i.e. F0 = lam + k sin lam - h cos lam, or E0 = +-pi where e > 0.8
    (as ``eccentric_from_mean_anomaly``), so it converges for every 0 <= e < 1. A Newton step d leaves
    an error of at most e d^2 / (2 (1 - e)) (|f''| <= e, f' >= 1 - e): the iteration stops when that
    bound is below 1e-15 rad (the float spacing of angles near 2 pi), one iteration earlier than a
    test on the step itself. cos F and sin F of the result follow from those of the last iterate by
    the last step (to second order in it: exact to round-off), which saves a sine and a cosine.
    """
    e_sq = h * h + k * k
    big_f = lam + k * np.sin(lam) - h * np.cos(lam)
    eccentric = e_sq > 0.64
    if np.any(eccentric):
        lon_peri = np.arctan2(h, k)
        m = wrap_to_pi(lam - lon_peri)
        big_f = np.where(eccentric, lam - m + np.pi * np.sign(m + (m == 0)), big_f)
    e = np.sqrt(e_sq)
    remainder = e / (2.0 * (1.0 - e))
    for _ in range(_KEPLER_MAX_ITER):
        sin_f, cos_f = np.sin(big_f), np.cos(big_f)
        step = (big_f + h * cos_f - k * sin_f - lam) / (1.0 - h * sin_f - k * cos_f)
        big_f = big_f - step
        if np.all(remainder * step * step < _KEPLER_ERROR):
            break
    half_sq = 1.0 - 0.5 * step * step                     # cos(step) to second order
    return big_f, cos_f * half_sq + step * sin_f, sin_f * half_sq - step * cos_f


def _in_plane_equinoctial(a, h, k, cos_f, sin_f):
    """Position (X1, Y1) [m] in the equinoctial frame (f_hat, g_hat) from cos F, sin F of the eccentric
    longitude, and the in-plane map's coefficients (1 - h^2 b, 1 - k^2 b, h k b), b = 1 / (1 + eta)."""
    b = 1.0 / (1.0 + np.sqrt(1.0 - h * h - k * k))
    c_hh, c_kk, c_hk = 1.0 - h * h * b, 1.0 - k * k * b, h * k * b
    x1 = a * (c_hh * cos_f + c_hk * sin_f - k)
    y1 = a * (c_kk * sin_f + c_hk * cos_f - h)
    return x1, y1, (c_hh, c_kk, c_hk)


def true_longitude(x):
    """True longitude L = nu + omega + Omega [rad] in (-pi, pi] of equinoctial elements x (..., 6)."""
    x = as_vectors(x, 'x', 6)
    a, h, k = x[..., 0], x[..., 1], x[..., 2]
    _, cos_f, sin_f = _kepler_longitude(h, k, x[..., 5])
    x1, y1, _ = _in_plane_equinoctial(a, h, k, cos_f, sin_f)
    return np.arctan2(y1, x1)


def mean_longitude_from_true(h, k, true_lon):
    """Mean longitude lam [rad] from the true longitude L and h, k (inverse of ``true_longitude``)."""
    h, k = as_finite(h, 'h'), as_finite(k, 'k')
    true_lon = as_finite(true_lon, 'true_lon')
    eta = np.sqrt(1.0 - h * h - k * k)
    b = 1.0 / (1.0 + eta)
    cl, sl = np.cos(true_lon), np.sin(true_lon)
    # Unit-radius point on the orbit direction, then cos F, sin F from the inverse of the in-plane map
    # (its determinant is eta); the common positive factor r/a cancels in atan2.
    w = 1.0 + k * cl + h * sl                      # = p / r, p the semi-latus rectum
    x1, y1 = eta * eta * cl / w, eta * eta * sl / w  # (X1, Y1) / a
    cos_f = k + ((1.0 - k * k * b) * x1 - h * k * b * y1) / eta
    sin_f = h + ((1.0 - h * h * b) * y1 - h * k * b * x1) / eta
    big_f = np.arctan2(sin_f, cos_f)
    return wrap_to_pi(big_f + h * np.cos(big_f) - k * np.sin(big_f))


# --- validation of element sets -------------------------------------------------------------------

def check_equinoctial(x, name='x'):
    """Validate equinoctial elements (..., 6): finite, a > 0, h^2 + k^2 < 1. Returns a float array."""
    x = as_vectors(x, name, 6)
    require(x[..., 0] > 0, f'{name}: semi-major axis a must be > 0')
    require(x[..., 1] ** 2 + x[..., 2] ** 2 < 1, f'{name}: eccentricity sqrt(h^2 + k^2) must be < 1')
    return x


def check_classical(coe, name='coe'):
    """Validate classical elements (..., 6): finite, a > 0, 0 <= e < 1, 0 <= i < pi."""
    coe = as_vectors(coe, name, 6)
    require(coe[..., 0] > 0, f'{name}: semi-major axis a must be > 0')
    require((coe[..., 1] >= 0) & (coe[..., 1] < 1), f'{name}: eccentricity e must satisfy 0 <= e < 1')
    require((coe[..., 2] >= 0) & (coe[..., 2] < np.pi),
            f'{name}: inclination i must satisfy 0 <= i < pi (i = pi is singular in equinoctial elements)')
    return coe


def _check_mu(mu):
    require(np.isfinite(mu) and mu > 0, f'mu must be a positive finite number, got {mu!r}')


# --- equinoctial <-> classical (eqs. 1-5) ----------------------------------------------------------

def classical_to_equinoctial(coe):
    """Classical [a, e, i, Omega, omega, M] -> equinoctial [a, h, k, p, q, lam] (paper eqs. 1-2)."""
    coe = check_classical(coe)
    a, e, inc, raan, argp, mean_anom = np.moveaxis(coe, -1, 0)
    lon_peri = raan + argp
    t = np.tan(0.5 * inc)
    return np.stack([a, e * np.sin(lon_peri), e * np.cos(lon_peri), t * np.sin(raan), t * np.cos(raan),
                     wrap_to_2pi(lon_peri + mean_anom)], axis=-1)


def equinoctial_to_classical(x):
    """Equinoctial [a, h, k, p, q, lam] -> classical [a, e, i, Omega, omega, M] (paper eqs. 3-5).

    Omega, omega and M are wrapped to [0, 2 pi); the undefined angles of circular/equatorial
    orbits follow atan2(0, 0) = 0 (see module docstring).
    """
    x = check_equinoctial(x)
    a, h, k, p, q, lam = np.moveaxis(x, -1, 0)
    e = np.hypot(h, k)
    inc = 2.0 * np.arctan(np.hypot(p, q))
    raan = np.arctan2(p, q)
    lon_peri = np.arctan2(h, k)  # xi of eq. (5)
    return np.stack([a, e, inc, wrap_to_2pi(raan), wrap_to_2pi(lon_peri - raan),
                     wrap_to_2pi(lam - lon_peri)], axis=-1)


# --- equinoctial <-> Cartesian (Broucke & Cefola) --------------------------------------------------

def equinoctial_frame(p, q):
    """Unit vectors f_hat, g_hat, w_hat (..., 3) of the equinoctial frame in ECI.

    f_hat and g_hat span the orbit plane (f_hat at angle -Omega from the node line, so that the
    longitudes of the elements are measured from it); w_hat is the orbit normal r x v / |r x v|.
    """
    p, q = as_finite(p, 'p'), as_finite(q, 'q')
    f_hat, g_hat, w_hat = _frame_components(p, q)
    return np.stack(f_hat, axis=-1), np.stack(g_hat, axis=-1), np.stack(w_hat, axis=-1)


def _frame_components(p, q):
    """The ECI components of f_hat, g_hat, w_hat (three 3-tuples of arrays) of ``equinoctial_frame``."""
    pp, qq, pq2 = p * p, q * q, 2.0 * p * q
    inv = 1.0 / (1.0 + pp + qq)
    return (((1.0 - pp + qq) * inv, pq2 * inv, -2.0 * p * inv),
            (pq2 * inv, (1.0 + pp - qq) * inv, 2.0 * q * inv),
            (2.0 * p * inv, -2.0 * q * inv, (1.0 - pp - qq) * inv))


def equinoctial_to_cartesian(x, mu):
    """Equinoctial elements (..., 6) -> Cartesian ECI state [r, v] (..., 6) [m, m/s]."""
    x = check_equinoctial(x)
    _check_mu(mu)
    return _equinoctial_to_cartesian([x[..., i] for i in range(6)], mu)


def _equinoctial_to_cartesian(components, mu):
    """``equinoctial_to_cartesian`` of the 6 element components (arrays of one shape), without input checks
    (for the callers that validated them)."""
    a, h, k, p, q, lam = components
    _, cos_f, sin_f = _kepler_longitude(h, k, lam)
    x1, y1, (c_hh, c_kk, c_hk) = _in_plane_equinoctial(a, h, k, cos_f, sin_f)
    scale = np.sqrt(mu / a) / (1.0 - k * cos_f - h * sin_f)       # n a^2 / r, r = a (1 - k cos F - h sin F)
    vx1 = scale * (c_hk * cos_f - c_hh * sin_f)
    vy1 = scale * (c_kk * cos_f - c_hk * sin_f)
    f_hat, g_hat, _ = _frame_components(p, q)
    out = np.empty(np.shape(lam) + (6,))
    for i in range(3):
        out[..., i] = x1 * f_hat[i] + y1 * g_hat[i]
        out[..., 3 + i] = vx1 * f_hat[i] + vy1 * g_hat[i]
    return out


def check_cartesian(rv, mu, name='rv'):
    """Validate a Cartesian state (..., 6): finite, r != 0, bound (negative energy), r x v != 0."""
    rv = as_vectors(rv, name, 6)
    _check_mu(mu)
    r, v = rv[..., :3], rv[..., 3:]
    rn = np.linalg.norm(r, axis=-1)
    energy = 0.5 * np.sum(v * v, axis=-1) - mu / rn
    _require_orbit(rn, energy, np.linalg.norm(np.cross(r, v), axis=-1), name)
    return rv


def _require_orbit(radius, energy, angular_momentum, name):
    require(radius > 0, f'{name}: position must be non-zero')
    require(energy < 0, f'{name}: state is not on an elliptic orbit (specific energy >= 0)')
    require(angular_momentum > 0, f'{name}: r and v are parallel (rectilinear orbit)')


def cartesian_to_equinoctial(rv, mu):
    """Cartesian ECI state (..., 6) [m, m/s] -> equinoctial elements [a, h, k, p, q, lam].

    Non-singular for circular and equatorial orbits; refuses retrograde-equatorial states. The
    eccentric longitude comes from the in-plane position by inverting the in-plane map of
    ``_in_plane_equinoctial`` (a 2 x 2 system of determinant eta).
    """
    rv = as_vectors(rv, 'rv', 6)
    _check_mu(mu)
    x, y, z, vx, vy, vz = (rv[..., i] for i in range(6))
    radius = np.sqrt(x * x + y * y + z * z)
    v_sq = vx * vx + vy * vy + vz * vz
    hx, hy, hz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx      # angular momentum r x v
    h_norm = np.sqrt(hx * hx + hy * hy + hz * hz)
    with np.errstate(divide='ignore', invalid='ignore'):
        inv_r = 1.0 / radius
        _require_orbit(radius, 0.5 * v_sq - mu * inv_r, h_norm, 'rv')
    w_z = hz / h_norm
    require(w_z > -1.0 + 1e-12, 'rv: retrograde equatorial orbit (i = pi) is singular in equinoctial elements')
    a = 1.0 / (2.0 * inv_r - v_sq / mu)
    node = 1.0 / (h_norm + hz)                                         # 1 / (|h| (1 + w_z))
    p, q = hx * node, -hy * node
    f_hat, g_hat, _ = _frame_components(p, q)
    # Eccentricity vector (v x h) / mu - r / |r|, projected on f_hat and g_hat.
    ex = (vy * hz - vz * hy) / mu - x * inv_r
    ey = (vz * hx - vx * hz) / mu - y * inv_r
    ez = (vx * hy - vy * hx) / mu - z * inv_r
    k = ex * f_hat[0] + ey * f_hat[1] + ez * f_hat[2]
    h = ex * g_hat[0] + ey * g_hat[1] + ez * g_hat[2]
    # (X1 / a + k, Y1 / a + h) = M (cos F, sin F), M = [[1 - h^2 b, h k b], [h k b, 1 - k^2 b]], det M = eta.
    inv_a = 1.0 / a
    u = (x * f_hat[0] + y * f_hat[1] + z * f_hat[2]) * inv_a + k
    w = (x * g_hat[0] + y * g_hat[1] + z * g_hat[2]) * inv_a + h
    eta = np.sqrt(1.0 - h * h - k * k)
    b = 1.0 / (1.0 + eta)
    cos_f = ((1.0 - k * k * b) * u - h * k * b * w) / eta
    sin_f = ((1.0 - h * h * b) * w - h * k * b * u) / eta
    lam = wrap_to_2pi(np.arctan2(sin_f, cos_f) + h * cos_f - k * sin_f)
    return np.stack([a, h, k, p, q, lam], axis=-1)


# --- classical <-> Cartesian (eqs. 6-7) ------------------------------------------------------------

def perifocal_to_eci_matrix(inc, raan, argp):
    """Rotation Q (..., 3, 3) from the perifocal frame (x to periapsis, z along h) to ECI, eq. (7)."""
    ci, si = np.cos(inc), np.sin(inc)
    co, so = np.cos(raan), np.sin(raan)
    cw, sw = np.cos(argp), np.sin(argp)
    row0 = np.stack([cw * co - sw * ci * so, -sw * co - cw * ci * so, si * so], axis=-1)
    row1 = np.stack([cw * so + sw * ci * co, -sw * so + cw * ci * co, -si * co], axis=-1)
    row2 = np.stack([sw * si, cw * si, ci], axis=-1)
    return np.stack([row0, row1, row2], axis=-2)


def classical_to_cartesian(coe, mu):
    """Classical [a, e, i, Omega, omega, M] -> Cartesian ECI [r, v] via eqs. (6)-(7) [m, m/s]."""
    coe = check_classical(coe)
    _check_mu(mu)
    a, e, inc, raan, argp, mean_anom = np.moveaxis(coe, -1, 0)
    nu = true_from_mean_anomaly(mean_anom, e)
    ang_mom = np.sqrt(mu * a * (1.0 - e * e))
    radius = ang_mom ** 2 / mu / (1.0 + e * np.cos(nu))
    zeros = np.zeros_like(nu)
    r_pf = radius[..., None] * np.stack([np.cos(nu), np.sin(nu), zeros], axis=-1)
    v_pf = (mu / ang_mom)[..., None] * np.stack([-np.sin(nu), e + np.cos(nu), zeros], axis=-1)
    rot = perifocal_to_eci_matrix(inc, raan, argp)
    r = np.einsum('...ij,...j->...i', rot, r_pf)
    v = np.einsum('...ij,...j->...i', rot, v_pf)
    return np.concatenate([r, v], axis=-1)


def cartesian_to_classical(rv, mu):
    """Cartesian ECI [r, v] -> classical [a, e, i, Omega, omega, M] (through equinoctial elements)."""
    return equinoctial_to_classical(cartesian_to_equinoctial(rv, mu))
