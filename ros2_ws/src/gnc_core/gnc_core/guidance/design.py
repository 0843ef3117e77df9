"""Design of the least-Delta-v smooth N-impulse chasing reference for a fixed transfer time (Section 3, (14)-(16)).

Problem: from the servicer's and the target's coplanar states at t = 0, find N tangential impulses
at t_1 < ... < t_N = T (T the transfer time, a parameter) such that the servicer meets the target at
T with its velocity (the last impulse matches it), every orbit's perigee stays above a floor, and
sum |Delta v_i| is least. Smoothness (14)-(15) holds by construction (impulses along the velocity);
the chasing condition (16) is imposed with correct Kepler timing, as position and velocity-direction
equality with the target at T.

Parametrisation (well scaled, smooth, every orbit elliptic): the coasts T_1..T_{N-1} [s] (T_N =
T - sum), the semi-major axes a_2..a_N [m] of the orbits entered at impulses 1..N-1 (vis-viva gives
each Delta v), and epigraph slacks s_i >= |Delta v_i|, so that the objective sum s_i is linear and
the kink of |.| goes into smooth inequalities. Perigee >= r_floor is written as the smooth
condition that the radial speed would be imaginary at r_floor: h^2 / r_f^2 - 2 mu / r_f - 2 E >= 0.
SLSQP (scipy) with Jacobians from central differences evaluated as one vectorised batch; several
deterministic starts (a given guess such as Table 1, then seeded quasi-random ones); the cheapest
start that meets every constraint wins. Same inputs, same output.

Vanishing impulses. The least-Delta-v design can make an impulse vanish (the example's 9,000 s
design has |Delta v_3| ~ 1e-11 m/s: orbits 3 and 4 are one orbit, a 4-impulse transfer on a
5-impulse schedule). Its time is then not determined by the problem, and round-off in the optimiser
moves it by seconds, which moves the NMPC's horizon boundaries. An impulse below
``VANISHING_DELTA_V`` is therefore set to exactly zero and its time pinned at the midpoint of its
neighbours' times (``pin_vanishing_impulses``): the flown orbits are the same, the output is stable.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import minimize

from ..orbit import elements as el
from ..orbit._checks import as_finite
from ..orbit.constants import STANDARD, EarthConstants
from . import table1
from .trajectory import (DEFAULT_FLOOR_ALTITUDE_M, EQUATORIAL_RADIUS_M, ReferenceRefused, SmoothReference,
                         _check_state, check_coplanar)
from .twobody import kepler_propagate, kepler_propagate_fast, perigee_radius, semi_major_axis

T_SCALE = 1e3      # [s] per optimiser unit of coast time
A_SCALE = 1e6      # [m] per unit of semi-major axis
V_SCALE = 1e3      # [m/s] per unit of Delta v
FD_STEP = 1e-6     # central-difference step in optimiser units (1 ms, 1 m, 1 mm/s)
SPREAD_WEIGHT = 1e-6  # [km/s] weight of the coast-spreading tie-break (see _spread_penalty)
FLOOR_MARGIN_M = 1.0  # designed perigees keep this margin so the exact floor check passes after round-off
VANISHING_DELTA_V = 1e-6  # [m/s] an impulse below this is no impulse: removing it moves t_f's rendezvous by < 1 cm


class ReferenceDesignError(ReferenceRefused):
    """No start of the design met the constraints (e.g. the transfer time is too short under the floor)."""


@dataclasses.dataclass(frozen=True)
class DesignGuess:
    """A starting point: coasts T_1..T_N [s] (N,) (rescaled to the transfer time) and a_2..a_N [m] (N-1,)."""

    coast_durations: np.ndarray
    semi_major_axes: np.ndarray
    name: str = 'guess'


@dataclasses.dataclass(frozen=True)
class _Problem:
    planar_servicer: np.ndarray   # (6,) in-plane coordinates at t = 0, Z = VZ = 0
    planar_target_tf: np.ndarray  # (6,) the target at t_f
    n: int
    transfer_time: float
    mu: float
    floor_radius: float
    min_coast: float
    a_bounds: tuple
    a_endpoints: tuple            # semi-major axes of the servicer's and the target's orbits [m]
    servicer_rv0: np.ndarray      # (6,) the ECI states at t = 0 the reference is built on [m, m/s]
    target_rv0: np.ndarray
    constants: EarthConstants
    floor_altitude: float         # [m] above the equatorial radius (the exact floor, without FLOOR_MARGIN_M)

    @property
    def n_var(self):
        return 3 * self.n - 2


def _simulate(problem: _Problem, z):
    """Fly a batch of parameter vectors z (B, 3N-2): returns dict of Delta v (B, N) [m/s], perigee margins
    (B, N-1) [-], final position error (B, 2) [m] and velocity-direction error (B,) [m/s]."""
    n, mu = problem.n, problem.mu
    coasts = z[:, :n - 1] * T_SCALE
    last_coast = problem.transfer_time - coasts.sum(axis=1)
    a_next = z[:, n - 1:2 * n - 2] * A_SCALE
    state = np.broadcast_to(problem.planar_servicer, (z.shape[0], 6)).copy()
    dv = np.empty((z.shape[0], n))
    margins = np.empty((z.shape[0], n - 1))
    r_f = problem.floor_radius
    for i in range(n - 1):
        state = kepler_propagate_fast(state, coasts[:, i], mu)
        radius = np.linalg.norm(state[:, :3], axis=1)
        speed = np.linalg.norm(state[:, 3:], axis=1)
        # vis-viva; the guard keeps exploratory steps of the line search elliptic and finite
        new_speed = np.sqrt(np.maximum(mu * (2.0 / radius - 1.0 / a_next[:, i]), 1e-6 * mu / radius))
        dv[:, i] = new_speed - speed
        state[:, 3:] *= (new_speed / speed)[:, None]
        ang_mom2 = (state[:, 0] * state[:, 4] - state[:, 1] * state[:, 3]) ** 2
        energy = 0.5 * new_speed ** 2 - mu / radius
        margins[:, i] = ang_mom2 / (mu * r_f) - 2.0 - 2.0 * energy * r_f / mu
    state = kepler_propagate_fast(state, last_coast, mu)
    target = problem.planar_target_tf
    speed = np.linalg.norm(state[:, 3:], axis=1)
    target_speed = np.linalg.norm(target[3:])
    dv[:, n - 1] = target_speed - speed
    cross = (state[:, 3] * target[4] - state[:, 4] * target[3]) / speed   # |v_T| sin(angle between velocities)
    return dict(dv=dv, margins=margins, position_error=state[:, :2] - target[:2], direction_error=cross,
                last_coast=last_coast)


class _Evaluator:
    """Caches one batch (the point and its 2 x n_var central-difference neighbours) per parameter vector."""

    def __init__(self, problem: _Problem):
        self.problem = problem
        self._key = None

    def _evaluate(self, z):
        key = z.tobytes()
        if key == self._key:
            return
        n_var = z.size
        offsets = np.concatenate([np.zeros((1, n_var)), FD_STEP * np.eye(n_var), -FD_STEP * np.eye(n_var)])
        batch = z[None, :] + offsets
        out = _simulate(self.problem, batch)
        values = self._constraint_vectors(batch, out)
        self._values = {name: v[0] for name, v in values.items()}
        self._jacobians = {name: (v[1:n_var + 1] - v[n_var + 1:]).T / (2 * FD_STEP) for name, v in values.items()}
        self._key = key

    def _constraint_vectors(self, batch, out):
        n = self.problem.n
        slack = batch[:, 2 * n - 2:]
        dv = out['dv'] / V_SCALE
        eq = np.concatenate([out['position_error'] / 1e3, out['direction_error'][:, None]], axis=1)  # km, m/s
        ineq = np.concatenate([slack - dv, slack + dv, 100.0 * out['margins'],
                               ((out['last_coast'] - self.problem.min_coast) / T_SCALE)[:, None]], axis=1)
        return dict(eq=eq, ineq=ineq)

    def value(self, name, z):
        self._evaluate(z)
        return self._values[name]

    def jacobian(self, name, z):
        self._evaluate(z)
        value = self._jacobians[name]
        return value if value.ndim == 2 else value[None, :]


def _bounds(problem: _Problem):
    n = problem.n
    coast = [(problem.min_coast / T_SCALE, problem.transfer_time / T_SCALE)] * (n - 1)
    semi = [(problem.a_bounds[0] / A_SCALE, problem.a_bounds[1] / A_SCALE)] * (n - 1)
    slack = [(0.0, 10.0)] * n
    return coast + semi + slack


def _initial_vector(problem: _Problem, guess: DesignGuess):
    n = problem.n
    coasts = np.asarray(guess.coast_durations, dtype=float)
    semi = np.asarray(guess.semi_major_axes, dtype=float)
    if coasts.shape != (n,) or semi.shape != (n - 1,):
        raise ValueError(f'guess {guess.name!r}: need {n} coast durations and {n - 1} semi-major axes, '
                         f'got {coasts.shape} and {semi.shape}')
    coasts = coasts / coasts.sum() * problem.transfer_time
    lo, hi = problem.a_bounds
    z = np.concatenate([coasts[:-1] / T_SCALE, np.clip(semi, lo, hi) / A_SCALE, np.zeros(n)])
    bounds = np.array(_bounds(problem))
    z = np.clip(z, bounds[:, 0], bounds[:, 1])
    dv = _simulate(problem, z[None])['dv'][0]
    z[2 * n - 2:] = np.abs(dv) / V_SCALE + 1e-3       # feasible slacks
    return z


def _structured_guesses(problem: _Problem):
    """Physically motivated starts: dip to just above the floor, phase there, climb to the target.

    Orbit 2 halfway down, orbits 3..N-1 low, orbit N the transfer up (a Hohmann-like ellipse);
    equal coasts, and a variant that dives at once (short first coast).
    """
    n = problem.n
    r_low = problem.floor_radius + 20e3
    a_servicer, a_target = problem.a_endpoints
    semi = np.full(n - 1, r_low)
    semi[0] = 0.5 * (a_servicer + r_low)
    semi[-1] = 0.5 * (r_low + a_target)
    if n == 2:
        semi = np.array([0.5 * (a_servicer + a_target)])
    equal = np.ones(n)
    early = np.concatenate([[0.05], np.ones(n - 1)])
    return [DesignGuess(equal, semi, 'dip-equal'), DesignGuess(early, semi, 'dip-early')]


def _seeded_guesses(problem: _Problem, count, seed):
    """Quasi-random but reproducible starts: coast fractions ~ Dirichlet(1), a_i uniform in [r_floor, 1.1 a_max]."""
    rng = np.random.default_rng(seed)
    lo = problem.floor_radius
    hi = 1.1 * max(problem.a_bounds[0], problem.a_bounds[1] / 2.0)
    return [DesignGuess(rng.dirichlet(np.ones(problem.n)), rng.uniform(lo, hi, problem.n - 1), f'seeded-{k}')
            for k in range(count)]


def _spread_penalty(coasts, mean_coast):
    """Tie-break [km/s]: SPREAD_WEIGHT * sum((T_i - T/N) / (T/N))^2 over all N coasts. It fixes where a
    null impulse sits (the least-Delta-v design may leave one impulse at ~0) and costs < 0.01 m/s."""
    last = mean_coast * (coasts.size + 1) - np.sum(coasts)
    deviations = (np.append(coasts, last) - mean_coast) / mean_coast
    return SPREAD_WEIGHT * float(np.sum(deviations ** 2))


def _spread_penalty_grad(coasts, mean_coast):
    last = mean_coast * (coasts.size + 1) - np.sum(coasts)
    d_first = 2 * (coasts - mean_coast) / mean_coast ** 2
    d_last = 2 * (last - mean_coast) / mean_coast ** 2
    return SPREAD_WEIGHT * (d_first - d_last)


def _solve(problem: _Problem, z0, max_iter, ftol=1e-12):
    evaluator = _Evaluator(problem)
    n = problem.n
    mean_coast = problem.transfer_time / n / T_SCALE

    def objective(z):
        return float(np.sum(z[2 * n - 2:]) + _spread_penalty(z[:n - 1], mean_coast))

    def objective_grad(z):
        return np.concatenate([_spread_penalty_grad(z[:n - 1], mean_coast), np.zeros(n - 1), np.ones(n)])

    result = minimize(objective, z0, jac=objective_grad,
                      bounds=_bounds(problem), method='SLSQP',
                      constraints=[dict(type='eq', fun=lambda z: evaluator.value('eq', z),
                                        jac=lambda z: evaluator.jacobian('eq', z)),
                                   dict(type='ineq', fun=lambda z: evaluator.value('ineq', z),
                                        jac=lambda z: evaluator.jacobian('ineq', z))],
                      options=dict(maxiter=max_iter, ftol=ftol))
    return result


def _to_impulses(problem: _Problem, z):
    n = problem.n
    coasts = np.concatenate([z[:n - 1] * T_SCALE, [problem.transfer_time - np.sum(z[:n - 1] * T_SCALE)]])
    dv = _simulate(problem, z[None])['dv'][0]
    return np.cumsum(coasts), dv


def design_reference(servicer_rv0, target_rv0, *, n_impulses=5, transfer_time=9000.0,
                     constants: EarthConstants = STANDARD, floor_altitude=DEFAULT_FLOOR_ALTITUDE_M,
                     min_coast=60.0, guesses=(), n_seeded=4, seed=0, max_iter=200,
                     position_tolerance=1.0, speed_tolerance=1e-3, return_all=False, structured_starts=True):
    """Least-total-Delta-v smooth N-impulse reference meeting the target at ``transfer_time`` (SI, ECI).

    servicer_rv0, target_rv0: coplanar ECI states at t = 0 [m, m/s]; n_impulses N >= 2;
    transfer_time t_f [s]; floor_altitude [m] above the equatorial radius (6378.137 km) for every
    perigee; min_coast [s]: least time between impulses (and before the first); guesses: DesignGuess
    starts tried first (e.g. ``table1_guess``), then two structured starts (dip to the floor, phase,
    climb; left out with structured_starts=False), then n_seeded seeded quasi-random starts (``seed``).
    A design is accepted when the two-body rendezvous misses by <= position_tolerance [m] and
    speed_tolerance [m/s] and every perigee is above the floor. Returns the SmoothReference (and, with
    return_all, also a list of (guess name, total Delta v or None, message) per start).
    Raises ValueError for bad input (non-coplanar states included) and ReferenceDesignError if no
    start meets the constraints.
    """
    problem = make_problem(servicer_rv0, target_rv0, n_impulses=n_impulses, transfer_time=transfer_time,
                           constants=constants, floor_altitude=floor_altitude, min_coast=min_coast)
    starts = list(guesses)
    if structured_starts:
        starts += _structured_guesses(problem)
    starts += _seeded_guesses(problem, n_seeded, seed)
    best, log, _ = solve_from_starts(problem, starts, max_iter=max_iter, position_tolerance=position_tolerance,
                                     speed_tolerance=speed_tolerance)
    if best is None:
        raise ReferenceDesignError(
            f'no smooth {n_impulses}-impulse reference meets the target in {problem.transfer_time:.1f} s with '
            f'every perigee above {floor_altitude / 1e3:.0f} km (tried {len(starts)} starts); the transfer time '
            f'may be too short for the phase to be made up above the floor')
    return (best, log) if return_all else best


def make_problem(servicer_rv0, target_rv0, *, n_impulses, transfer_time, constants: EarthConstants = STANDARD,
                 floor_altitude=DEFAULT_FLOOR_ALTITUDE_M, min_coast=60.0) -> _Problem:
    """Check the inputs of ``design_reference`` and set up its fixed-time problem (ValueError for bad input)."""
    servicer_rv0 = _check_state(servicer_rv0, 'servicer_rv0')
    target_rv0 = _check_state(target_rv0, 'target_rv0')
    mu = constants.mu
    el.check_cartesian(servicer_rv0, mu, 'servicer_rv0')
    el.check_cartesian(target_rv0, mu, 'target_rv0')
    if not (isinstance(n_impulses, (int, np.integer)) and n_impulses >= 2):
        raise ValueError(f'n_impulses must be an integer >= 2, got {n_impulses!r}')
    transfer_time = float(as_finite(transfer_time, 'transfer_time'))
    min_coast = float(as_finite(min_coast, 'min_coast'))
    floor_altitude = float(as_finite(floor_altitude, 'floor_altitude'))
    if not min_coast > 0:
        raise ValueError(f'min_coast must be > 0 [s], got {min_coast}')
    if not transfer_time > n_impulses * min_coast:
        raise ValueError(f'transfer_time must exceed n_impulses * min_coast = {n_impulses * min_coast} s, '
                         f'got {transfer_time}')
    plane = check_coplanar(servicer_rv0, target_rv0)
    floor_radius = EQUATORIAL_RADIUS_M + floor_altitude
    for name, rv in (('servicer_rv0', servicer_rv0), ('target_rv0', target_rv0)):
        r_p = float(perigee_radius(rv, mu))
        if r_p < floor_radius:
            raise ValueError(f'{name}: orbit perigee {r_p / 1e3:.1f} km is below the floor radius '
                             f'{floor_radius / 1e3:.1f} km; no reference can keep every perigee above it')
    planar = plane.to_plane(np.stack([servicer_rv0, kepler_propagate(target_rv0, transfer_time, mu)]))
    planar[:, [2, 5]] = 0.0
    a_ends = (float(semi_major_axis(servicer_rv0, mu)), float(semi_major_axis(target_rv0, mu)))
    return _Problem(planar[0], planar[1], n_impulses, transfer_time, mu, floor_radius + FLOOR_MARGIN_M, min_coast,
                    (floor_radius, 2.0 * max(a_ends)), a_ends, servicer_rv0, target_rv0, constants, floor_altitude)


def solve_from_starts(problem: _Problem, starts, *, max_iter=200, position_tolerance=1.0, speed_tolerance=1e-3,
                      ftol=1e-12):
    """SLSQP from each DesignGuess in ``starts``; the cheapest accepted design wins (vanishing impulses pinned).

    ftol: SLSQP's objective tolerance [km/s] (a looser one is a quicker, slightly less polished design).

    Returns (SmoothReference or None, log of (guess name, total Delta v [m/s] or None, message) per start,
    least two-body miss [m] at t_f among the starts whose orbits all keep the floor, or inf if none did).
    """
    best, log, least_miss = None, [], np.inf
    for guess in starts:
        result = _solve(problem, _initial_vector(problem, guess), max_iter, ftol)
        times, dv = _to_impulses(problem, result.x)
        flown = _simulate(problem, result.x[None])
        if np.all(flown['margins'] >= 0.0) and flown['last_coast'][0] > 0.0:
            least_miss = min(least_miss, float(np.linalg.norm(flown['position_error'][0])))
        try:
            if np.any(np.diff(np.concatenate([[0.0], times])) < problem.min_coast - 1e-6):
                raise ReferenceRefused('coast shorter than min_coast')
            reference = SmoothReference.from_impulses(problem.servicer_rv0, problem.target_rv0, times, dv,
                                                      problem.constants, problem.floor_altitude)
            miss, speed_error = reference.rendezvous_error()
            if miss > position_tolerance or speed_error > speed_tolerance:
                raise ReferenceRefused(f'misses the target by {miss:.3g} m, {speed_error:.3g} m/s')
        except ReferenceRefused as error:
            log.append((guess.name, None, f'{result.message}; rejected: {error}'))
            continue
        log.append((guess.name, reference.total_delta_v, result.message))
        if best is None or reference.total_delta_v < best.total_delta_v:
            best = reference
    if best is not None:
        best = pin_vanishing_impulses(best, problem.constants, problem.floor_altitude)
    return best, log, least_miss


def pin_vanishing_impulses(reference: SmoothReference, constants: EarthConstants = STANDARD,
                           floor_altitude=DEFAULT_FLOOR_ALTITUDE_M) -> SmoothReference:
    """The reference with every impulse i < N of |Delta v_i| < VANISHING_DELTA_V set to 0 and moved to the
    midpoint of its neighbours' times (t_0 = 0); unchanged if there is none. The last impulse is kept."""
    times = np.array(reference.impulse_times, dtype=float)
    dv = np.array(reference.delta_v_tangential, dtype=float)
    vanishing = np.nonzero(np.abs(dv[:-1]) < VANISHING_DELTA_V)[0]
    if vanishing.size == 0:
        return reference
    for k in vanishing:
        previous = times[k - 1] if k > 0 else 0.0
        times[k] = 0.5 * (previous + times[k + 1])
        dv[k] = 0.0
    return SmoothReference.from_impulses(reference.servicer_rv0, reference.target_rv0, times, dv, constants,
                                         floor_altitude)


def guess_from_reference(reference: SmoothReference, name='previous') -> DesignGuess:
    """A start from an existing reference (continuation along a transfer-time sweep)."""
    return DesignGuess(reference.coast_durations, reference.orbits()['a'][1:-1], name)


def table1_guess(omega_in_anomaly=True) -> DesignGuess:
    """Table 1 as a start: its coasts (correct Kepler timing by default) and its a_2..a_5 (N = 5)."""
    times, _ = table1.impulse_times(omega_in_anomaly)
    return DesignGuess(times, np.array(table1.TABLE1_A_KM[1:5]) * table1.KM, 'table1')
