"""Gauss control matrix (orbit.gauss, paper eqs. 22-23) against finite differences of the osculating elements."""

from __future__ import annotations

import numpy as np
import pytest

from gnc_core.orbit import elements as el
from gnc_core.orbit import gauss
from gnc_core.orbit.constants import STANDARD

from _orbit_cases import CASES, DEG, classical

MU = STANDARD.mu
STEP = 1e-2  # [m/s] finite-difference impulse


def element_jump(rv, dv_eci):
    """Osculating equinoctial elements after an impulse dv_eci minus before (lam difference wrapped)."""
    before = el.cartesian_to_equinoctial(rv, MU)
    after = el.cartesian_to_equinoctial(np.concatenate([rv[..., :3], rv[..., 3:] + dv_eci], -1), MU)
    jump = after - before
    jump[..., 5] = el.wrap_to_pi(jump[..., 5])
    return jump


def central_difference(rv, direction_eci):
    """d x / d(dv) along a unit ECI direction by central differences with a 1 cm/s impulse."""
    return (element_jump(rv, STEP * direction_eci) - element_jump(rv, -STEP * direction_eci)) / (2 * STEP)


def states():
    extra = dict(a=8000e3, e=0.2, i=30 * DEG, raan=250 * DEG, argp=300 * DEG, nu=170 * DEG)
    equatorial_eccentric = dict(a=7200e3, e=0.1, i=0.0, raan=0.0, argp=45 * DEG, nu=10 * DEG)
    cases = list(CASES.values()) + [extra, equatorial_eccentric]
    return np.stack([el.classical_to_cartesian(classical(c), MU) for c in cases])


def test_gauss_matrix_equals_the_finite_difference_of_the_osculating_elements():
    rv = states()
    b = gauss.gauss_matrix(el.cartesian_to_equinoctial(rv, MU), MU)
    frame = gauss.rtn_to_eci_matrix(rv)
    for column in range(3):
        fd = central_difference(rv, frame[..., column])
        # Central differences: truncation ~ (STEP / v)^2 ~ 2e-12 relative; round-off ~ eps * |x| / STEP,
        # i.e. ~1e-7 s for a (|a| = 7e6 m) against entries ~2e3 s, and ~1e-13 for the others against
        # entries ~1e-4 s/m. So 1e-6 of each row's largest entry (plus 1e-12 s/m) is generous yet
        # far below any error in a coefficient (a wrong term is >= 1e-3 of the row here).
        row_scale = np.abs(b).max(axis=-1)
        assert np.all(np.abs(fd - b[..., column]) <= 1e-6 * row_scale + 1e-12), (column, fd - b[..., column])


def test_frame_of_22_is_rtn_not_the_velocity_direction():
    # Errata: u_theta is h_hat x r_hat. A velocity-aligned second axis is tilted from it by the
    # flight-path angle (11 deg at e = 0.2, nu = 90 deg), which changes the in-plane rows by
    # percents: thousands of times the 1e-6 tolerance of the finite-difference test above.
    case = dict(a=8000e3, e=0.2, i=30 * DEG, raan=250 * DEG, argp=300 * DEG, nu=90 * DEG)
    rv = el.classical_to_cartesian(classical(case), MU)
    b = gauss.gauss_matrix(el.cartesian_to_equinoctial(rv, MU), MU)
    v_hat = rv[3:] / np.linalg.norm(rv[3:])
    fd_along_velocity = central_difference(rv, v_hat)
    mismatch = np.abs(fd_along_velocity[:3] - b[:3, 1]) / np.abs(b[:3]).max(axis=-1)  # a, h, k rows
    assert mismatch.min() > 1e-3 and mismatch.max() > 1e-2, mismatch


def test_element_jump_of_a_real_impulse_is_b_times_dv_to_second_order():
    rv = states()
    x = el.cartesian_to_equinoctial(rv, MU)
    b = gauss.gauss_matrix(x, MU)
    frame = gauss.rtn_to_eci_matrix(rv)
    dv_rtn = np.array([3.0, -7.0, 5.0])  # [m/s]
    errors = []
    for scale in (1.0, 2.0):
        jump = element_jump(rv, scale * np.einsum('...ij,j->...i', frame, dv_rtn))
        errors.append(np.abs(jump - np.einsum('...ij,j->...i', b, scale * dv_rtn))[..., 0])
    # First-order map: the residual is quadratic in dv (doubling dv quadruples it, within 10 %).
    assert np.allclose(errors[1] / errors[0], 4.0, rtol=0.1)


def test_rtn_frame_is_a_right_handed_rotation_with_the_stated_axes():
    rv = states()
    m = gauss.rtn_to_eci_matrix(rv)
    assert np.allclose(np.einsum('...ji,...jk->...ik', m, m), np.eye(3), atol=1e-14)
    assert np.allclose(np.linalg.det(m), 1.0, atol=1e-14)
    r, v = rv[..., :3], rv[..., 3:]
    assert np.allclose(m[..., 0], r / np.linalg.norm(r, axis=-1, keepdims=True), atol=1e-15)
    h = np.cross(r, v)
    assert np.allclose(m[..., 2], h / np.linalg.norm(h, axis=-1, keepdims=True), atol=1e-15)
    v_rtn = gauss.eci_to_rtn(v, rv)
    assert np.allclose(v_rtn[..., 2], 0.0, atol=1e-9)            # no normal velocity
    assert np.all(v_rtn[..., 1] > 0)                              # prograde transverse velocity
    assert np.allclose(gauss.rtn_to_eci(v_rtn, rv), v, atol=1e-9)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='shape'):
        gauss.gauss_matrix([7e6, 0, 0], MU)
    with pytest.raises(ValueError, match='parallel'):
        gauss.rtn_to_eci_matrix([7e6, 0, 0, 1.0, 0, 0])
    with pytest.raises(ValueError, match='NaN'):
        gauss.rtn_to_eci([np.nan, 0, 0], [7e6, 0, 0, 0, 7e3, 0])
