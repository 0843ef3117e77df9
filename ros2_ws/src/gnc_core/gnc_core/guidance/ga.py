"""Real-coded single-objective genetic algorithm of the NMPC paper, Section 4.3 (box-bounded, minimising).

The whole population is evaluated as ONE batch call ``cost(pop) -> (Z,)`` with ``pop`` of shape
(Z, n), so a vectorised cost (a batch orbit prediction) pays the numpy overhead once per generation.

Operators (Sec. 4.3; where the paper is not explicit the reading chosen is stated):

- Initialisation (4.3.1): uniform in an initial box (default: the bounds); the paper starts from
  small random corrections around the reference, so callers pass a small ``init_lower/init_upper``
  and may force individuals (e.g. the zero correction) into the first population with ``initial``.
- Binary tournament selection (4.3.3): two members drawn at random, the lower cost is the parent.
- Arithmetic crossover (4.3.4, eq. 32): per pair of parents, with probability ``crossover_rate``
  (0.8), children y1 = b*y1p + (1-b)*y2p and y2 = b*y2p + (1-b)*y1p with b uniform in [0, 1] per
  design variable; otherwise the children are copies of the parents. Convex, so it stays in the box.
- Mutation (4.3.5): every child (the tournament-selected material of this generation) has each
  design variable re-drawn uniformly within its bounds with probability
  PM(d) = PM0 (1 + cos(pi d / D)), PM0 = 0.3 (0.6 at d = 0, 0 at d = D).
- Replacement (4.3.6), elitist: Z' children (Z' = Z by default) are evaluated; each child, best
  first, is offered the loser (higher cost) of a random pair of *distinct* current members and
  replaces it only if the child's cost is lower. A slot claimed by two children goes to the better
  one. The best member never loses a pair, so the best cost never increases (elitism) and the
  population's costs only fall.
- Termination (4.3.7, Sec. 5): D generations, or ``stall_generations`` (50) consecutive generations
  in which the best cost fell by no more than ``stall_rtol * |best| + stall_atol``.

Non-finite costs (an impossible candidate) are treated as +inf: never selected over a finite one.

Two extensions, off by default (paper behaviour): ``crossover_extension`` g draws b in [-g, 1 + g]
(blend crossover; children clipped to the box) and ``mutation_scale`` s < 1 re-draws a variable
uniformly within +-s/2 of the box width around its value instead of over the whole box. Neither
rescues the paper's operators on 3-4 D Rosenbrock (measured: median |x - 1| still 0.2-0.8 with
D = 1000); for the NMPC the local ``polish`` of guidance.nmpc is what helps.

Random numbers come only from the ``numpy.random.Generator`` passed in (or made by ``make_rng``
from a seed and a named stream), so a seed fixes the whole run.
"""

from __future__ import annotations

import dataclasses
import math
import zlib

import numpy as np


def _require_int(value, name, minimum):
    if not (isinstance(value, (int, np.integer)) and value >= minimum):
        raise ValueError(f'GASettings.{name} must be an integer >= {minimum}, got {value!r}')


@dataclasses.dataclass(frozen=True)
class GASettings:
    """GA parameters (Sec. 4.3 and 5): population Z, generations D, crossover rate, PM0, stall stop
    (generations, relative and absolute tolerance), Z' = offspring (None: Z); the two extensions
    (module docstring) default to the paper's operators."""

    population: int = 20
    generations: int = 100
    crossover_rate: float = 0.8
    mutation_base: float = 0.3
    stall_generations: int = 50
    stall_rtol: float = 1e-9
    stall_atol: float = 0.0
    offspring: int | None = None
    crossover_extension: float = 0.0
    mutation_scale: float = 1.0

    def __post_init__(self):
        _require_int(self.population, 'population', 2)
        _require_int(self.generations, 'generations', 1)
        _require_int(self.stall_generations, 'stall_generations', 1)
        if self.offspring is not None:
            _require_int(self.offspring, 'offspring', 1)
        if not (0.0 <= self.crossover_rate <= 1.0):
            raise ValueError(f'GASettings.crossover_rate must be in [0, 1], got {self.crossover_rate!r}')
        if not (0.0 <= self.mutation_base <= 0.5):
            raise ValueError(f'GASettings.mutation_base (PM0) must be in [0, 0.5] so PM <= 1, '
                             f'got {self.mutation_base!r}')
        if not (math.isfinite(self.crossover_extension) and 0.0 <= self.crossover_extension <= 1.0):
            raise ValueError(f'GASettings.crossover_extension must be in [0, 1], got {self.crossover_extension!r}')
        if not (math.isfinite(self.mutation_scale) and 0.0 < self.mutation_scale <= 1.0):
            raise ValueError(f'GASettings.mutation_scale must be in (0, 1], got {self.mutation_scale!r}')
        for name in ('stall_rtol', 'stall_atol'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f'GASettings.{name} must be a finite number >= 0, got {value!r}')

    @property
    def n_offspring(self) -> int:
        return self.population if self.offspring is None else self.offspring


PAPER_HORIZON = GASettings(population=20, generations=100)
"""The paper's settings for the fixed-final-time horizons (29): Z = 20, D = 100."""
PAPER_FINAL = GASettings(population=100, generations=200)
"""The paper's settings for the free-final-time last horizon (31): Z = 100, D = 200."""


@dataclasses.dataclass
class GAResult:
    """Outcome of ``minimise``.

    best (n,): best individual; best_cost; generations: generations run; evaluations: cost calls x
    individuals; history (generations + 1,): best cost after each generation (index 0: initial);
    stop_reason: 'max_generations' or 'stalled'; population (Z, n) and costs (Z,) at the end.
    """

    best: np.ndarray
    best_cost: float
    generations: int
    evaluations: int
    history: np.ndarray
    stop_reason: str
    population: np.ndarray
    costs: np.ndarray


def make_rng(seed, stream: str = 'ga') -> np.random.Generator:
    """A Generator for the named ``stream`` of ``seed``: independent streams per name, same seed same numbers."""
    if isinstance(seed, np.random.Generator):
        return seed
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise ValueError(f'seed must be a non-negative integer or a numpy Generator, got {seed!r}')
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(zlib.crc32(stream.encode()),)))


def mutation_probability(generation, generations, base=0.3):
    """PM(d) = PM0 (1 + cos(pi d / D)) of Sec. 4.3.5 (Fig. 6)."""
    return base * (1.0 + np.cos(np.pi * np.asarray(generation, dtype=float) / generations))


def _check_bounds(lower, upper, name='bounds'):
    lower = np.atleast_1d(np.asarray(lower, dtype=float))
    upper = np.atleast_1d(np.asarray(upper, dtype=float))
    if lower.ndim != 1 or lower.shape != upper.shape:
        raise ValueError(f'{name}: lower and upper must be 1-D arrays of equal length, '
                         f'got {lower.shape} and {upper.shape}')
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
        raise ValueError(f'{name}: lower and upper must be finite')
    if not np.all(lower < upper):
        raise ValueError(f'{name}: every lower bound must be below its upper bound')
    return lower, upper


def _evaluate(cost, pop):
    values = np.asarray(cost(pop), dtype=float)
    if values.shape != (pop.shape[0],):
        raise ValueError(f'cost must return shape ({pop.shape[0]},) for a population of shape {pop.shape}, '
                         f'got {values.shape}')
    return np.where(np.isnan(values), np.inf, values)


def _initial_population(rng, settings, lower, upper, initial, init_lower, init_upper):
    lo = lower if init_lower is None else np.maximum(np.asarray(init_lower, dtype=float), lower)
    hi = upper if init_upper is None else np.minimum(np.asarray(init_upper, dtype=float), upper)
    lo, hi = _check_bounds(lo, hi, 'initial box (init_lower, init_upper within the bounds)')
    pop = lo + (hi - lo) * rng.random((settings.population, lower.size))
    if initial is not None:
        forced = np.atleast_2d(np.asarray(initial, dtype=float))
        if forced.shape[1] != lower.size or forced.shape[0] > settings.population or not np.all(np.isfinite(forced)):
            raise ValueError(f'initial must be finite with shape (m <= {settings.population}, {lower.size}), '
                             f'got {forced.shape}')
        pop[:forced.shape[0]] = np.clip(forced, lower, upper)
    return pop


def _tournament(rng, costs, count):
    """Indices of ``count`` binary-tournament winners (lower cost wins)."""
    a = rng.integers(costs.size, size=count)
    b = rng.integers(costs.size, size=count)
    return np.where(costs[b] < costs[a], b, a)


def _crossover(rng, pop, costs, n_children, rate, extension, lower, upper):
    """Arithmetic crossover (32) of tournament-selected pairs; (n_children, n) children."""
    n_pairs = (n_children + 1) // 2
    parents = _tournament(rng, costs, 2 * n_pairs)
    p1, p2 = pop[parents[0::2]], pop[parents[1::2]]
    beta = -extension + (1.0 + 2.0 * extension) * rng.random(p1.shape)
    cross = (rng.random(n_pairs) < rate)[:, None]
    c1 = np.where(cross, beta * p1 + (1.0 - beta) * p2, p1)
    c2 = np.where(cross, beta * p2 + (1.0 - beta) * p1, p2)
    return np.clip(np.concatenate([c1, c2])[:n_children], lower, upper)


def _mutate(rng, children, lower, upper, probability, scale):
    """Re-draw each design variable uniformly in its bounds with ``probability`` (Sec. 4.3.5)."""
    mask = rng.random(children.shape) < probability
    if scale >= 1.0:
        fresh = lower + (upper - lower) * rng.random(children.shape)
    else:
        half = 0.5 * scale * (upper - lower)
        fresh = np.clip(children + half * (2.0 * rng.random(children.shape) - 1.0), lower, upper)
    return np.where(mask, fresh, children)


def _replace(rng, pop, costs, children, child_costs):
    """Elitist replacement (Sec. 4.3.6): each child takes the loser of a random distinct pair if better."""
    size = costs.size
    a = rng.integers(size, size=children.shape[0])
    b = (a + rng.integers(1, size, size=children.shape[0])) % size  # distinct from a
    loser = np.where(costs[a] >= costs[b], a, b)
    order = np.argsort(child_costs, kind='stable')
    slots, first = np.unique(loser[order], return_index=True)       # best child per contested slot
    winners = order[first]
    better = child_costs[winners] < costs[slots]
    pop[slots[better]] = children[winners[better]]
    costs[slots[better]] = child_costs[winners[better]]


def minimise(cost, lower, upper, settings: GASettings = PAPER_HORIZON, rng=0, initial=None,
             init_lower=None, init_upper=None) -> GAResult:
    """Minimise ``cost`` over the box [lower, upper] with the GA of Sec. 4.3 (see module docstring).

    cost: callable (Z, n) -> (Z,), called once per generation with the whole batch.
    lower, upper (n,): box bounds (every individual ever evaluated lies inside).
    rng: numpy Generator, or a seed for ``make_rng(seed, 'ga')``.
    initial (m, n): individuals forced into the first population (clipped to the box).
    init_lower, init_upper (n,): box of the random initial population (default: the bounds).
    """
    if not callable(cost):
        raise ValueError('cost must be callable: (Z, n) population -> (Z,) costs')
    if not isinstance(settings, GASettings):
        raise ValueError(f'settings must be a GASettings, got {type(settings).__name__}')
    lower, upper = _check_bounds(lower, upper)
    rng = make_rng(rng)
    pop = _initial_population(rng, settings, lower, upper, initial, init_lower, init_upper)
    costs = _evaluate(cost, pop)
    history = [costs.min()]
    evaluations, stalled, stop_reason = pop.shape[0], 0, 'max_generations'
    generation = 0
    for generation in range(1, settings.generations + 1):
        children = _crossover(rng, pop, costs, settings.n_offspring, settings.crossover_rate,
                              settings.crossover_extension, lower, upper)
        probability = mutation_probability(generation, settings.generations, settings.mutation_base)
        children = _mutate(rng, children, lower, upper, probability, settings.mutation_scale)
        child_costs = _evaluate(cost, children)
        evaluations += children.shape[0]
        _replace(rng, pop, costs, children, child_costs)
        best = costs.min()
        stalled = stalled + 1 if _no_progress(history[-1], best, settings) else 0
        history.append(best)
        if stalled >= settings.stall_generations:
            stop_reason = 'stalled'
            break
    index = int(np.argmin(costs))
    return GAResult(best=pop[index].copy(), best_cost=float(costs[index]), generations=generation,
                    evaluations=evaluations, history=np.array(history), stop_reason=stop_reason,
                    population=pop, costs=costs)


def _no_progress(previous, best, settings):
    if not np.isfinite(previous):
        return not np.isfinite(best)
    return previous - best <= settings.stall_rtol * abs(previous) + settings.stall_atol
