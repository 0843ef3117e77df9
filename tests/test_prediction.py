"""NMPC process models (guidance.prediction) against independent truth.

Truth: point mass + J2 written out here, integrated by scipy DOP853 at rtol 1e-12 through the
finite 30 s burn (constant ECI acceleration) and the coast; and the paper's own discretisation,
forward Euler at T_s = 0.1 s on the mean elements (Appendix B with the corrected drift (11)).
Expected model errors are the errata's (../shared/notes/paper-errata.md): the paper's model
(mean + long-periodic) mispredicts by ~10 km over 7266 s on the servicer's orbit and by ~24 km when
it also infers its mean state from an osculating one; the full first-order map by under 1 km.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gnc_core.guidance.prediction import MODELS, ProcessModel
from gnc_core.orbit import elements as el
from gnc_core.orbit import gauss, j2_mean, periodic
from gnc_core.orbit.constants import STANDARD

from _orbit_cases import SERVICER, TARGET, classical

MU = STANDARD.mu
BURN = 30.0
T_PAPER = 7266.4


def rhs(_t, y, acceleration):
    """Point mass + J2 (textbook form) plus a constant ECI acceleration."""
    mu, re, j2 = STANDARD.mu, STANDARD.r_e, STANDARD.j2
    r = np.linalg.norm(y[:3])
    c = 1.5 * j2 * mu * re ** 2 / r ** 4
    z2 = 5 * y[2] ** 2 / r ** 2
    acc = -mu * y[:3] / r ** 3 + c * y[:3] / r * np.array([z2 - 1, z2 - 1, z2 - 3]) + acceleration
    return np.concatenate([y[3:], acc])


def fly(rv0, dv, times, burn=BURN):
    """Truth states at ``times`` (> burn) after a finite burn dv [m/s] over [0, burn] from rv0."""
    after = solve_ivp(rhs, (0.0, burn), rv0, method='DOP853', rtol=1e-12, atol=1e-9, args=(dv / burn,)).y[:, -1]
    coast = solve_ivp(rhs, (burn, times[-1]), after, method='DOP853', t_eval=times, rtol=1e-12, atol=1e-9,
                      args=(np.zeros(3),))
    return coast.y.T


def servicer_state():
    return el.classical_to_cartesian(classical(SERVICER), MU)


def along_velocity(rv, magnitude):
    return magnitude * rv[3:] / np.linalg.norm(rv[3:])


FRACTIONS = np.linspace(0.0, 1.0, 11)[1:]


def position_errors(model_name, dvs, horizon):
    rv0 = servicer_state()
    dt, states, valid = ProcessModel(model_name).predict(rv0, dvs, horizon, FRACTIONS)
    assert np.all(valid)
    truth = np.stack([fly(rv0, dv, dt[0]) for dv in dvs])
    return np.linalg.norm(states[..., :3] - truth[..., :3], axis=-1)


def candidate_impulses():
    rv0 = servicer_state()
    return np.stack([np.zeros(3), along_velocity(rv0, 100.0), along_velocity(rv0, -200.0) + [0.0, 0.0, 30.0]])


# --- each model's prediction error against Cowell truth (errata magnitudes) ----------------------

def test_paper_model_from_osculating_feedback_is_off_by_about_24_km_over_7266_s():
    errors = position_errors('paper', candidate_impulses(), T_PAPER)
    # Errata: ~24 km when the mean state is inferred from the osculating one with the model's
    # long-periodic-only inverse (the short-period offset of the feedback, ~10 km-level in lambda
    # and a, is then read as a mean-state error). Measured 22.1, 24.4, 33.3 km (max over the span).
    assert np.all(errors.max(axis=1) > 15e3) and np.all(errors.max(axis=1) < 40e3), errors.max(axis=1)


def test_paper_model_knowing_the_true_mean_state_is_off_by_about_10_km():
    """The errata's other number: the satellite's true mean state x_mean (its osculating state is the
    full first-order image of x_mean), propagated by the paper's model (mean + long-periodic map,
    no feedback inversion): ~9-10 km over 7266 s, the short-periodic terms it leaves out."""
    model = ProcessModel('paper')
    x_mean = el.classical_to_equinoctial(classical(SERVICER))
    rv_true = ProcessModel('first_order').to_cartesian(x_mean)
    times = T_PAPER * FRACTIONS
    truth = solve_ivp(rhs, (0.0, T_PAPER), rv_true, method='DOP853', t_eval=times, rtol=1e-12, atol=1e-9,
                      args=(np.zeros(3),)).y.T
    predicted = model.to_cartesian(j2_mean.propagate_mean(x_mean, times, STANDARD))
    error = np.linalg.norm(predicted[:, :3] - truth[:, :3], axis=-1).max()
    # Same figure as tests/test_orbit_periodic.py (8-11 km there, over 121 samples).
    assert 8e3 < error < 11e3, error


def test_paper_models_error_in_the_separation_grows_with_the_last_horizon():
    """Why the paper's model misses by ~4 km in the paper and ~13 km in our rendezvous scenario: the
    designed reference's last horizon is 2,929 s (the perigee floor), the paper's 1,326.6 s (Table 2).
    From the reference's servicer state after impulse 4 and the target's state then, the paper model's
    error in the predicted servicer-target separation (both inferred from osculating states, as the
    guidance does) against DOP853 truth: 4.8 km after 1,326.6 s (the paper's ~4 km, 3 to 5) and
    12.4 km after 2,929 s (our Algorithm-1 miss: 13 km). The first-order model: 33 m and 119 m.
    Bounds: the paper's [3, 5] km range widened by 1.5 km for the different orbit; 10 km for the long
    horizon; 0.3 km for the first-order model (its second-order drift, errata)."""
    from gnc_core.guidance import design, table1
    servicer, target = table1.example_states(STANDARD)
    reference = design.design_reference(servicer, target, n_impulses=5, transfer_time=9000.0, constants=STANDARD,
                                        guesses=[design.table1_guess()])
    t4 = reference.impulse_times[3]
    rv_servicer, rv_target = reference.states_after[3], reference.target_state(t4)
    spans = np.array([table1.TABLE2_T_S[4], reference.coast_durations[4]])
    assert spans[1] > 2 * spans[0]
    times = np.concatenate([[0.0], spans])

    def truth(rv0):
        return solve_ivp(rhs, (0.0, spans[-1]), rv0, method='DOP853', t_eval=times, rtol=1e-12, atol=1e-9,
                         args=(np.zeros(3),)).y.T[1:]
    true_separation = truth(rv_servicer)[:, :3] - truth(rv_target)[:, :3]
    errors = {}
    for name in ('paper', 'first_order'):
        model = ProcessModel(name)
        predicted = model.coast(rv_servicer, spans)[:, :3] - model.coast(rv_target, spans)[:, :3]
        errors[name] = np.linalg.norm(predicted - true_separation, axis=-1)
    assert 3e3 < errors['paper'][0] < 6.5e3 and errors['paper'][1] > 10e3, errors
    assert np.all(errors['first_order'] < 300.0), errors


def test_first_order_model_is_off_by_under_1_km_over_7266_s():
    errors = position_errors('first_order', candidate_impulses(), T_PAPER)
    # Errata: 0.4-0.65 km near the equator (second-order J2 drift the mean rates lack), with or
    # without the feedback inversion. Measured 0.59, 0.54, 0.70 km.
    assert errors.max() < 1e3, errors.max(axis=1)


def test_cowell_model_matches_dop853_to_metres():
    errors = position_errors('cowell', candidate_impulses(), T_PAPER)
    # RK4 at 30 s steps (and 10 s through the burn): global error ~ step^4; measured 1.0-1.7 m over
    # 7266 s. 10 m is far below every model error that matters (~1 km).
    assert errors.max() < 10.0, errors.max(axis=1)


# --- the paper's Euler discretisation at T_s = 0.1 s ----------------------------------------------

def euler_paper(x0, dv_eci, horizon, step=0.1, burn=BURN):
    """Appendix B with the corrected drift (11): x <- x + T_s (A(x) + B(x) u) on the *mean* elements,
    u = dv / burn (ECI, taken to RTN at the mean state's Cartesian point) during the burn."""
    x = x0.copy()
    u_eci = dv_eci / burn
    for j in range(int(round(horizon / step))):
        rate = j2_mean.mean_element_rates(x, STANDARD)
        if j * step < burn - 1e-9:
            u_rtn = gauss.eci_to_rtn(u_eci, el.equinoctial_to_cartesian(x, MU))
            rate = rate + gauss.gauss_matrix(x, MU) @ u_rtn
        x = x + step * rate
    x[5] = el.wrap_to_2pi(x[5])
    return x


@pytest.mark.parametrize('dv_magnitude, tolerance', [(0.0, 0.01), (10.0, 20.0)])
def test_paper_model_agrees_with_the_papers_euler_discretisation(dv_magnitude, tolerance):
    model = ProcessModel('paper')
    rv0 = servicer_state()
    dv = along_velocity(rv0, dv_magnitude)
    horizon = 1900.0                                  # ~T_2 of Table 1
    x_euler = euler_paper(model.to_mean(rv0), dv, horizon)
    _, states, _ = model.predict(rv0, dv[None, :], horizon, [1.0])
    difference = np.linalg.norm(states[0, -1, :3] - model.to_cartesian(x_euler)[:3])
    # Coasting: Euler's O(T_s) error on (11) is harmless (errata); measured 0.1 mm over 1900 s.
    # With a 10 m/s burn the two differ by how the impulse enters the mean elements: B(x_mean) u on
    # the mean elements (21) versus the osculating re-map (O(J2 dv): measured 2.7 m; it grows with
    # dv, 82 m at 100 m/s, which is why the re-map is used). With the long-periodic map a_mean =
    # a_osc, so the errata's 0.13 % error in the mean a jump (a full first-order map) does not
    # arise here: the mean a jumps agree to 5.6e-5 (10 m/s) and 1.6e-4 (100 m/s).
    assert difference < tolerance, difference


@pytest.mark.parametrize('nu_deg', [0.0, 90.0, 180.0, 260.0])
def test_gauss_matrix_on_mean_elements_gets_the_mean_a_jump_wrong_by_about_0p13_percent(nu_deg):
    """Errata: B(x_mean) dv applied to mean elements (21) gets the mean semi-major-axis jump wrong by
    about 0.13 % under the full first-order map. Measured against the exact re-map, and net of B's
    own second-order error (B at the osculating elements, same dv): 0.11-0.17 %."""
    rv = el.classical_to_cartesian(classical(dict(SERVICER, nu=np.radians(nu_deg))), MU)
    x_mean = periodic.cartesian_to_mean(rv, STANDARD)
    dv = along_velocity(rv, 10.0)
    da_remap = periodic.apply_impulse_to_mean(x_mean, dv, STANDARD)[0] - x_mean[0]
    da_mean = (gauss.gauss_matrix(x_mean, MU) @ gauss.eci_to_rtn(dv, el.equinoctial_to_cartesian(x_mean, MU)))[0]
    da_osc = (gauss.gauss_matrix(el.cartesian_to_equinoctial(rv, MU), MU) @ gauss.eci_to_rtn(dv, rv))[0]
    relative = abs(da_mean - da_osc) / abs(da_remap)
    assert 5e-4 < relative < 3e-3, relative


# --- the burn: finite, constant-acceleration, as an equivalent midpoint impulse -------------------

@pytest.mark.parametrize('magnitude', [100.0, 800.0])
def test_mean_models_handle_the_30_s_burn_as_accurately_as_an_impulse_can(magnitude):
    """The mean models replace the finite burn by an equivalent impulse at its midpoint. Compared
    with the first-order model's prediction of a true impulse at the midpoint (same model, same
    span), the finite-burn prediction differs from the truth's finite burn by no more than the
    model's own error: the burn handling adds nothing measurable."""
    rv0 = servicer_state()
    dv = along_velocity(rv0, magnitude)
    horizon = 1900.0
    _, states, _ = ProcessModel('first_order').predict(rv0, dv[None, :], horizon, [1.0])
    truth_finite = fly(rv0, dv, np.array([horizon]))[0]
    # Truth for the plain midpoint impulse, to show the size of what the correction removes.
    mid = solve_ivp(rhs, (0.0, BURN / 2), rv0, method='DOP853', rtol=1e-12, atol=1e-9, args=(np.zeros(3),)).y[:, -1]
    mid[3:] += dv
    truth_impulse = solve_ivp(rhs, (BURN / 2, horizon), mid, method='DOP853', rtol=1e-12, atol=1e-9,
                              args=(np.zeros(3),)).y[:, -1]
    plain_midpoint_error = np.linalg.norm(truth_impulse[:3] - truth_finite[:3])
    model_error = np.linalg.norm(states[0, -1, :3] - truth_finite[:3])
    # Plain midpoint impulse: radial velocity error n^2 dv burn^2 / 12, measured 17 m (100 m/s) and
    # 115 m (800 m/s) after 1900 s. The model with the gradient-corrected impulse stays within its
    # first-order error (< 1 km) of the finite-burn truth.
    assert plain_midpoint_error > 10.0 * magnitude / 100.0
    assert model_error < 1e3, model_error


def test_mean_model_prediction_equals_the_orbit_libraries_impulse_remap():
    """Feedback and impulse path: inverse map of the feedback, mean propagation to the burn
    midpoint, impulse added to the osculating state, re-map (orbit.periodic.apply_impulse_to_mean),
    mean propagation, forward map. The prediction's faster inverse (warm start) must agree."""
    rv0 = servicer_state()
    dv = along_velocity(rv0, 150.0) + np.array([5.0, -3.0, 2.0])
    model = ProcessModel('first_order')
    horizon = 2000.0
    _, states, _ = model.predict(rv0, dv[None, :], horizon, [1.0])
    x_mid = j2_mean.propagate_mean(periodic.cartesian_to_mean(rv0, STANDARD), BURN / 2, STANDARD)
    r_mid = periodic.mean_to_cartesian(x_mid, STANDARD)[:3]
    # The equivalent impulse of a 30 s burn: (I + G burn^2/24) dv, G the point-mass gravity gradient.
    r_hat = r_mid / np.linalg.norm(r_mid)
    gradient = MU / np.linalg.norm(r_mid) ** 3 * (3 * np.outer(r_hat, r_hat) - np.eye(3))
    dv_equivalent = dv + BURN ** 2 / 24 * gradient @ dv
    x_after = periodic.apply_impulse_to_mean(x_mid, dv_equivalent, STANDARD)
    expected = periodic.mean_to_cartesian(j2_mean.propagate_mean(x_after, horizon - BURN / 2, STANDARD), STANDARD)
    # Both inverses converge to ~1e-12 relative; 1 mm over 2000 s.
    assert np.linalg.norm(states[0, -1, :3] - expected[:3]) < 1e-3


# --- batches --------------------------------------------------------------------------------------

@pytest.mark.parametrize('name', MODELS)
def test_a_batch_with_different_horizons_matches_each_candidate_alone(name):
    model = ProcessModel(name)
    rv0 = servicer_state()
    dvs = candidate_impulses()
    horizons = np.array([900.0, 1500.0, 2600.0])
    dt, states, _ = model.predict(rv0, dvs, horizons, FRACTIONS)
    for index in range(3):
        dt_one, one, _ = model.predict(rv0, dvs[index:index + 1], horizons[index], FRACTIONS)
        assert np.allclose(dt_one[0], dt[index])
        # Cowell: each candidate takes the batch's step count, so its steps differ when alone
        # (RK4 error ~1 m); the mean models are closed-form up to the inverse map's stopping test,
        # which is batch-wide (measured 2e-5 m).
        assert np.abs(one[0, :, :3] - states[index, :, :3]).max() < (5.0 if name == 'cowell' else 1e-3)
    truth = fly(rv0, dvs[2], dt[2])
    # Each at its own level: paper ~20 km, first order < 1 km (measured 0.28), Cowell metres.
    tolerance = {'paper': 40e3, 'first_order': 1e3, 'cowell': 10.0}[name]
    assert np.linalg.norm(states[2, :, :3] - truth[:, :3], axis=-1).max() < tolerance


@pytest.mark.parametrize('name', MODELS)
def test_an_escaping_candidate_is_flagged_and_does_not_spoil_the_batch(name):
    rv0 = servicer_state()
    dvs = np.stack([np.zeros(3), along_velocity(rv0, 4000.0)])   # +4 km/s: hyperbolic
    _, states, valid = ProcessModel(name).predict(rv0, dvs, 1000.0, FRACTIONS)
    assert valid.tolist() == [True, False]
    assert np.all(np.isnan(states[1])) and np.all(np.isfinite(states[0]))


@pytest.mark.parametrize('name', MODELS)
def test_target_coast_matches_truth(name):
    rv_target = el.classical_to_cartesian(classical(TARGET), MU)
    times = np.array([600.0, 1300.0, 2000.0])
    truth = solve_ivp(rhs, (0.0, times[-1]), rv_target, method='DOP853', t_eval=times, rtol=1e-12, atol=1e-9,
                      args=(np.zeros(3),)).y.T
    error = np.linalg.norm(ProcessModel(name).coast(rv_target, times)[:, :3] - truth[:, :3], axis=-1).max()
    # Circular 7500 km target over 2000 s; measured: paper 20.1 km (its long-periodic-only inverse
    # reads the target's short-period offset in a as a mean-a error: along-track drift), first
    # order 95 m, Cowell 0.15 m.
    assert error < {'paper': 40e3, 'first_order': 0.3e3, 'cowell': 2.0}[name], error


def test_bad_input_is_refused_naming_the_argument():
    model = ProcessModel('first_order')
    rv0 = servicer_state()
    with pytest.raises(ValueError, match='ProcessModel.name'):
        ProcessModel('euler')
    with pytest.raises(ValueError, match='burn_duration'):
        ProcessModel('paper', burn_duration=0.0)
    with pytest.raises(ValueError, match='dv_eci'):
        model.predict(rv0, np.full((2, 3), np.nan), 1000.0, FRACTIONS)
    with pytest.raises(ValueError, match='horizon'):
        model.predict(rv0, np.zeros((1, 3)), 20.0, FRACTIONS)
    with pytest.raises(ValueError, match='fractions'):
        model.predict(rv0, np.zeros((1, 3)), 1000.0, [0.5, 0.2])
    with pytest.raises(ValueError, match='rv0'):
        model.predict(rv0[:5], np.zeros((1, 3)), 1000.0, FRACTIONS)
