"""Attitude plant with zero-order-held dipoles: the batch simulation's ZOH path reproduced step by step."""

from __future__ import annotations

import numpy as np
import pytest

from gnc_core.attitude.plant import AttitudePlant
from gnc_core.attitude import rigid_body as rb
from gnc_core.detumble import laws, paper_cases
from gnc_core.detumble import simulate as sim


def plant_for(case, **overrides):
    keys = ('radius', 'period', 'inclination', 'raan', 'beta_m', 'arg_lat0', 'dipole_model')
    return AttitudePlant(case['omega0'], case['q0'], case['moments'], **{k: case[k] for k in keys}, **overrides)


def test_plant_with_a_sampled_rate_law_reproduces_the_batch_zero_order_hold():
    # What a plant node + controller node do: sample the state every control period, compute (14),
    # saturate, hold. The batch simulation (fused kernel) does the same arithmetic in another
    # order, so the two agree to round-off (measured 7e-16 rad/s over 1320 steps): tolerance
    # 1e-13 rad/s (a wrong hold, step or sample time gives differences > 1e-4).
    period, duration = 1.0, 120.0
    case = paper_cases.case_b(duration / paper_cases.PERIOD)
    batch = sim.simulate(**dict(case, control_period=period), record_interval=period)
    plant = plant_for(case)
    gain = batch.gain
    rates = [np.linalg.norm(plant.omega_body, axis=-1)]
    for _ in range(int(duration / period)):
        command = laws.rate_feedback(plant.omega_body, plant.field_body(), gain)
        plant.advance(period, laws.saturate(command, paper_cases.MAX_DIPOLE)[0])
        rates.append(np.linalg.norm(plant.omega_body, axis=-1))
    batch_rates = np.linalg.norm(batch.history['omega'][0], axis=-1)
    assert np.allclose(batch.history['t'], np.arange(0.0, duration + period / 2, period), atol=1e-9)
    assert np.max(np.abs(np.concatenate(rates) - batch_rates)) < 1e-13


def test_torque_free_plant_conserves_inertial_angular_momentum():
    # Zero dipole: h fixed in inertial space (tolerance: the RK4 accuracy bound of the rigid-body tests).
    case = paper_cases.case_b(1.0)
    plant = plant_for(case)
    h0 = rb.inertial_angular_momentum(0.0, plant.state, plant.inertia, plant.orbit_rate)
    for _ in range(30):
        plant.advance(10.0, np.zeros((1, 3)))
    h1 = rb.inertial_angular_momentum(plant.t, plant.state, plant.inertia, plant.orbit_rate)
    assert np.linalg.norm(h1 - h0) < 1e-6 * np.linalg.norm(h0)
    assert plant.t == pytest.approx(300.0)


def test_field_rate_of_the_plant_matches_a_difference_of_its_field():
    # Over 1e-3 s of torque-free motion b_B changes by b_dot * dt + O(dt^2 |w|^2 |b|).
    case = paper_cases.case_b(1.0)
    plant = plant_for(case)
    before, rate = plant.field_body(), plant.field_body_rate()
    plant.advance(1e-3, np.zeros((1, 3)))
    difference = (plant.field_body() - before) / 1e-3
    assert np.max(np.abs(difference - rate)) < 2e-3 * np.max(np.abs(rate))


@pytest.mark.parametrize(
    'call, name',
    [
        (lambda p: p.advance(1.0, [[np.nan, 0.0, 0.0]]), 'dipole_body'),
        (lambda p: p.advance(0.0, [[0.0, 0.0, 0.0]]), 'interval'),
    ],
)
def test_bad_commands_are_rejected_without_touching_the_state(call, name):
    plant = plant_for(paper_cases.case_b(1.0))
    state = plant.state.copy()
    with pytest.raises(ValueError, match=name):
        call(plant)
    assert np.array_equal(plant.state, state)


def test_bad_construction_is_rejected():
    case = paper_cases.case_b(1.0)
    with pytest.raises(ValueError, match='inertia'):
        plant_for(dict(case, moments=[0.33, 0.0, 0.35]))
    with pytest.raises(ValueError, match='period'):
        plant_for(dict(case, period=-1.0))
    with pytest.raises(ValueError, match='omega0'):
        plant_for(dict(case, omega0=[[np.nan, 0.0, 0.0]]))
