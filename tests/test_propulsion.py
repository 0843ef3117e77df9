"""gnc_core.propulsion without ROS: the per-burn limits the orbit plant refuses above and guidance plans within.

Truths: the rocket equation in closed form, m1 = m0 exp(-dv / (Isp g0)), checked against a numerical
integration of the mass flow (m' = -m a / (Isp g0) at constant acceleration a, scipy's DOP853);
Newton's F = m a for the thrust. Tolerances: 1e-12 relative for closed-form identities (a few
roundings of O(1e3) numbers), 1e-9 for the integration (rtol 1e-12 over one burn).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gnc_core.propulsion import G0, ROUND_OFF, Propulsion, within

PAPER = Propulsion()          # the NMPC paper's servicer: 10 kN, 354 kg, Isp 300 s, and our 220 kg of propellant


def burn_mass(m0, isp_s, acceleration, duration):
    """Mass [kg] after flying ``acceleration`` [m/s^2] for ``duration`` [s], by integrating the mass flow."""
    solution = solve_ivp(lambda _t, m: -m * acceleration / (isp_s * G0), (0.0, duration), [m0], method='DOP853',
                         rtol=1e-12, atol=1e-12)
    return float(solution.y[0, -1])


def test_the_papers_servicer_gives_the_figures_the_docs_quote():
    assert PAPER.thrust_delta_v(30.0) == pytest.approx(847.4576271, rel=1e-9)    # 28.2 m/s^2 over 30 s
    assert PAPER.max_acceleration_mps2 == pytest.approx(28.24858757, rel=1e-9)
    assert PAPER.delta_v_capacity_mps == pytest.approx(300.0 * 9.80665 * math.log(354.0 / 134.0), rel=1e-12)
    assert round(PAPER.delta_v_capacity_mps) == 2858
    assert PAPER.burn_limit(30.0) == PAPER.thrust_delta_v(30.0)                   # the thrust binds first


def test_the_capacity_is_the_delta_v_that_burns_exactly_the_propellant():
    """Fly the whole capacity at constant acceleration (100 s): the integrated mass ends at the dry mass."""
    capacity = PAPER.delta_v_capacity_mps
    end = burn_mass(PAPER.mass_kg, PAPER.isp_s, capacity / 100.0, 100.0)
    assert end == pytest.approx(PAPER.dry_mass_kg, rel=1e-9)
    assert PAPER.propellant_left(capacity) == pytest.approx(0.0, abs=1e-9)
    assert PAPER.delta_v_left(capacity) == 0.0 and PAPER.delta_v_left(2 * capacity) == 0.0


@pytest.mark.parametrize('spent', [0.0, 500.0, 1700.0, 2800.0])
def test_the_delta_v_left_is_the_rocket_equation_over_the_propellant_left(spent):
    """After ``spent`` m/s (integrated mass flow), the rocket equation from the mass left to the dry mass."""
    mass = burn_mass(PAPER.mass_kg, PAPER.isp_s, spent / 50.0, 50.0) if spent else PAPER.mass_kg
    assert PAPER.mass_after(spent) == pytest.approx(mass, rel=1e-9)
    assert PAPER.propellant_left(spent) == pytest.approx(mass - PAPER.dry_mass_kg, rel=1e-8)
    closed_form = PAPER.isp_s * G0 * math.log(mass / PAPER.dry_mass_kg)
    assert PAPER.delta_v_left(spent) == pytest.approx(closed_form, rel=1e-9)


def test_the_thrust_limit_is_newtons_law_at_the_mass_at_the_burn_start():
    for duration in (1.0, 30.0, 600.0):
        most = PAPER.thrust_delta_v(duration)
        assert PAPER.mass_kg * most / duration == pytest.approx(PAPER.thrust_n, rel=1e-12)   # F = m a
    lighter = PAPER.thrust_delta_v(30.0, mass_kg=200.0)
    assert lighter == pytest.approx(10000.0 / 200.0 * 30.0, rel=1e-12) and lighter > PAPER.thrust_delta_v(30.0)


def test_the_burn_limit_is_the_smaller_of_the_two():
    small = Propulsion(propellant_kg=20.0)                 # capacity 300 g0 ln(354 / 334) = 171.1 m/s
    assert small.delta_v_capacity_mps == pytest.approx(300.0 * G0 * math.log(354.0 / 334.0), rel=1e-12)
    assert small.burn_limit(30.0) == small.delta_v_capacity_mps                 # the propellant binds
    assert small.burn_limit(30.0, spent_mps=100.0) == pytest.approx(small.delta_v_capacity_mps - 100.0, rel=1e-12)
    assert small.burn_limit(1.0) == pytest.approx(10000.0 / 354.0, rel=1e-12)   # a short burn: the thrust


def test_within_allows_round_off_only():
    assert within(847.0, 847.0) and within(847.0 * (1 + 0.5 * ROUND_OFF), 847.0)
    assert not within(847.0 * (1 + 2 * ROUND_OFF), 847.0)
    # a vector scaled onto the limit is within it whatever its last bits
    rng = np.random.default_rng(0)
    for _ in range(1000):
        dv = rng.normal(size=3) * 1e3
        scaled = dv * (847.457627 / np.linalg.norm(dv))
        assert within(float(np.linalg.norm(scaled)), 847.457627)


@pytest.mark.parametrize('fields, words', [
    (dict(propellant_kg=354.0), 'propellant_kg must be >= 0 and below mass_kg'),
    (dict(propellant_kg=-1.0), 'propellant_kg must be >= 0'),
    (dict(thrust_n=0.0), 'thrust_n must be finite and > 0'),
    (dict(isp_s=math.nan), 'isp_s must be finite and > 0'),
    (dict(mass_kg=math.inf), 'mass_kg must be finite and > 0'),
])
def test_a_bad_propulsion_is_refused_naming_the_field(fields, words):
    with pytest.raises(ValueError, match=words):
        Propulsion(**fields)
