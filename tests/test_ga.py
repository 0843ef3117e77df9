"""The genetic algorithm of the NMPC paper, Sec. 4.3 (guidance.ga), on functions with known optima.

Truth: closed-form optima (sphere: its centre; Rosenbrock: (1, ..., 1); a penalised constraint:
the penalty problem's own closed-form minimiser). The GA is stochastic, so every accuracy claim
is checked over several seeds and its tolerance is set from what the paper's algorithm reaches
with the paper's budgets (Z = 20 / D = 100 and Z = 100 / D = 200), with margin; each is stated.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gnc_core.guidance import ga

SEEDS = range(10)
BOX = 2.0  # every test box is [-2, 2]^n unless stated


def box(n):
    return -BOX * np.ones(n), BOX * np.ones(n)


def sphere(centre):
    centre = np.asarray(centre, dtype=float)
    return lambda pop: np.sum((pop - centre) ** 2, axis=1)


def rosenbrock(pop):
    return np.sum(100.0 * (pop[:, 1:] - pop[:, :-1] ** 2) ** 2 + (1.0 - pop[:, :-1]) ** 2, axis=1)


def errors(cost, optimum, n, settings):
    return np.array([np.abs(ga.minimise(cost, *box(n), settings, rng=seed).best - optimum).max() for seed in SEEDS])


# --- accuracy on standard functions --------------------------------------------------------------

def test_sphere_3d_with_the_paper_horizon_settings():
    centre = np.array([0.3, -1.1, 0.7])
    err = errors(sphere(centre), centre, 3, ga.PAPER_HORIZON)
    # Z = 20, D = 100 (2,000 evaluations): measured median 0.009, worst 0.040 over 20 seeds in this
    # 4-wide box (~1 % of the range: arithmetic crossover only contracts, late mutation is rare).
    assert err.max() < 0.08 and np.median(err) < 0.02, err


def test_sphere_3d_with_the_paper_final_horizon_settings():
    centre = np.array([0.3, -1.1, 0.7])
    err = errors(sphere(centre), centre, 3, ga.PAPER_FINAL)
    # Z = 100, D = 200: measured median 3.5e-5, worst 1.6e-3 over 20 seeds.
    assert err.max() < 5e-3 and np.median(err) < 2e-4, err


def test_rosenbrock_2d_is_solved_with_the_paper_final_settings():
    err = errors(rosenbrock, 1.0, 2, ga.PAPER_FINAL)
    # The banana valley is hard for contraction-only crossover: measured median 0.007, worst 0.24
    # over 20 seeds (the worst stop in the flat valley floor, where f < 0.02).
    assert np.median(err) < 0.05 and err.max() < 0.4, err


@pytest.mark.parametrize('n, valley_cost', [(3, 1.5), (4, 2.5)])
def test_rosenbrock_3d_4d_reaches_the_valley_floor_but_not_the_optimum(n, valley_cost):
    """A documented limitation of the paper's operators, not a target: in 3-4 D the GA gets into
    Rosenbrock's curved valley but stalls there (measured median |x - 1| 0.65 in 3-D and 0.95 in
    4-D with Z = 100, D = 200; larger D or local mutation do not fix it)."""
    results = [ga.minimise(rosenbrock, *box(n), ga.PAPER_FINAL, rng=seed) for seed in SEEDS]
    costs = np.array([r.best_cost for r in results])
    # Random points of the box have f ~ 1e3 (median); the valley floor has f < ~1.5 (measured max
    # 0.69 in 3-D, 1.44 in 4-D over 10 seeds).
    assert costs.max() < valley_cost, costs
    random_costs = rosenbrock(np.random.default_rng(1).uniform(-BOX, BOX, (1000, n)))
    assert np.median(random_costs) > 100 * valley_cost


def test_penalised_constraint_is_met_at_the_penalty_problems_minimiser():
    """min |x - c|^2 subject to |x| <= 1 by the exterior penalty mu (|x| - 1)^2: for |c| > 1 the
    minimiser is s c/|c| with s = (|c| + mu) / (1 + mu) (closed form along the ray)."""
    c, mu = np.array([1.0, 1.0, 1.0]), 1e3

    def cost(pop):
        norm = np.linalg.norm(pop, axis=1)
        return np.sum((pop - c) ** 2, axis=1) + mu * np.maximum(0.0, norm - 1.0) ** 2

    optimum = (np.linalg.norm(c) + mu) / (1.0 + mu) * c / np.linalg.norm(c)
    results = [ga.minimise(cost, *box(3), ga.PAPER_FINAL, rng=seed) for seed in SEEDS]
    err = np.array([np.abs(r.best - optimum).max() for r in results])
    # The optimum sits on a curved steep wall (curvature ratio 1e3); along the wall the GA is
    # slow: measured median 0.004, worst 0.06 over 40 seeds.
    assert np.median(err) < 0.01 and err.max() < 0.1, err
    # The constraint itself is met to the penalty's own tolerance: the exact penalty minimiser
    # violates it by (|c| - 1) / (1 + mu) = 7.3e-4; measured worst 8.4e-4.
    violation = np.array([np.linalg.norm(r.best) - 1.0 for r in results])
    assert violation.max() < 2e-3, violation


# --- mechanics --------------------------------------------------------------------------------------

def test_same_seed_same_run_different_seed_different_path():
    cost = sphere([0.2, 0.1, -0.4])
    first = ga.minimise(cost, *box(3), ga.PAPER_HORIZON, rng=7)
    again = ga.minimise(cost, *box(3), ga.PAPER_HORIZON, rng=7)
    other = ga.minimise(cost, *box(3), ga.PAPER_HORIZON, rng=8)
    assert np.array_equal(first.best, again.best) and np.array_equal(first.history, again.history)
    assert np.array_equal(first.population, again.population)
    assert not np.array_equal(first.history, other.history)
    # A Generator passed in is used as is; named streams of one seed differ.
    assert np.array_equal(ga.minimise(cost, *box(3), ga.PAPER_HORIZON, rng=ga.make_rng(7)).best, first.best)
    assert ga.make_rng(7, 'a').random() != ga.make_rng(7, 'b').random()


def test_stall_stop_after_50_generations_without_improvement():
    constant = ga.minimise(lambda pop: np.zeros(pop.shape[0]), *box(2), ga.PAPER_FINAL, rng=0)
    assert constant.stop_reason == 'stalled' and constant.generations == 50
    assert constant.evaluations == 100 + 50 * 100
    # Optimum forced into the first population: nothing can improve on it, so it stops at 50 too.
    centre = np.array([0.5, -0.5])
    forced = ga.minimise(sphere(centre), *box(2), ga.PAPER_FINAL, rng=0, initial=centre[None, :])
    assert forced.stop_reason == 'stalled' and forced.generations == 50 and forced.best_cost == 0.0
    # A problem still improving runs to D.
    running = ga.minimise(sphere([0.1, 0.2, 0.3]), *box(3), ga.PAPER_HORIZON, rng=0)
    assert running.stop_reason == 'max_generations' and running.generations == 100


def test_every_evaluated_individual_respects_the_bounds_and_the_best_never_gets_worse():
    lower, upper = np.array([-1.0, 0.5, 2.0]), np.array([1.0, 0.6, 5.0])
    seen = []

    def cost(pop):
        seen.append(pop.copy())
        return np.sum((pop - np.array([3.0, 0.0, 3.0])) ** 2, axis=1)   # optimum outside in x and y

    result = ga.minimise(cost, lower, upper, ga.PAPER_HORIZON, rng=3)
    everything = np.concatenate(seen)
    assert np.all(everything >= lower) and np.all(everything <= upper)
    assert np.all(np.diff(result.history) <= 0)   # elitist replacement
    # The constrained optimum is (1, 0.5, 3) on the box faces; the GA ends within 1 % of each range.
    assert np.allclose(result.best, [1.0, 0.5, 3.0], atol=0.01 * (upper - lower).max())


def test_whole_population_is_one_batch_call_per_generation():
    calls = []

    def cost(pop):
        calls.append(pop.shape)
        return np.sum(pop ** 2, axis=1)

    settings = dataclasses.replace(ga.PAPER_HORIZON, stall_generations=1000)
    ga.minimise(cost, *box(3), settings, rng=0)
    assert calls == [(20, 3)] * 101


def test_mutation_probability_is_the_papers_cosine_schedule():
    # PM(d) = PM0 (1 + cos(pi d / D)), PM0 = 0.3: 0.6 at the start, 0.3 half way, 0 at the end.
    assert ga.mutation_probability([0, 50, 100], 100) == pytest.approx([0.6, 0.3, 0.0], abs=1e-15)


def test_non_finite_costs_are_never_preferred():
    def cost(pop):
        values = np.sum(pop ** 2, axis=1)
        return np.where(pop[:, 0] > 0, np.nan, values)   # half the box is "impossible"

    result = ga.minimise(cost, *box(2), ga.PAPER_HORIZON, rng=0)
    assert np.isfinite(result.best_cost) and result.best[0] <= 0


@pytest.mark.parametrize('bad', [
    dict(lower=[0.0, 0.0], upper=[1.0]),
    dict(lower=[1.0], upper=[0.0]),
    dict(lower=[np.nan], upper=[1.0]),
])
def test_bad_bounds_are_refused(bad):
    with pytest.raises(ValueError, match='bounds'):
        ga.minimise(lambda pop: pop[:, 0], bad['lower'], bad['upper'])


def test_bad_cost_shape_and_settings_are_refused():
    with pytest.raises(ValueError, match='cost must return shape'):
        ga.minimise(lambda pop: pop, [0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match='population'):
        ga.GASettings(population=1)
    with pytest.raises(ValueError, match='crossover_rate'):
        ga.GASettings(crossover_rate=1.5)
    with pytest.raises(ValueError, match='seed'):
        ga.make_rng(-1)
