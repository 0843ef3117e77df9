"""The NMPC horizon problems of Sec. 4.2 as batch cost functions: (28)-(29) and the free-final-time (30)-(31).

Algorithm 1: at each impulse time t_i the GA (guidance.ga) minimises a cost over candidate
corrections of the reference impulse. Impulses 1..N-2 solve the fixed-final-time problem (29)
over the next horizon T_{i+1} (``HorizonProblem``); impulse N-1 solves the free-final-time problem
(31) whose decision variables include the last horizon T_N, with the terminal soft constraint H on
the servicer-target state difference at t_N (``FinalHorizonProblem``); impulse N matches the
target's velocity at t_N (``FinalHorizonProblem.final_impulse``).

Decision variables (Sec. 4.3.1): the correction of the impulse vector, in ECI Cartesian
components [m/s]: dv = dv_ref + d_dv. The paper writes the correction as an acceleration
du = d_dv / Delta t_burn held over the burn (24); the two differ by the constant Delta t_burn,
which neither the GA's operators nor the optimum depend on. In the last horizon the fourth
variable is T_N = t_N - t_{N-1} [s].

Bound |u| <= u_max of (29)/(31): by projection. A candidate impulse longer than
dv_max = u_max Delta t_burn is scaled onto the ball |dv| = dv_max before it is evaluated, and the
projected impulse is what is evaluated and returned.

Units and weights. Q, R, H are given in the paper's units (Sec. 5): states in km and km/s, the
control correction du in km/s^2. States here are SI; the cost converts every state error to km,
km/s (and du to km/s^2) before weighting, so a cost value is the paper's number and the weights
keep the paper's meaning. Equivalently the SI weights are 1e-6 Q, 1e-6 R, 1e-6 H. In these units
R's term is tiny: a 4 m/s correction over 30 s is du = 1.3e-4 km/s^2, so R = 10 I costs ~1e-8
against tracking costs ~1 (1 km rms); the paper's R barely acts.

Sum over the horizon. (28) sums the tracking error over the T_s = 0.1 s samples of the horizon
and the control term over the samples of the burn. ``sum_mode='mean'`` (default) divides the
whole of (28) by the number of samples T_bar: the tracking term becomes the time average of the
weighted squared error, the control term is scaled by Delta t_burn / T. This keeps the balance
the paper states in Sec. 5 - H is "orders of magnitude larger" than Q and R so the last horizon
prioritises catching the target; with the literal sum, Q = 0.01 over the ~10^4 samples of the last
horizon would weigh the tracking error ~10 times more than H = 10 weighs the terminal one. ``sum_mode='samples'`` evaluates the literal sum of (28)/(30).
The time average is evaluated by the midpoint rule on ``n_nodes`` equal sub-intervals of the coast
after the burn (the samples inside the 30 s burn are left out); tests show it agrees with the
0.1 s sample sum to well under 1 %.

The terminal error of (30) is taken just before the final, velocity-matching impulse, so H's
velocity block prices that impulse (after it the velocity error is zero by construction). The
target's prediction (same process model) is tabulated once per problem every 10 s over the T_N
box and interpolated (``TabulatedTrack``), since it does not depend on the candidates.

Beyond the paper (optional): ``solve(..., polish=True)`` refines the GA's best by Levenberg-Marquardt
on the cost's residuals (the cost is a sum of squares). The paper's GA finds the basin but creeps
along curved valleys - in the last horizon the intercepts form a curve in (d_dv, T_N) - so the
polish reaches a lower cost; with it a much shorter GA suffices (``FAST_HORIZON``, ``FAST_FINAL``).
Measured with ``bench/ga_solve.py`` on the rendezvous example's last horizon (CPU time on this 2-core
machine under a load average of 4-5, medians of 5 seeds): the paper's Z = 100 / D = 200 takes 0.61 s
with the first-order model (cost 4.95) and 0.36 s with the paper's (1.24 s and 1.01 s before the
predictions were vectorised further); ``FAST_FINAL`` + polish 0.14 s and 0.08 s (cost 1.25 and 2.08).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from . import ga
from .prediction import ProcessModel
from ..orbit import elements as el
from ..orbit._checks import as_vectors

KM = 1e3                       # [m] per paper length unit
SAMPLE_TIME = 0.1              # [s] T_s of Sec. 5, used by sum_mode='samples'
SUM_MODES = ('mean', 'samples')
_TARGET_SPACING = 10.0   # [s] tabulation step of the target's predicted track


def _check_weight(matrix, name, size):
    matrix = np.asarray(matrix, dtype=float)
    if matrix.shape != (size, size) or not np.all(np.isfinite(matrix)):
        raise ValueError(f'{name} must be a finite {size}x{size} matrix, got shape {matrix.shape}')
    if not np.allclose(matrix, matrix.T, rtol=0, atol=1e-12 * max(1.0, np.abs(matrix).max())):
        raise ValueError(f'{name} must be symmetric')
    if np.linalg.eigvalsh(matrix).min() <= 0:
        raise ValueError(f'{name} must be positive definite')
    return matrix


@dataclasses.dataclass(frozen=True)
class Weights:
    """Weights of (28)/(30) in the paper's units: Q (6x6) on [dr km, dv km/s], R (3x3) on du [km/s^2],
    H (6x6) on the terminal servicer-target difference [km, km/s] (final horizon only; None otherwise)."""

    Q: np.ndarray
    R: np.ndarray
    H: np.ndarray | None = None

    def __post_init__(self):
        object.__setattr__(self, 'Q', _check_weight(self.Q, 'Weights.Q', 6))
        object.__setattr__(self, 'R', _check_weight(self.R, 'Weights.R', 3))
        if self.H is not None:
            object.__setattr__(self, 'H', _check_weight(self.H, 'Weights.H', 6))


FAST_HORIZON = ga.GASettings(population=20, generations=30)
"""Not the paper's: a short GA for (29), to be followed by ``polish`` (same or lower cost, ~1/3 of the time)."""
FAST_FINAL = ga.GASettings(population=50, generations=40)
"""Not the paper's: a short GA for (31), to be followed by ``polish`` (lower cost, ~1/4 of the time)."""

PAPER_TRACKING_WEIGHTS = Weights(Q=np.eye(6), R=10.0 * np.eye(3))
"""Sec. 5, horizons before the last: Q = I, R = 10 I."""
PAPER_FINAL_WEIGHTS = Weights(Q=0.01 * np.eye(6), R=0.1 * np.eye(3), H=10.0 * np.eye(6))
"""Sec. 5, last horizon: Q = 0.01 I, R = 0.1 I, H = 10 I."""


class KeplerArc:
    """Two-body arc through a Cartesian ECI state (an arc of a reference designed under two-body motion).

    states(times) -> (..., 6) [m, m/s] at absolute times [s]; exact (mean longitude advanced at n).
    """

    def __init__(self, epoch, state, mu):
        self.epoch = float(epoch)
        self.mu = float(mu)
        self._elements = el.cartesian_to_equinoctial(as_vectors(state, 'state', 6), self.mu)
        if self._elements.shape != (6,):
            raise ValueError('state must have shape (6,)')
        self._n = math.sqrt(self.mu / self._elements[0] ** 3)

    def __call__(self, times):
        times = np.asarray(times, dtype=float)
        x = np.broadcast_to(self._elements, times.shape + (6,)).copy()
        x[..., 5] = el.wrap_to_2pi(x[..., 5] + self._n * (times - self.epoch))
        return el.equinoctial_to_cartesian(x, self.mu)


class TabulatedTrack:
    """Interpolation of a trajectory tabulated at equally spaced ``times`` (M >= 4,) [s], ``states`` (M, 6).

    Each component by the cubic through the 4 nearest samples (Lagrange). Positions and velocities
    are interpolated separately: a mean-element model's velocity is not exactly the derivative of
    its position (they differ at the model's error level, cm/s), so a Hermite scheme that uses one
    as the derivative of the other would add that. Error ~ (9/16) h^4 f^(4) / 24: ~2 mm and
    ~2e-6 m/s for h = 10 s on a LEO orbit. Times outside [times[0], times[-1]] are refused.
    """

    def __init__(self, times, states):
        self.times = np.asarray(times, dtype=float)
        self.states = as_vectors(states, 'states', 6)
        if self.times.ndim != 1 or self.times.size < 4:
            raise ValueError('times must be a 1-D array of at least 4 samples')
        self.step = (self.times[-1] - self.times[0]) / (self.times.size - 1)
        if not (self.step > 0 and np.allclose(np.diff(self.times), self.step, rtol=1e-9, atol=0)):
            raise ValueError('times must be increasing and equally spaced')
        if self.states.shape != self.times.shape + (6,):
            raise ValueError(f'states must have shape ({self.times.size}, 6), got {self.states.shape}')

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        if np.any(t < self.times[0] - 1e-9) or np.any(t > self.times[-1] + 1e-9):
            raise ValueError(f't must lie within [{self.times[0]}, {self.times[-1]}] s')
        u = (t - self.times[0]) / self.step
        first = np.clip(np.floor(u).astype(int) - 1, 0, self.times.size - 4)   # 4-point stencil start
        x = (u - first)[..., None]                                             # position in the stencil, 0..3
        weights = (-(x - 1) * (x - 2) * (x - 3) / 6, x * (x - 2) * (x - 3) / 2,
                   -x * (x - 1) * (x - 3) / 2, x * (x - 1) * (x - 2) / 6)
        return sum(w * self.states[first + j] for j, w in enumerate(weights))


def node_fractions(n_nodes: int) -> np.ndarray:
    """Midpoints (k - 1/2)/K, k = 1..K, of the coast sub-intervals, then 1 (the horizon end): (K + 1,)."""
    if not (isinstance(n_nodes, int) and n_nodes >= 1):
        raise ValueError(f'n_nodes must be an integer >= 1, got {n_nodes!r}')
    return np.append((np.arange(n_nodes) + 0.5) / n_nodes, 1.0)


def _paper_units(d_state):
    """SI state differences (..., 6) [m, m/s] -> the paper's [km, km/s]."""
    return d_state / KM


@dataclasses.dataclass
class HorizonSolution:
    """A solved horizon. dv (3,) [m/s, ECI]: the impulse to command (reference + correction, projected);
    correction (3,) [m/s]; horizon [s] (T_{i+1}, or the optimal T_N); cost (paper units);
    tracking, control, terminal: the cost's parts; predicted_miss [m] (final horizon: servicer-target
    distance at t_N; otherwise the distance from the reference at the horizon end);
    final_impulse (3,) [m/s] (final horizon: the velocity-matching impulse at t_N, else None);
    ga: the GA result; wall_time [s] of the solve. feasible: False when no candidate had a finite
    cost (every one unbound or e >= 0.95): the caller should keep the reference command."""

    dv: np.ndarray
    correction: np.ndarray
    horizon: float
    cost: float
    tracking: float
    control: float
    terminal: float
    predicted_miss: float
    final_impulse: np.ndarray | None
    ga: ga.GAResult
    wall_time: float

    @property
    def feasible(self) -> bool:
        return bool(np.isfinite(self.cost))


class HorizonProblem:
    """Fixed-final-time problem (29) at t_i over the horizon T_{i+1} (i = 1..N-2), a batch cost for the GA.

    model: the ProcessModel; rv0 (6,): osculating ECI feedback state at t0 = t_i [m, m/s]; t0 [s];
    horizon [s]: T_{i+1}; dv_ref (3,) [m/s, ECI]: the reference impulse at t_i; reference: callable
    absolute times (...) -> desired states X_d (..., 6) [m, m/s] (e.g. a KeplerArc); weights: Weights
    (paper units); n_nodes: midpoint-rule nodes of the horizon average; dv_max [m/s] or None:
    u_max Delta t_burn; dv_bound [m/s]: GA box on each correction component; sum_mode: 'mean'|'samples'.
    Call with a population (Z, 3) of corrections [m/s] -> costs (Z,); invalid candidates cost inf.
    """

    n_var = 3

    def __init__(self, model: ProcessModel, rv0, t0, horizon, dv_ref, reference,
                 weights: Weights = PAPER_TRACKING_WEIGHTS, n_nodes: int = 16, dv_max=None, dv_bound=100.0,
                 sum_mode: str = 'mean'):
        if not isinstance(model, ProcessModel):
            raise ValueError(f'model must be a ProcessModel, got {type(model).__name__}')
        if not isinstance(weights, Weights):
            raise ValueError(f'weights must be a Weights, got {type(weights).__name__}')
        if not callable(reference):
            raise ValueError('reference must be callable: absolute times [s] -> desired states (..., 6)')
        if sum_mode not in SUM_MODES:
            raise ValueError(f'sum_mode must be one of {SUM_MODES}, got {sum_mode!r}')
        self.model, self.weights, self.reference, self.sum_mode = model, weights, reference, sum_mode
        self.rv0 = as_vectors(rv0, 'rv0', 6)
        if self.rv0.shape != (6,):
            raise ValueError(f'rv0 must have shape (6,), got {self.rv0.shape}')
        self.t0 = _positive_or_zero(t0, 't0')
        self.horizon = _positive(horizon, 'horizon')
        if self.horizon <= model.burn_duration:
            raise ValueError(f'horizon ({self.horizon} s) must be longer than the burn ({model.burn_duration} s)')
        self.dv_ref = as_vectors(dv_ref, 'dv_ref', 3)
        self.dv_max = None if dv_max is None else _positive(dv_max, 'dv_max')
        bound = np.broadcast_to(np.asarray(dv_bound, dtype=float), (3,))
        if not (np.all(np.isfinite(bound)) and np.all(bound > 0)):
            raise ValueError('dv_bound must be positive and finite [m/s]')
        self.lower, self.upper = -bound.copy(), bound.copy()
        self.fractions = node_fractions(n_nodes)
        self._chol = {name: np.linalg.cholesky(getattr(weights, name)) for name in ('Q', 'R', 'H')
                      if getattr(weights, name) is not None}
        self._midpoint = None if model.map_model is None else model.burn_midpoint(self.rv0)
        self._reference_nodes = None

    # --- pieces -----------------------------------------------------------------------------------

    def impulses(self, corrections):
        """Total impulses (Z, 3) [m/s] of corrections (Z, 3): dv_ref + correction, projected onto |dv| <= dv_max."""
        dv = self.dv_ref + corrections
        if self.dv_max is None:
            return dv
        norm = np.linalg.norm(dv, axis=-1, keepdims=True)
        return dv * np.minimum(1.0, self.dv_max / np.maximum(norm, 1e-300))

    def _horizons(self, population):
        return np.full(population.shape[0], self.horizon)

    def _samples(self, horizons):
        """Number of T_s samples of each horizon (T_bar of (28)); 1 in 'mean' mode."""
        return horizons / SAMPLE_TIME if self.sum_mode == 'samples' else np.ones_like(horizons)

    def evaluate(self, population):
        """Cost parts for a population (Z, n): dict of cost, tracking, control, terminal (Z,), residuals
        (Z, m) (cost = sum of their squares), and the impulses (Z, 3), horizons (Z,), node times
        (Z, K+1) [s, absolute], states (Z, K+1, 6), valid (Z,). Invalid candidates cost inf."""
        population = np.asarray(population, dtype=float)
        if population.ndim != 2 or population.shape[1] != self.n_var:
            raise ValueError(f'population must have shape (Z, {self.n_var}), got {population.shape}')
        dv = self.impulses(population[:, :3])
        horizons = self._horizons(population)
        dt, states, valid = self.model.predict(self.rv0, dv, horizons, self.fractions, self._midpoint)
        times = self.t0 + dt
        error = _paper_units(states[:, :-1] - self._reference_at(times[:, :-1]))   # (Z, K, 6) [km, km/s]
        n_nodes = error.shape[1]
        # x^T W x = |L^T x|^2 with W = L L^T: each term of (28)/(30) as a residual vector.
        track = np.sqrt(self._samples(horizons) / n_nodes)[:, None, None] * _times(error, self._chol['Q'])
        du = (dv - self.dv_ref) / self.model.burn_duration / KM                      # [km/s^2]
        burn_share = (np.full(horizons.shape, self.model.burn_duration / SAMPLE_TIME) if self.sum_mode == 'samples'
                      else self.model.burn_duration / horizons)
        control = np.sqrt(burn_share)[:, None] * _times(du, self._chol['R'])
        terminal = self._terminal_residuals(times[:, -1], states[:, -1])
        residuals = np.concatenate([track.reshape(track.shape[0], -1), control, terminal], axis=1)
        parts = {name: np.sum(block.reshape(block.shape[0], -1) ** 2, axis=1)
                 for name, block in (('tracking', track), ('control', control), ('terminal', terminal))}
        cost = np.where(valid, parts['tracking'] + parts['control'] + parts['terminal'], np.inf)
        return dict(cost=cost, residuals=residuals, impulses=dv, horizons=horizons, times=times, states=states,
                    valid=valid, **parts)

    def _terminal_residuals(self, end_times, end_states):
        return np.zeros(end_times.shape + (0,))

    def _reference_at(self, times):
        """X_d at the tracking nodes (Z, K) -> (Z, K, 6). The horizon is fixed, so every candidate has
        the same node times: the reference is evaluated once and reused."""
        if self._reference_nodes is None or not np.array_equal(self._reference_nodes[0], times[0]):
            self._reference_nodes = (times[0].copy(), self.reference(times[0]))
        if not np.all(times == self._reference_nodes[0]):
            return self.reference(times)
        return np.broadcast_to(self._reference_nodes[1], times.shape + (6,))

    def __call__(self, population):
        return self.evaluate(population)['cost']

    # --- local refinement (not in the paper) ------------------------------------------------------

    def _fd_steps(self):
        return np.full(3, 1e-3)                   # [m/s]: ~1 m at the horizon end, far above round-off

    def polish(self, x0, iterations: int = 20):
        """Levenberg-Marquardt on the residuals from x0 (n,), within the bounds; returns (x, cost, evaluations).

        Not in the paper: the cost is a sum of squares, so after the GA has found the basin a few
        Gauss-Newton steps (Jacobian by forward differences, all n + 1 points in one batch call) reach
        the bottom of curved valleys the GA only creeps along (e.g. the family of intercepts of the
        last horizon). The result is never worse than x0.
        """
        x = np.clip(np.asarray(x0, dtype=float), self.lower, self.upper)
        steps = self._fd_steps()
        damping, evaluations = 1e-3, 0
        parts = self.evaluate(x[None, :])
        cost, r = parts['cost'][0], parts['residuals'][0]
        evaluations += 1
        for _ in range(iterations):
            if not np.isfinite(cost):
                break
            # One-sided differences pointing into the box.
            signs = np.where(x + steps <= self.upper, 1.0, -1.0)
            probes = x + np.diag(signs * steps)
            probe_parts = self.evaluate(probes)
            evaluations += self.n_var
            if not np.all(probe_parts['valid']):
                break
            jac = (probe_parts['residuals'] - r).T / (signs * steps)          # (m, n)
            jtj, jtr = jac.T @ jac, jac.T @ r
            improved = False
            for _attempt in range(8):
                scaled = jtj + damping * np.diag(np.diag(jtj) + 1e-30)
                trial = np.clip(x - np.linalg.solve(scaled, jtr), self.lower, self.upper)
                trial_parts = self.evaluate(trial[None, :])
                evaluations += 1
                if trial_parts['cost'][0] < cost:
                    improved = cost - trial_parts['cost'][0] > 1e-12 * cost
                    x, cost, r = trial, trial_parts['cost'][0], trial_parts['residuals'][0]
                    damping = max(damping / 3.0, 1e-9)
                    break
                damping *= 4.0
            if not improved:
                break
        return x, float(cost), evaluations

    # --- solving ----------------------------------------------------------------------------------

    def initial_box(self, fraction=0.1):
        """The GA's initial box: a ``fraction`` of the bounds around the zero correction (Sec. 4.3.1)."""
        return fraction * self.lower, fraction * self.upper

    def initial_individuals(self):
        """Individuals forced into the first population: the reference impulse itself (zero correction)."""
        return np.zeros((1, self.n_var))

    def solve(self, settings: ga.GASettings = ga.PAPER_HORIZON, rng=0, init_fraction=0.1,
              polish: bool = False) -> HorizonSolution:
        """Minimise with the GA (and, if ``polish``, refine its best by ``polish``); returns the
        HorizonSolution (impulse, cost parts, wall time of the whole solve)."""
        start = time.perf_counter()
        init_lower, init_upper = self.initial_box(init_fraction)
        result = ga.minimise(self, self.lower, self.upper, settings, rng, initial=self.initial_individuals(),
                             init_lower=init_lower, init_upper=init_upper)
        best = result.best
        if polish:
            best, _, evaluations = self.polish(best)
            result.evaluations += evaluations
        parts = self.evaluate(best[None, :])
        wall = time.perf_counter() - start
        return self._solution(result, parts, wall)

    def _solution(self, result, parts, wall):
        end_error = parts['states'][0, -1, :3] - self.reference(parts['times'][0, -1])[:3]
        return HorizonSolution(dv=parts['impulses'][0], correction=parts['impulses'][0] - self.dv_ref,
                               horizon=float(parts['horizons'][0]), cost=float(parts['cost'][0]),
                               tracking=float(parts['tracking'][0]), control=float(parts['control'][0]),
                               terminal=float(parts['terminal'][0]), predicted_miss=float(np.linalg.norm(end_error)),
                               final_impulse=None, ga=result, wall_time=wall)


class FinalHorizonProblem(HorizonProblem):
    """Free-final-time problem (31) at t_{N-1}: decision variables [d_dv (3) m/s, T_N s], cost (30).

    As HorizonProblem, plus: rv_target (6,): the target's osculating ECI state at t0 [m, m/s],
    predicted with the same process model; horizon: the reference T_N [s]; horizon_bounds (2,) [s]:
    the GA box on T_N (default 0.5 and 2 times the reference T_N). weights must carry H.
    """

    n_var = 4

    def __init__(self, model: ProcessModel, rv0, t0, horizon, dv_ref, reference, rv_target,
                 weights: Weights = PAPER_FINAL_WEIGHTS, horizon_bounds=None, **options):
        super().__init__(model, rv0, t0, horizon, dv_ref, reference, weights, **options)
        if weights.H is None:
            raise ValueError('weights.H is required in the final horizon (terminal soft constraint of (30))')
        self.rv_target = as_vectors(rv_target, 'rv_target', 6)
        if self.rv_target.shape != (6,):
            raise ValueError(f'rv_target must have shape (6,), got {self.rv_target.shape}')
        low, high = (0.5 * self.horizon, 2.0 * self.horizon) if horizon_bounds is None else horizon_bounds
        low, high = _positive(low, 'horizon_bounds[0]'), _positive(high, 'horizon_bounds[1]')
        if not (model.burn_duration < low < high):
            raise ValueError(f'horizon_bounds must satisfy burn_duration < low < high, got ({low}, {high})')
        self.lower = np.append(self.lower, low)
        self.upper = np.append(self.upper, high)
        # The target's prediction does not depend on the candidates: tabulate it once over the
        # T_N box with the process model and interpolate (4-point cubic, 10 s spacing).
        grid = np.linspace(low, high, max(4, int(np.ceil((high - low) / _TARGET_SPACING)) + 1))
        self.target_track = TabulatedTrack(grid, model.coast(self.rv_target, grid))

    def _horizons(self, population):
        return population[:, 3].copy()

    def _reference_at(self, times):
        return self.reference(times)     # node times differ with each candidate's T_N

    def target_states(self, horizons):
        """The target's predicted osculating states (Z, 6) at t0 + horizons (Z,) [s] (within the T_N box)."""
        return self.target_track(horizons)

    def _terminal_residuals(self, end_times, end_states):
        d_state = _paper_units(end_states - self.target_states(end_times - self.t0))
        return _times(d_state, self._chol['H'])

    def _fd_steps(self):
        return np.append(super()._fd_steps(), 1e-2)   # [s] on T_N: ~7 cm of along-track motion

    def initial_box(self, fraction=0.1):
        lower, upper = super().initial_box(fraction)
        span = fraction * (self.upper[3] - self.lower[3])
        lower[3] = max(self.lower[3], self.horizon - 0.5 * span)
        upper[3] = min(self.upper[3], self.horizon + 0.5 * span)
        return lower, upper

    def initial_individuals(self):
        return np.array([[0.0, 0.0, 0.0, float(np.clip(self.horizon, self.lower[3], self.upper[3]))]])

    def solve(self, settings: ga.GASettings = ga.PAPER_FINAL, rng=0, init_fraction=0.1,
              polish: bool = False) -> HorizonSolution:
        return super().solve(settings, rng, init_fraction, polish)

    def final_impulse(self, parts, index=0):
        """Velocity-matching impulse (3,) [m/s] at t_N for candidate ``index`` of ``evaluate`` parts."""
        target = self.target_states(parts['horizons'][index:index + 1])[0]
        return target[3:] - parts['states'][index, -1, 3:]

    def _solution(self, result, parts, wall):
        solution = super()._solution(result, parts, wall)
        target = self.target_states(parts['horizons'][:1])[0]
        solution.predicted_miss = float(np.linalg.norm(parts['states'][0, -1, :3] - target[:3]))
        solution.final_impulse = self.final_impulse(parts)
        return solution


def _times(vectors, matrix):
    """vectors (..., m) @ matrix (m, k) without BLAS: on these small arrays a threaded BLAS call costs
    more in thread start-up (and in contention on a shared machine) than the arithmetic."""
    return np.einsum('...i,ij->...j', vectors, matrix)


def _positive(value, name):
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value) and value > 0):
        raise ValueError(f'{name} must be a positive finite number, got {value!r}')
    return float(value)


def _positive_or_zero(value, name):
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value) and value >= 0):
        raise ValueError(f'{name} must be a finite number >= 0, got {value!r}')
    return float(value)
