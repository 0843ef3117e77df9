"""Constants and element conversions (orbit.constants, orbit.elements) against independent truth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import quad

from gnc_core.orbit import elements as el
from gnc_core.orbit.constants import PAPER, STANDARD, EarthConstants, constants_by_name

from _orbit_cases import CASES, DEG, angle_diff, classical

MU = STANDARD.mu
RNG_SEED = 20261212


def random_classical(n, rng, e_max=0.9):
    """A random batch of classical elements covering e in [0, e_max), i in [0, 179 deg)."""
    return np.stack([rng.uniform(6.6e6, 4.2e7, n), rng.uniform(0, e_max, n), rng.uniform(0, 179 * DEG, n),
                     rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n)], -1)


# --- constants -------------------------------------------------------------------------------------

def test_constant_sets_hold_the_published_values():
    # Exact values from the issue (standard) and the paper's Sections 2.1-2.2 (paper), in SI.
    assert (STANDARD.mu, STANDARD.r_e, STANDARD.j2) == (398600.4418e9, 6378.137e3, 1.08263e-3)
    assert (PAPER.mu, PAPER.r_e, PAPER.j2) == (398601.2e9, 6371e3, 1.0826e-3)
    assert constants_by_name('paper') is PAPER and constants_by_name('standard') is STANDARD
    # J of eq. (10) = 3 mu J2 R_e^2 / 4, computed by hand here.
    assert STANDARD.j2_strength == pytest.approx(0.75 * 398600.4418e9 * 1.08263e-3 * 6378.137e3 ** 2, rel=1e-15)


def test_constant_sets_are_frozen_and_checked():
    with pytest.raises(dataclasses.FrozenInstanceError):
        STANDARD.mu = 1.0
    for bad, field in ((dict(mu=-1.0, r_e=1.0, j2=0.0), 'mu'), (dict(mu=1.0, r_e=float('nan'), j2=0.0), 'r_e'),
                       (dict(mu=1.0, r_e=1.0, j2=-1e-3), 'j2')):
        with pytest.raises(ValueError, match=f'EarthConstants.{field}'):
            EarthConstants(**bad)
    with pytest.raises(ValueError, match='unknown set'):
        constants_by_name('wgs72')
    assert STANDARD.with_j2_scaled(0.1).j2 == pytest.approx(1.08263e-4, rel=1e-15)


# --- Kepler's equation -----------------------------------------------------------------------------

def test_kepler_solution_satisfies_the_equation_for_all_eccentricities():
    m = np.linspace(-np.pi, np.pi, 721)
    for e in (0.0, 1e-9, 0.05, 0.5, 0.9, 0.99):
        big_e = el.eccentric_from_mean_anomaly(m, e)
        # Newton stops below 1e-14 rad; the residual is round-off of |E| <= pi (a few 1e-16 * pi).
        # (M = -pi and pi are the same point: compare modulo 2 pi.)
        assert np.max(np.abs(angle_diff(big_e - e * np.sin(big_e), m))) < 5e-15


def test_kepler_matches_the_textbook_example():
    # Vallado, Fundamentals of Astrodynamics, Example 2-1: M = 235.4 deg, e = 0.4 -> E = 220.512074767522 deg.
    big_e = el.eccentric_from_mean_anomaly(235.4 * DEG, 0.4)
    assert np.degrees(big_e) % 360 == pytest.approx(220.512074767522, abs=1e-10)


@pytest.mark.parametrize('e', [0.0, 0.05, 0.3, 0.8])
def test_mean_anomaly_equals_the_time_integral_of_the_true_anomaly_rate(e):
    # Independent truth: dM/dnu = (1 - e^2)^(3/2) / (1 + e cos nu)^2 (Kepler's second law) integrated by quad.
    for nu in np.linspace(-3.0, 3.0, 13):
        integral, _ = quad(lambda x: (1 - e * e) ** 1.5 / (1 + e * np.cos(x)) ** 2, 0.0, nu, epsabs=1e-13, epsrel=1e-13)
        # quad's 1e-13 tolerance sets the comparison's; the conversions themselves are exact to ~1e-15.
        assert el.mean_from_true_anomaly(nu, e) == pytest.approx(integral, abs=1e-12)
        assert el.true_from_mean_anomaly(integral, e) == pytest.approx(nu, abs=1e-11)


def test_equinoctial_kepler_and_true_longitude_are_consistent():
    rng = np.random.default_rng(RNG_SEED)
    coe = random_classical(500, rng)
    x = el.classical_to_equinoctial(coe)
    big_f = el.eccentric_longitude(x[:, 1], x[:, 2], x[:, 5])
    # The equation itself (round-off level) and F = E + omega + Omega.
    assert np.max(np.abs(angle_diff(big_f + x[:, 1] * np.cos(big_f) - x[:, 2] * np.sin(big_f), x[:, 5]))) < 1e-13
    big_e = el.eccentric_from_mean_anomaly(coe[:, 5], coe[:, 1])
    assert np.max(np.abs(angle_diff(big_f, big_e + coe[:, 3] + coe[:, 4]))) < 1e-12
    true_lon = el.true_longitude(x)
    nu = el.true_from_mean_anomaly(coe[:, 5], coe[:, 1])
    assert np.max(np.abs(angle_diff(true_lon, nu + coe[:, 3] + coe[:, 4]))) < 1e-11
    assert np.max(np.abs(angle_diff(el.mean_longitude_from_true(x[:, 1], x[:, 2], true_lon), x[:, 5]))) < 1e-11


# --- round trips -----------------------------------------------------------------------------------

def test_classical_equinoctial_round_trip_random_batch():
    rng = np.random.default_rng(RNG_SEED)
    coe = random_classical(2000, rng)
    back = el.equinoctial_to_classical(el.classical_to_equinoctial(coe))
    assert np.allclose(back[:, :3], coe[:, :3], rtol=1e-13, atol=1e-13)
    # Angles: round-off of atan2/tan, amplified by 1/e for omega and M (e >= ~1e-4 in this draw).
    assert np.max(np.abs(angle_diff(back[:, 3:], coe[:, 3:])) * np.maximum(coe[:, 1:2], 1e-3)) < 1e-12


def test_circular_and_equatorial_orbits_keep_the_defined_angles():
    # e = 0: only omega + M (argument of latitude) is defined; i = 0: only Omega + omega + M.
    coe = np.array([[7e6, 0.0, 0.3, 1.0, 2.0, 0.5], [7e6, 0.1, 0.0, 1.0, 2.0, 0.5], [7e6, 0.0, 0.0, 1.0, 2.0, 0.5]])
    back = el.equinoctial_to_classical(el.classical_to_equinoctial(coe))
    assert np.allclose(back[:, :3], coe[:, :3], atol=1e-15)
    assert abs(angle_diff(back[0, 3], 1.0)) < 1e-15 and abs(angle_diff(back[0, 4] + back[0, 5], 2.5)) < 1e-14
    assert abs(angle_diff(back[1, 3] + back[1, 4], 3.0)) < 1e-14 and abs(angle_diff(back[1, 5], 0.5)) < 1e-14
    assert abs(angle_diff(back[2, 3:].sum(), 3.5)) < 1e-14
    # And the Cartesian state is the same whatever the split of the undefined angles.
    split = coe.copy()
    split[:, 3:] = back[:, 3:]
    assert np.allclose(el.classical_to_cartesian(split, MU), el.classical_to_cartesian(coe, MU), rtol=0, atol=1e-7)


def test_cartesian_round_trips_random_batch():
    rng = np.random.default_rng(RNG_SEED + 1)
    coe = random_classical(2000, rng)
    x = el.classical_to_equinoctial(coe)
    rv = el.equinoctial_to_cartesian(x, MU)
    x_back = el.cartesian_to_equinoctial(rv, MU)
    # a: relative round-off of vis-viva amplified by 1/(1 - e) for r near apogee, well under 1e-11.
    assert np.allclose(x_back[:, 0], x[:, 0], rtol=1e-11)
    assert np.allclose(x_back[:, 1:5], x[:, 1:5], atol=1e-12)
    assert np.max(np.abs(angle_diff(x_back[:, 5], x[:, 5]))) < 1e-11
    rv_back = el.equinoctial_to_cartesian(x_back, MU)
    scale = np.linalg.norm(rv[:, :3], axis=-1, keepdims=True)
    assert np.max(np.abs(rv_back[:, :3] - rv[:, :3]) / scale) < 1e-12
    # And cartesian -> classical -> cartesian through the other path (eqs. 6-7).
    rv_cl = el.classical_to_cartesian(el.cartesian_to_classical(rv, MU), MU)
    assert np.max(np.abs(rv_cl[:, :3] - rv[:, :3]) / scale) < 1e-11


def test_the_two_cartesian_conversions_agree():
    # Broucke-Cefola's equinoctial formulas and the perifocal rotation of eqs. (6)-(7) are
    # independent derivations of the same map: agreement to round-off checks both.
    rng = np.random.default_rng(RNG_SEED + 2)
    coe = random_classical(2000, rng)
    rv_eq = el.equinoctial_to_cartesian(el.classical_to_equinoctial(coe), MU)
    rv_cl = el.classical_to_cartesian(coe, MU)
    assert np.max(np.abs(rv_eq[:, :3] - rv_cl[:, :3]) / coe[:, :1]) < 1e-12
    assert np.max(np.abs(rv_eq[:, 3:] - rv_cl[:, 3:]) / np.linalg.norm(rv_cl[:, 3:], axis=-1, keepdims=True)) < 1e-12


def test_cartesian_state_obeys_the_two_body_closed_forms():
    rng = np.random.default_rng(RNG_SEED + 3)
    coe = random_classical(1000, rng)
    a, e, inc, raan, argp, m = coe.T
    rv = el.equinoctial_to_cartesian(el.classical_to_equinoctial(coe), MU)
    r, v = rv[:, :3], rv[:, 3:]
    rn, vn = np.linalg.norm(r, axis=-1), np.linalg.norm(v, axis=-1)
    big_e = el.eccentric_from_mean_anomaly(m, e)
    assert np.allclose(rn, a * (1 - e * np.cos(big_e)), rtol=1e-13)             # orbit equation
    assert np.allclose(vn ** 2, MU * (2 / rn - 1 / a), rtol=1e-12)              # vis-viva
    ang_mom = np.cross(r, v)
    assert np.allclose(np.linalg.norm(ang_mom, axis=-1), np.sqrt(MU * a * (1 - e * e)), rtol=1e-12)
    normal = np.stack([np.sin(inc) * np.sin(raan), -np.sin(inc) * np.cos(raan), np.cos(inc)], -1)
    assert np.allclose(ang_mom / np.linalg.norm(ang_mom, axis=-1, keepdims=True), normal, atol=1e-12)
    ecc_vec = np.cross(v, ang_mom) / MU - r / rn[:, None]
    node = np.stack([np.cos(raan), np.sin(raan), np.zeros_like(raan)], -1)
    peri_dir = np.cos(argp)[:, None] * node + np.sin(argp)[:, None] * np.cross(normal, node)
    assert np.allclose(ecc_vec, e[:, None] * peri_dir, atol=1e-11)


def test_circular_equatorial_state_by_hand():
    # a = 7000 km, e = 0, i = 0, lam = 90 deg: r on +y, v along -x with the circular speed.
    rv = el.equinoctial_to_cartesian([7e6, 0, 0, 0, 0, np.pi / 2], MU)
    speed = np.sqrt(MU / 7e6)
    assert np.allclose(rv, [0, 7e6, 0, -speed, 0, 0], atol=1e-8)
    x = el.cartesian_to_equinoctial(rv, MU)
    assert np.allclose(x, [7e6, 0, 0, 0, 0, np.pi / 2], rtol=1e-14, atol=1e-14)


def test_paper_cases_round_trip_through_every_path():
    for name, case in CASES.items():
        coe = classical(case)
        rv = el.classical_to_cartesian(coe, MU)
        assert np.allclose(el.equinoctial_to_cartesian(el.cartesian_to_equinoctial(rv, MU), MU), rv,
                           rtol=0, atol=1e-6), name


# --- bad input -------------------------------------------------------------------------------------

@pytest.mark.parametrize('bad, match', [
    ([7e6, 0.1, 0.1, 0, 0], r'shape \(\.\.\., 6\)'),
    ([7e6, np.nan, 0.1, 0, 0, 0], 'NaN'),
    ([-7e6, 0.1, 0.1, 0, 0, 0], 'semi-major axis'),
    ([7e6, -0.1, 0.1, 0, 0, 0], 'eccentricity'),
    ([7e6, 1.0, 0.1, 0, 0, 0], 'eccentricity'),
    ([7e6, 0.1, np.pi, 0, 0, 0], 'inclination'),
])
def test_bad_classical_elements_are_refused(bad, match):
    with pytest.raises(ValueError, match=match):
        el.classical_to_equinoctial(bad)


def test_bad_equinoctial_and_cartesian_input_is_refused():
    with pytest.raises(ValueError, match='eccentricity'):
        el.equinoctial_to_cartesian([7e6, 0.8, 0.8, 0, 0, 0], MU)
    with pytest.raises(ValueError, match='energy'):
        el.cartesian_to_equinoctial([7e6, 0, 0, 0, 12e3, 0], MU)   # above escape speed
    with pytest.raises(ValueError, match='parallel'):
        el.cartesian_to_equinoctial([7e6, 0, 0, 1e3, 0, 0], MU)
    with pytest.raises(ValueError, match='mu'):
        el.equinoctial_to_cartesian([7e6, 0, 0, 0, 0, 0], -1.0)
    with pytest.raises(ValueError, match='Inf'):
        el.cartesian_to_equinoctial([7e6, 0, np.inf, 0, 7e3, 0], MU)
