"""Gauss control matrix (22)-(23) in equinoctial elements, and the RTN <-> ECI rotation.

RTN frame (the frame of (22), errata): u_r along r, u_theta = h_hat x r_hat (transverse, in the
orbit plane, *not* along the velocity unless the orbit is circular), u_h along h = r x v.
B is exact (to first order in the impulse) for *osculating* elements; applying it to mean elements
is the approximation of (21).
"""

from __future__ import annotations

import numpy as np

from ._checks import as_vectors
from .elements import cartesian_to_equinoctial, check_cartesian, check_equinoctial, true_longitude


def gauss_matrix(x, mu):
    """B(x) of eq. (22) (..., 6, 3): d x / dt = B(x) u for an acceleration u = [u_r, u_theta, u_h] [m/s^2].

    x: osculating equinoctial elements [a, h, k, p, q, lam] (..., 6); mu [m^3/s^2]. L of (23) is the
    true longitude nu + omega + Omega. The lam row excludes the Keplerian n (drift, not control).
    For an impulse dv_rtn [m/s], the element jump is B(x) dv_rtn to first order.
    """
    x = check_equinoctial(x)
    a, h, k, p, q = (x[..., i] for i in range(5))
    big_l = true_longitude(x)
    cl, sl = np.cos(big_l), np.sin(big_l)
    n = np.sqrt(mu / a ** 3)
    eta2 = np.sqrt(1.0 - h * h - k * k)
    eta3 = 1.0 + p * p + q * q
    w = 1.0 + k * cl + h * sl
    c = eta2 / (n * a)            # = sqrt(semi-latus rectum / mu)
    cw = c / w
    node_term = p * cl - q * sl
    zero = np.zeros_like(a)
    rows = [
        [2.0 / (n * eta2) * (k * sl - h * cl), 2.0 * w / (n * eta2), zero],
        [-c * cl, cw * (h + (1.0 + w) * sl), -cw * k * node_term],
        [c * sl, cw * (k + (1.0 + w) * cl), cw * h * node_term],
        [zero, zero, cw * eta3 * sl / 2.0],
        [zero, zero, cw * eta3 * cl / 2.0],
        [-cw * (w * (h * sl + k * cl) / (1.0 + eta2) + 2.0 * eta2),
         -cw * (1.0 + w) / (1.0 + eta2) * (h * cl - k * sl),
         -cw * node_term],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def rtn_to_eci_matrix(rv):
    """Rotation (..., 3, 3) whose columns are r_hat, theta_hat = h_hat x r_hat, h_hat in ECI.

    rv: Cartesian ECI state (..., 6) [m, m/s]. A vector in RTN maps to ECI as ``M @ v_rtn``.
    """
    rv = as_vectors(rv, 'rv', 6)
    r, v = rv[..., :3], rv[..., 3:]
    r_hat = r / np.linalg.norm(r, axis=-1, keepdims=True)
    ang_mom = np.cross(r, v)
    norm_h = np.linalg.norm(ang_mom, axis=-1, keepdims=True)
    if np.any(norm_h == 0):
        raise ValueError('rv: r and v are parallel, the RTN frame is undefined')
    h_hat = ang_mom / norm_h
    theta_hat = np.cross(h_hat, r_hat)
    return np.stack([r_hat, theta_hat, h_hat], axis=-1)


def rtn_to_eci(vector_rtn, rv):
    """Vector(s) (..., 3) given in the RTN frame of state rv (..., 6) -> ECI components."""
    vector_rtn = as_vectors(vector_rtn, 'vector_rtn', 3)
    return np.einsum('...ij,...j->...i', rtn_to_eci_matrix(rv), vector_rtn)


def eci_to_rtn(vector_eci, rv):
    """Vector(s) (..., 3) in ECI -> components in the RTN frame of state rv (..., 6)."""
    vector_eci = as_vectors(vector_eci, 'vector_eci', 3)
    return np.einsum('...ji,...j->...i', rtn_to_eci_matrix(rv), vector_eci)


def gauss_matrix_from_cartesian(rv, mu):
    """B (..., 6, 3) at the osculating elements of Cartesian ECI state rv (..., 6), acting on RTN."""
    return gauss_matrix(cartesian_to_equinoctial(check_cartesian(rv, mu), mu), mu)
