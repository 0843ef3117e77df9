"""Attitude plant with zero-order-held dipoles: the batch simulation's ZOH path reproduced step by step.

Also the single-spacecraft plant of the attitude plant node (``SpacecraftPlant``: integer-ns time,
full inertia tensor, the scalar derivative of ``gnc_core.attitude.scalar``): its sub-step rule is
gnc_core.detumble.simulate's, its derivative is the vectorised composition to round-off, torque-free
motion conserves energy and inertial angular momentum, and it agrees with ``AttitudePlant``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc_core.attitude import field as geomag
from gnc_core.attitude import quaternion as quat
from gnc_core.attitude import scalar
from gnc_core.attitude.plant import AttitudePlant, OrbitConfig, SpacecraftPlant, inertia_tensor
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


# -- the single-spacecraft plant (the attitude plant node's) -------------------------------------

NS = 1_000_000_000
CASE_B_RATE = [0.604, -0.760, -0.384]
CASE_B_QUATERNION = [-0.062, 0.925, -0.007, 0.375]
CASE_B_MOMENTS = [0.33, 0.37, 0.35]


def case_b_orbit(neglect_field_rotation=False) -> OrbitConfig:
    """Case B as the node's default parameters give it: 7021 km, 5855 s, 65 deg, unstated angles 0."""
    return OrbitConfig(7021.0e3, 5855.0, math.radians(65.0), 0.0, 0.0, 0.0, geomag.PAPER_DIPOLE,
                       neglect_field_rotation)


def spacecraft_plant(neglect_field_rotation=False) -> SpacecraftPlant:
    return SpacecraftPlant(CASE_B_MOMENTS, CASE_B_RATE, CASE_B_QUATERNION,
                           case_b_orbit(neglect_field_rotation))


def test_substep_rule_is_the_core_simulations():
    model = spacecraft_plant()
    rate = float(np.linalg.norm(CASE_B_RATE))   # 1.0440 rad/s
    assert model.substeps(0.2) == math.ceil(0.2 * rate / 0.1) == 3
    assert model.substeps(1.0) == 11
    slow = model.state.copy()
    slow[:3] *= 1e-3
    assert model.substeps(1.0, slow) == 1 and model.substeps(20.0, slow) == 4   # max_step 5 s


def test_scalar_derivative_is_the_core_composition_to_round_off():
    """scalar.derivative (speed) against rigid_body.state_derivative + rotate + torque."""
    rng = np.random.default_rng(4)
    inertia = inertia_tensor([0.33, 0.02, -0.01, 0.02, 0.37, 0.005, -0.01, 0.005, 0.35])
    inverse = np.linalg.inv(inertia)
    for _ in range(200):
        y = np.concatenate([rng.normal(0, 1, 3), quat.normalize(rng.normal(0, 1, 4))])
        m, b_orbit = rng.normal(0, 2, 3), rng.normal(0, 3e-5, 3)
        rate = rng.uniform(0, 2e-3)
        b_body = quat.rotate(y[3:7], b_orbit)
        expected = rb.state_derivative(y, rb.magnetic_torque(m, b_body), inertia, inverse, rate)
        got = scalar.derivative(y.tolist(), m.tolist(), b_orbit.tolist(), scalar.rows(inertia),
                                scalar.rows(inverse), rate)
        assert np.allclose(got, expected, rtol=1e-13, atol=1e-15)


def test_scalar_rk4_step_and_norms_are_the_numpy_forms_bit_for_bit():
    """scalar.rk4_step / normalized / norm3 (the plant's per-tick path) give the same bits as
    rigid_body.rk4_step and the numpy norms they replaced: the recorded CSVs stay byte-identical."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        y = np.concatenate([rng.normal(0, 1, 3), quat.normalize(rng.normal(0, 1, 4))])
        a, h, t = rng.normal(0, 1, (7, 7)), rng.uniform(1e-3, 1.0), rng.uniform(0, 1e4)
        expected = rb.rk4_step(lambda time, state: np.sin(a @ state + time), t, y, h)
        got = scalar.rk4_step(lambda time, state: np.sin(a @ np.array(state) + time).tolist(),
                              t, y.tolist(), h)
        assert got == expected.tolist()
        expected[3:7] /= np.sqrt(np.sum(expected[3:7] ** 2))
        assert scalar.normalized(got) == expected.tolist()
        assert scalar.norm3(got) == float(np.sqrt(np.sum(np.asarray(got)[:3] ** 2)))


def test_torque_free_motion_conserves_energy_momentum_and_unit_quaternion():
    model = spacecraft_plant(neglect_field_rotation=True)   # inertial orbit frame
    inertia = model.inertia
    h0 = inertia @ model.omega
    energy0 = rb.kinetic_energy(model.omega, inertia)
    model.start(0)
    for k in range(1, 601):
        model.advance(k * NS // 5, np.zeros(3))      # 120 s at 0.2 s ticks, 3 sub-steps each
    h_inertial = quat.to_dcm(model.quaternion).T @ (inertia @ model.omega)
    q0 = np.asarray(CASE_B_QUATERNION) / np.linalg.norm(CASE_B_QUATERNION)
    h_inertial0 = quat.to_dcm(q0).T @ h0
    # measured: 2e-11 in energy, 5e-9 in |h| (0.1 rad per RK4 step, 1.04 rad/s, 120 s)
    assert abs(rb.kinetic_energy(model.omega, inertia) / energy0 - 1.0) < 1e-9
    assert np.max(np.abs(h_inertial - h_inertial0)) < 2e-8 * np.linalg.norm(h0)
    assert abs(np.linalg.norm(model.quaternion) - 1.0) < 1e-15


def test_spacecraft_plant_agrees_with_the_batched_attitude_plant():
    """The single-spacecraft plant (scalar derivative, integer-ns time) against AttitudePlant (the
    numpy composition, float time) on case B, 0.2 s holds for 120 s."""
    model = spacecraft_plant()
    o = model.orbit
    reference = AttitudePlant(
        CASE_B_RATE, CASE_B_QUATERNION, np.diag(model.inertia), radius=o.radius_m, period=o.period_s,
        inclination=o.inclination_rad, raan=o.raan_rad, beta_m=o.beta_m_rad,
        arg_lat0=o.arg_lat0_rad, dipole_model=geomag.PAPER_DIPOLE)
    rng = np.random.default_rng(7)
    model.start(0)
    for k in range(1, 601):
        dipole = rng.uniform(-2.0, 2.0, 3)
        model.advance(k * 200_000_000, dipole)
        reference.advance(0.2, dipole[None, :])
    assert np.max(np.abs(model.state - reference.state[0])) < 1e-12


def test_core_rejects_bad_inertia():
    for bad in ([0.33, -0.37, 0.35], [0.33, 0.01, 0, 0, 0.37, 0, 0, 0, 0.35], [1.0, 1.0]):
        with pytest.raises(ValueError):
            inertia_tensor(bad)
    assert np.allclose(inertia_tensor([1, 0.1, 0, 0.1, 2, 0, 0, 0, 2.5]),
                       [[1, 0.1, 0], [0.1, 2, 0], [0, 0, 2.5]])


# (omega [rad/s], quaternion, field [T]) tolerances: the dipole to round-off; the IGRF's parameter
# orbit is its 10 s table (interpolation error < 3e-4 nT = 3e-13 T), the orbit-state path ppigrf itself.
ORBIT_STATE_TOLERANCES = {'dipole': (1e-13, 1e-12, 1e-17), 'igrf': (1e-11, 1e-10, 1e-12)}


@pytest.mark.parametrize('field_model', ['dipole', 'igrf'])
def test_orbit_state_input_matches_the_parameter_orbit(field_model):
    """Orbit samples (r, v) in ECI of the same circular orbit every 0.2 s (Hermite arc between them)
    give the states of the Eq. (5) orbit to ~round-off (the node test's tolerances; the arc errs by
    ~3e-11 m per 0.2 s), and with the IGRF those of its orbit table."""
    import datetime
    from gnc_core.attitude import igrf
    model = None if field_model == 'dipole' else igrf.IgrfModel(datetime.datetime(2025, 1, 1))
    o = OrbitConfig(7021.0e3, 5855.0, math.radians(65.0), math.radians(20.0), math.radians(50.0),
                    math.radians(30.0), geomag.PAPER_DIPOLE, igrf=model)
    tol_omega, tol_q, tol_b = ORBIT_STATE_TOLERANCES[field_model]
    sampled = SpacecraftPlant(CASE_B_MOMENTS, CASE_B_RATE, CASE_B_QUATERNION, o)
    reference = SpacecraftPlant(CASE_B_MOMENTS, CASE_B_RATE, CASE_B_QUATERNION, o)

    def orbit_at(t_ns):
        return geomag.circular_orbit_eci(t_ns / NS, o.radius_m, o.orbit_rate, o.inclination_rad,
                                         o.raan_rad, o.arg_lat0_rad)

    sampled.orbit_sample = (0.0, *orbit_at(0))
    sampled.start(0)
    reference.start(0)
    assert np.allclose(sampled.field_body(0.0), reference.field_body(0.0), rtol=0, atol=tol_b)
    dipole = [0.5, -0.3, 0.2]
    for k in range(1, 21):
        sampled.advance(k * 200_000_000, dipole, orbit_end=orbit_at(k * 200_000_000))
        reference.advance(k * 200_000_000, dipole)
        assert np.allclose(sampled.omega, reference.omega, rtol=0, atol=tol_omega), k
        assert np.allclose(sampled.quaternion, reference.quaternion, rtol=0, atol=tol_q), k
        assert np.allclose(sampled.field_body(k * 0.2), reference.field_body(k * 0.2), rtol=0,
                           atol=tol_b), k
