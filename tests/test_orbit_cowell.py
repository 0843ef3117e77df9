"""Cowell propagation (orbit.cowell) against scipy DOP853, potential gradients and the J2 invariants."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import eval_legendre

from gnc_core.orbit import cowell
from gnc_core.orbit import elements as el
from gnc_core.orbit.constants import STANDARD

from _orbit_cases import CASES, classical

MU, RE, J2 = STANDARD.mu, STANDARD.r_e, STANDARD.j2
T_PAPER = 7266.4


def textbook_potential(r):
    """V = -mu/r [1 - J2 (R/r)^2 P2(sin(latitude))] with the Legendre polynomial from scipy."""
    radius = np.linalg.norm(r, axis=-1)
    return -MU / radius * (1.0 - J2 * (RE / radius) ** 2 * eval_legendre(2, r[..., 2] / radius))


def textbook_rhs(_t, y):
    """Point mass + J2 in the form of Vallado eq. 8-30 / Curtis eq. 12.30, written out independently."""
    x, yy, z, vx, vy, vz = y
    r = np.sqrt(x * x + yy * yy + z * z)
    c = 1.5 * J2 * MU * RE ** 2 / r ** 4
    ax = -MU * x / r ** 3 + c * x / r * (5 * z * z / r ** 2 - 1)
    ay = -MU * yy / r ** 3 + c * yy / r * (5 * z * z / r ** 2 - 1)
    az = -MU * z / r ** 3 + c * z / r * (5 * z * z / r ** 2 - 3)
    return [vx, vy, vz, ax, ay, az]


def initial_states():
    return np.stack([el.classical_to_cartesian(classical(c), MU) for c in CASES.values()])


def truth(rv0, times):
    """scipy DOP853 at rtol 1e-12 of the textbook equations, one state at a time."""
    out = []
    for state in rv0:
        sol = solve_ivp(textbook_rhs, (times[0], times[-1]), state, method='DOP853', t_eval=times,
                        rtol=1e-12, atol=1e-9)
        out.append(sol.y.T)
    return np.stack(out, axis=1)


def test_acceleration_is_minus_the_gradient_of_the_textbook_potential():
    rng = np.random.default_rng(7)
    r = rng.normal(size=(50, 3))
    r *= rng.uniform(6.5e6, 4e7, size=(50, 1)) / np.linalg.norm(r, axis=-1, keepdims=True)
    step = 10.0  # [m]: truncation ~ step^2 V''' / 6 ~ 1e-12 m/s^2, round-off ~ eps |V| / step ~ 1e-9 m/s^2
    grad = np.zeros_like(r)
    for axis in range(3):
        d = np.zeros(3)
        d[axis] = step
        grad[:, axis] = (textbook_potential(r + d) - textbook_potential(r - d)) / (2 * step)
    acc = cowell.j2_acceleration(r, STANDARD)
    # The J2 part is ~1e-2 of 8 m/s^2: a 1e-8 m/s^2 tolerance resolves it to ~1e-6.
    assert np.max(np.abs(acc + grad)) < 1e-8
    j2_only = cowell.j2_acceleration(r, STANDARD, include_point_mass=False)
    assert np.max(np.abs(j2_only)) > 1e-3  # the check above does see the J2 term
    assert np.allclose(cowell.potential(r, STANDARD), textbook_potential(r), rtol=1e-14, atol=0)


@pytest.mark.parametrize('method, tol', [('rk4', 0.5), ('dop853', 1e-3)])
def test_propagation_matches_scipy_dop853_on_the_textbook_equations(method, tol):
    rv0 = initial_states()
    times = np.linspace(0.0, T_PAPER, 5)
    reference = truth(rv0, times)
    result = cowell.propagate(rv0, times, STANDARD, method=method)
    miss = np.linalg.norm(result[..., :3] - reference[..., :3], axis=-1)
    # rk4 at its default 10 s step: ~1.4 cm per orbit for the servicer, growing ~t^1 to 2 over
    # 1.3 orbits, highest on the lowest orbit; 0.5 m bounds it with margin and is still 1000x
    # below the km-level effects the orbit tests resolve. dop853 at rtol 1e-12: the truth's own
    # error (~1e-4 m) dominates: 1 mm.
    assert miss.max() < tol, miss.max()


def test_rk4_error_falls_with_the_fourth_power_of_the_step():
    rv0 = initial_states()[:1]
    times = np.array([0.0, 5900.0])
    reference = truth(rv0, times)
    errors = [np.linalg.norm(cowell.propagate_rk4(rv0, times, step=s)[-1, 0, :3] - reference[-1, 0, :3])
              for s in (40.0, 20.0)]
    assert 12.0 < errors[0] / errors[1] < 20.0  # 2^4 = 16


def test_energy_and_polar_angular_momentum_are_conserved():
    rv0 = initial_states()
    times = np.linspace(0.0, T_PAPER, 50)
    traj = cowell.propagate(rv0, times, STANDARD, method='dop853')
    energy = cowell.specific_energy(traj, STANDARD)
    hz = cowell.polar_angular_momentum(traj)
    # DOP853 at rtol 1e-12 keeps the invariants to ~1e-11 relative.
    assert np.max(np.abs(energy / energy[0] - 1)) < 1e-10
    assert np.max(np.abs(hz - hz[0]) / np.linalg.norm(np.cross(rv0[:, :3], rv0[:, 3:]), axis=-1)) < 1e-10
    # The check is sensitive: the Kepler energy alone and the full |r x v| are not conserved.
    kepler = 0.5 * np.sum(traj[..., 3:] ** 2, -1) - MU / np.linalg.norm(traj[..., :3], axis=-1)
    assert np.max(np.abs(kepler / kepler[0] - 1)) > 1e-5
    h_norm = np.linalg.norm(np.cross(traj[..., :3], traj[..., 3:]), axis=-1)
    assert np.max(np.abs(h_norm / h_norm[0] - 1)) > 1e-5
    # The fixed-step integrator at its default step: RK4 is not symplectic, so energy drifts
    # with its error (~1e-9 over this span at 10 s).
    traj_rk4 = cowell.propagate(rv0, times, STANDARD, method='rk4')
    energy_rk4 = cowell.specific_energy(traj_rk4, STANDARD)
    assert np.max(np.abs(energy_rk4 / energy_rk4[0] - 1)) < 1e-8


def test_without_j2_the_orbit_closes_after_one_period():
    rv0 = initial_states()
    kepler = STANDARD.with_j2_scaled(0.0)
    a = np.array([c['a'] for c in CASES.values()])
    for index, period in enumerate(2 * np.pi * np.sqrt(a ** 3 / MU)):
        final = cowell.propagate(rv0[index], np.array([0.0, period]), kepler, method='rk4', step=5.0)[-1]
        assert np.linalg.norm(final[:3] - rv0[index, :3]) < 1e-2  # rk4 at 5 s: ~1 mm per orbit


def test_batch_equals_one_by_one():
    rv0 = initial_states()
    times = np.array([0.0, 1000.0, 3000.0])
    batch = cowell.propagate(rv0, times, STANDARD)
    singles = np.stack([cowell.propagate(s, times, STANDARD) for s in rv0], axis=1)
    assert np.allclose(batch, singles, rtol=0, atol=1e-9)


def test_constant_extra_acceleration_changes_velocity_by_a_t():
    # Far from any gravity effect over 1 s: dv = a t to first order in t (gravity itself is
    # subtracted by propagating without the burn).
    rv0 = initial_states()[:1]
    burn = np.array([[0.1, -0.2, 0.3]])
    times = np.array([0.0, 1.0])
    with_burn = cowell.propagate(rv0, times, STANDARD, step=0.1, acceleration=burn)[-1]
    without = cowell.propagate(rv0, times, STANDARD, step=0.1)[-1]
    assert np.allclose(with_burn[:, 3:] - without[:, 3:], burn * 1.0, rtol=1e-6)
    assert np.allclose(with_burn[:, :3] - without[:, :3], burn * 0.5, rtol=1e-6)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='rv0'):
        cowell.propagate([7e6, 0, 0, 0, np.nan, 0], np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match='non-decreasing'):
        cowell.propagate([7e6, 0, 0, 0, 7e3, 0], np.array([1.0, 0.0]))
    with pytest.raises(ValueError, match='method'):
        cowell.propagate([7e6, 0, 0, 0, 7e3, 0], np.array([0.0, 1.0]), method='euler')
    with pytest.raises(ValueError, match='non-zero'):
        cowell.j2_acceleration([0.0, 0.0, 0.0])
