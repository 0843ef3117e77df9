"""NMPC horizon problems (guidance.nmpc): (28)-(29) fixed final time, (30)-(31) free final time.

Truth: a known exact solution built independently of the code under test - a candidate impulse
d_dv* on top of a reference impulse, flown through the finite 30 s burn and the coast by scipy
DOP853 (point mass + J2 written out in tests/test_prediction.py, rtol 1e-12); its trajectory is
the reference X_d, so the tracking error of (28) is zero at d_dv* (up to the predictor's error).
For the last horizon, a target is placed (by integrating backwards from t0 + T*) so that it is
exactly at the servicer's position at T*, with a different velocity: zero miss at (d_dv*, T*).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gnc_core.guidance import ga, nmpc
from gnc_core.guidance.prediction import ProcessModel

from test_prediction import BURN, MU, along_velocity, fly, rhs, servicer_state

DELTA = np.array([4.0, -3.0, 2.0])          # d_dv* [m/s, ECI]
T_STAR = 1500.0                              # [s] the exact last horizon
HORIZON = 1300.0                             # [s] fixed horizon of (29)
BOX = 20.0                                   # [m/s] GA box on each correction component
RELATIVE_VELOCITY = np.array([60.0, -40.0, 25.0])   # target minus servicer at T* [m/s]


@pytest.fixture(scope='module')
def case():
    rv0 = servicer_state()
    dv_ref = along_velocity(rv0, -150.0)
    after = solve_ivp(rhs, (0.0, BURN), rv0, method='DOP853', rtol=1e-12, atol=1e-9,
                      args=((dv_ref + DELTA) / BURN,)).y[:, -1]
    coast = solve_ivp(rhs, (BURN, 4000.0), after, method='DOP853', rtol=1e-12, atol=1e-9, args=(np.zeros(3),),
                      dense_output=True)

    def reference(times):
        times = np.asarray(times, dtype=float)
        return np.moveaxis(coast.sol(times.ravel()), 0, -1).reshape(times.shape + (6,))

    at_t_star = reference(T_STAR)
    target_end = np.concatenate([at_t_star[:3], at_t_star[3:] + RELATIVE_VELOCITY])
    target0 = solve_ivp(rhs, (T_STAR, 0.0), target_end, method='DOP853', rtol=1e-12, atol=1e-9,
                        args=(np.zeros(3),)).y[:, -1]
    return dict(rv0=rv0, dv_ref=dv_ref, reference=reference, target0=target0)


# H with a negligible velocity block: the exact solution then has zero cost, not just zero miss.
POSITION_H = nmpc.Weights(Q=0.01 * np.eye(6), R=0.1 * np.eye(3), H=np.diag([10.0] * 3 + [1e-6] * 3))


def fixed_problem(case, model='cowell', **options):
    return nmpc.HorizonProblem(ProcessModel(model), case['rv0'], 0.0, HORIZON, case['dv_ref'], case['reference'],
                               dv_bound=BOX, **options)


def final_problem(case, model='cowell', weights=POSITION_H, **options):
    return nmpc.FinalHorizonProblem(ProcessModel(model), case['rv0'], 0.0, 1300.0, case['dv_ref'], case['reference'],
                                    case['target0'], weights=weights, dv_bound=BOX, horizon_bounds=(800.0, 2500.0),
                                    **options)


# --- the cost is minimal at the exact solution --------------------------------------------------

def test_fixed_horizon_cost_vanishes_at_the_exact_solution_and_grows_around_it(case):
    problem = fixed_problem(case)
    at_truth = problem(DELTA[None, :])[0]
    around = problem(DELTA + 0.1 * np.vstack([np.eye(3), -np.eye(3)]))
    # Cowell RK4 (30 s steps) vs DOP853: ~0.1 m over the horizon; measured cost 8e-9 (Q = I, km).
    # 0.1 m/s off moves the trajectory by ~0.1 km: measured costs 3.7e-3 to 7.7e-3.
    assert at_truth < 1e-5 and around.min() > 100 * at_truth, (at_truth, around)


def test_final_horizon_cost_vanishes_at_the_exact_solution_and_grows_around_it(case):
    problem = final_problem(case)
    x_star = np.append(DELTA, T_STAR)
    at_truth = problem(x_star[None, :])[0]
    around = problem(x_star + np.diag([0.1, 0.1, 0.1, 1.0]))
    # Measured 1.7e-7 at the truth. 1 s late at ~78 m/s relative speed is a 78 m miss:
    # 10 * 0.078^2 = 0.06 (measured 0.058); 0.1 m/s off costs 0.08-0.63.
    assert at_truth < 1e-5 and around.min() > 100 * at_truth, (at_truth, around)


# --- the GA recovers it ----------------------------------------------------------------------------

def test_ga_with_the_paper_horizon_settings_recovers_the_impulse(case):
    solution = fixed_problem(case).solve(ga.PAPER_HORIZON, rng=0)
    # The paper's GA (Z = 20, D = 100) in a 40 m/s box: measured within 0.10-0.33 m/s over 5 seeds
    # (the cost valley is long in the radial direction, where 0.1 m/s costs least); cost 0.006
    # against 28 for the zero correction.
    assert np.abs(solution.correction - DELTA).max() < 1.0, solution.correction - DELTA
    assert solution.cost < problem_cost_of_zero_correction(case) / 100


def problem_cost_of_zero_correction(case):
    return fixed_problem(case)(np.zeros((1, 3)))[0]


@pytest.fixture(scope='module')
def paper_final_solution(case):
    return final_problem(case, model='first_order').solve(ga.PAPER_FINAL, rng=0)


def test_ga_with_the_paper_final_settings_reaches_an_intercept(case, paper_final_solution):
    """With 4 decision variables and 3 miss components the intercepts form a curve in (d_dv, T_N);
    the paper's GA lands on it (near-zero miss) but only creeps along it towards the exact
    solution, where the small tracking term Q = 0.01 is least. Measured (first-order predictor,
    2 seeds): predicted miss 2.7-3.2 m, flown miss 7.9-8.6 m, T_N 145-153 s early, d_dv 4-5 m/s
    off, cost 0.32-0.36 against 6e-4 at the exact solution."""
    solution = paper_final_solution
    assert solution.feasible and solution.predicted_miss < 50.0, solution.predicted_miss
    servicer, target = flown_states(case, solution)
    # The flown miss adds the first-order model's error over 1350 s (~10 m here).
    assert np.linalg.norm(servicer[:3] - target[:3]) < 50.0
    # The velocity-matching last impulse is the predicted target-minus-servicer velocity at t_N;
    # measured within 0.01 m/s of the flown one.
    assert np.linalg.norm(solution.final_impulse - (target[3:] - servicer[3:])) < 0.1


def test_short_ga_and_polish_reach_a_lower_cost_than_the_papers_ga(case, paper_final_solution):
    """The faster configuration is not bought with a worse optimum: FAST_FINAL (Z = 50, D = 40) +
    polish, 2,140-2,170 evaluations against 20,100, reaches the exact solution's cost level here
    (measured 1.9e-5 over 3 seeds, against the paper GA's 0.32); FAST_HORIZON (Z = 20, D = 30) +
    polish, ~650 evaluations against 2,020, reaches 9.2e-5 on (29) where the paper's GA ends at
    8e-4 to 1.8e-2."""
    fast = final_problem(case, model='first_order').solve(nmpc.FAST_FINAL, rng=0, polish=True)
    assert fast.cost <= paper_final_solution.cost and fast.ga.evaluations < paper_final_solution.ga.evaluations / 4
    problem = fixed_problem(case, model='first_order')
    paper = problem.solve(ga.PAPER_HORIZON, rng=0)
    quick = problem.solve(nmpc.FAST_HORIZON, rng=0, polish=True)
    assert quick.cost <= paper.cost * (1 + 1e-9) and quick.ga.evaluations < paper.ga.evaluations / 2


def test_a_horizon_with_no_feasible_candidate_is_reported_not_raised(case):
    problem = nmpc.HorizonProblem(ProcessModel('first_order'), case['rv0'], 0.0, HORIZON,
                                  along_velocity(case['rv0'], 5000.0), case['reference'], dv_bound=BOX)
    solution = problem.solve(ga.PAPER_HORIZON, rng=0, polish=True)
    # Every candidate escapes (5 km/s +- 20 m/s): all costs inf, the GA stalls after 50 generations.
    assert not solution.feasible and solution.ga.stop_reason == 'stalled'


def flown_states(case, solution):
    """Servicer and target truth (DOP853) at t0 + the solution's horizon."""
    servicer = fly(case['rv0'], solution.dv, np.array([solution.horizon]))[0]
    target = solve_ivp(rhs, (0.0, solution.horizon), case['target0'], method='DOP853', rtol=1e-12, atol=1e-9,
                       args=(np.zeros(3),)).y[:, -1]
    return servicer, target


@pytest.mark.parametrize('kind, start', [('fixed', [0.0, 0.0, 0.0]), ('final', [0.0, 0.0, 0.0, 1300.0]),
                                         ('final', [-3.0, 3.0, -2.0, 1600.0])])
def test_polish_recovers_the_exact_solution(case, kind, start):
    """Not in the paper: Levenberg-Marquardt on the cost's residuals (used after the GA). From the
    reference impulse, or from where the paper's GA typically lands on the intercept curve, it
    reaches the exact solution. Measured (Cowell predictor): d_dv within 6e-5 m/s, T_N within
    1.1e-3 s, 32-123 evaluations."""
    problem = fixed_problem(case) if kind == 'fixed' else final_problem(case)
    x, cost, evaluations = problem.polish(np.array(start))
    exact = DELTA if kind == 'fixed' else np.append(DELTA, T_STAR)
    # RK4's ~0.1-1 m error over the horizon allows ~1e-4 m/s; 1e-3 m/s and 0.01 s leave margin.
    assert np.abs(x[:3] - exact[:3]).max() < 1e-3, x - exact
    if kind == 'final':
        assert abs(x[3] - T_STAR) < 0.01
    assert cost < 1e-7 and evaluations < 300


def test_ga_and_polish_with_the_first_order_predictor_in_the_last_horizon(case):
    solution = final_problem(case, model='first_order').solve(nmpc.FAST_FINAL, rng=0, polish=True)
    # The optimum moves by the model's error: measured d_dv 0.03 m/s, T_N 0.9 s early, predicted
    # miss 0.03 m, flown miss 7.5 m (the model's position error at t_N).
    assert np.abs(solution.correction - DELTA).max() < 0.1 and abs(solution.horizon - T_STAR) < 3.0
    servicer, target = flown_states(case, solution)
    assert np.linalg.norm(servicer[:3] - target[:3]) < 20.0
    assert np.linalg.norm(solution.final_impulse - RELATIVE_VELOCITY) < 0.5


def test_first_order_predictor_finds_the_impulse_to_its_model_error(case):
    solution = fixed_problem(case, model='first_order').solve(ga.PAPER_HORIZON, rng=0, polish=True)
    # Its ~0.1-0.3 km prediction error over 1300 s shifts the optimum by ~0.05 m/s (measured 0.051).
    assert np.abs(solution.correction - DELTA).max() < 0.2


# --- the cost's construction -------------------------------------------------------------------------

def test_midpoint_average_agrees_with_the_sum_over_the_0p1_s_samples(case):
    """(28) sums over the T_s = 0.1 s samples; the problem uses a 16-node midpoint rule on the coast.
    Independent evaluation: the model's states at every 0.1 s sample after the burn (13,000 points)."""
    model = ProcessModel('first_order')
    problem = fixed_problem(case, model='first_order')
    correction = DELTA + np.array([0.5, -0.3, 0.2])      # a non-zero tracking error
    dv = problem.impulses(correction[None, :])
    n_samples = int(round((HORIZON - BURN) / nmpc.SAMPLE_TIME))
    fractions = np.arange(1, n_samples + 1) / n_samples
    dt, states, _ = model.predict(case['rv0'], dv, HORIZON, fractions)
    error_km = (states[0] - case['reference'](dt[0])) / 1e3
    sample_mean = np.mean(np.sum(error_km ** 2, axis=-1))                 # Q = I
    tracking = problem.evaluate(correction[None, :])['tracking'][0]
    # Midpoint rule, 16 intervals of 79 s on a smooth error growing over ~1/4 orbit: measured 0.3 %.
    assert tracking == pytest.approx(sample_mean, rel=0.01)
    literal = fixed_problem(case, model='first_order', sum_mode='samples').evaluate(correction[None, :])
    # 'samples' mode is the literal sum of (28): T_bar times the mean, plus 300 burn samples of du.
    assert literal['tracking'][0] == pytest.approx(tracking * HORIZON / nmpc.SAMPLE_TIME, rel=1e-12)
    du = (dv[0] - case['dv_ref']) / BURN / 1e3
    assert literal['control'][0] == pytest.approx(BURN / nmpc.SAMPLE_TIME * 10.0 * du @ du, rel=1e-12)


def test_costs_are_in_the_papers_units(case):
    """A 1 km position error alone costs 1 under Q = I (km), whatever the SI internals."""
    problem = fixed_problem(case)
    shifted = lambda times: case['reference'](times) + np.array([1e3, 0, 0, 0, 0, 0])   # noqa: E731
    shifted_problem = nmpc.HorizonProblem(ProcessModel('cowell'), case['rv0'], 0.0, HORIZON, case['dv_ref'], shifted,
                                          dv_bound=BOX)
    tracking = shifted_problem.evaluate(DELTA[None, :])['tracking'][0]
    assert tracking == pytest.approx(1.0, abs=2e-3)   # cross term with the ~1 m RK4 error: < 2e-3
    assert problem.evaluate(DELTA[None, :])['control'][0] == pytest.approx(
        HORIZON and BURN / HORIZON * 10.0 * np.sum((DELTA / BURN / 1e3) ** 2), rel=1e-12)


def test_impulse_bound_is_a_projection_onto_the_ball(case):
    dv_max = 152.0
    problem = fixed_problem(case, dv_max=dv_max)
    population = np.random.default_rng(0).uniform(-BOX, BOX, (50, 3))
    impulses = problem.impulses(population)
    norms = np.linalg.norm(impulses, axis=1)
    assert norms.max() <= dv_max * (1 + 1e-12)
    raw = case['dv_ref'] + population
    inside = np.linalg.norm(raw, axis=1) <= dv_max
    assert np.allclose(impulses[inside], raw[inside])
    # Outside: same direction, on the sphere.
    outside = ~inside
    assert np.allclose(impulses[outside] / dv_max, raw[outside] / np.linalg.norm(raw[outside], axis=1)[:, None])
    # The GA's answer respects the bound.
    assert np.linalg.norm(problem.solve(ga.PAPER_HORIZON, rng=0).dv) <= dv_max * (1 + 1e-12)


def test_impossible_candidates_cost_infinity(case):
    problem = nmpc.HorizonProblem(ProcessModel('first_order'), case['rv0'], 0.0, HORIZON, case['dv_ref'],
                                  case['reference'], dv_bound=5000.0)
    escape = along_velocity(case['rv0'], 4500.0)
    costs = problem(np.stack([DELTA, escape]))
    assert np.isfinite(costs[0]) and costs[1] == np.inf


def test_paper_weights_and_kepler_reference():
    assert np.array_equal(nmpc.PAPER_TRACKING_WEIGHTS.Q, np.eye(6))
    assert np.array_equal(nmpc.PAPER_TRACKING_WEIGHTS.R, 10 * np.eye(3))
    assert np.array_equal(nmpc.PAPER_FINAL_WEIGHTS.H, 10 * np.eye(6))
    # KeplerArc: a two-body arc returns to its state after one period, and its energy is constant.
    rv0 = servicer_state()
    arc = nmpc.KeplerArc(100.0, rv0, MU)
    a = 1.0 / (2.0 / np.linalg.norm(rv0[:3]) - rv0[3:] @ rv0[3:] / MU)
    period = 2 * np.pi * np.sqrt(a ** 3 / MU)
    assert np.allclose(arc(100.0 + period), rv0, atol=1e-4)
    states = arc(np.linspace(0, 5000, 7))
    energy = 0.5 * np.sum(states[:, 3:] ** 2, axis=1) - MU / np.linalg.norm(states[:, :3], axis=1)
    assert np.ptp(energy) < 1e-6 * abs(energy[0])


@pytest.mark.parametrize('matrix, message', [
    (np.diag([1, 1, 1, 1, 1, 0.0]), 'positive definite'),
    (np.eye(6) + np.triu(np.ones((6, 6)), 1), 'symmetric'),
    (np.eye(5), '6x6'),
    (np.full((6, 6), np.nan), '6x6'),
])
def test_weights_that_are_not_positive_definite_are_refused_naming_them(matrix, message):
    with pytest.raises(ValueError, match=f'Weights.Q.*{message}|Weights.Q must be a finite'):
        nmpc.Weights(Q=matrix, R=np.eye(3))


def test_bad_problem_input_is_refused(case):
    with pytest.raises(ValueError, match='horizon'):
        fixed_problem(case).__class__(ProcessModel('paper'), case['rv0'], 0.0, 10.0, case['dv_ref'], case['reference'])
    with pytest.raises(ValueError, match='weights.H'):
        final_problem(case, weights=nmpc.PAPER_TRACKING_WEIGHTS)
    with pytest.raises(ValueError, match='population'):
        fixed_problem(case)(np.zeros((3, 4)))
    with pytest.raises(ValueError, match='rv_target'):
        nmpc.FinalHorizonProblem(ProcessModel('paper'), case['rv0'], 0.0, 1300.0, case['dv_ref'], case['reference'],
                                 np.zeros(5))
    with pytest.raises(ValueError, match='horizon_bounds'):
        final_problem(case).__class__(ProcessModel('paper'), case['rv0'], 0.0, 1300.0, case['dv_ref'],
                                      case['reference'], case['target0'], horizon_bounds=(900.0, 800.0))


@pytest.mark.parametrize('model', ['first_order', 'cowell'])
def test_tabulated_target_track_equals_the_models_own_prediction(case, model):
    """The last horizon tabulates the target's prediction every 10 s over the T_N box and
    interpolates (4-point cubic); against the model's direct prediction at off-grid times."""
    problem = final_problem(case, model=model)
    horizons = np.array([812.3, 1234.5, 1999.9, 2487.1])
    direct = ProcessModel(model).coast(case['target0'], horizons)
    tabulated = problem.target_states(horizons)
    # Cubic interpolation error ~ (9/16) h^4 f^(4) / 24 ~ 2 mm, 2e-6 m/s with h = 10 s (measured
    # 3.5 mm, 5e-6 m/s for the first-order model). Cowell adds the RK4 difference between the grid's
    # and the direct integration's step lengths: measured 2.8 cm, 4.4e-5 m/s. Both far below the
    # predictors' own errors (metres to kilometres).
    assert np.abs(tabulated[:, :3] - direct[:, :3]).max() < 0.1
    assert np.abs(tabulated[:, 3:] - direct[:, 3:]).max() < 2e-4
