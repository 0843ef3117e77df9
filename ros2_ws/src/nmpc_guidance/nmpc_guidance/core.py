"""The NMPC guidance node's ROS-free core: Algorithm 1's sequencing over a SmoothReference (SI, ECI).

Algorithm 1 of the NMPC paper, for a reference of N impulses at t_1 < ... < t_N:

- impulse k = 1..N-2: at its burn start, the fixed-final-time problem (29) over the horizon to the
  next impulse's burn start (``gnc_core.guidance.nmpc.HorizonProblem``, weights Q, R of the
  horizons before the last);
- impulse N-1: the free-final-time problem (31) with the terminal soft constraint H on the
  servicer-target difference at t_N (``FinalHorizonProblem``); its optimal T_N moves impulse N;
- impulse N: matches the target's velocity at t_N. The core recomputes it from the feedback taken
  at its burn start (``final_impulse='feedback'``, default: both states predicted with the process
  model to the burn midpoint t_N, dv = v_target - v_servicer); ``'predicted'`` keeps the value the
  last horizon's solve predicted (the paper's u_N).

Burns: each burn of ``burn_duration`` is centred on its impulse time (it starts at t_k - burn/2),
and the feedback is the state at the burn start, as the guidance core expects. The node runs on
ticks: a decision is taken at the first tick at or after its planned burn start minus
``decision_lead``. With no lead the burn starts at that tick (up to one tick late); with a lead of
at least one tick the burn starts exactly at its planned time, between ticks (the plant splits its
integration there), and the feedback is predicted from the tick to the burn start with the process
model. The exact time matters for the last impulse: it meets the target at ~270 m/s relative speed
here, so a burn one second late would miss by ~270 m.

Fallbacks (the reference command u_d is published instead of a solve):
- no feedback state within the node's timeout (``fallback``);
- a horizon with no feasible candidate (every candidate unbound or too eccentric: the target not
  reachable in the horizon), or a solve that raises (``decide`` catches it and falls back).
A fallback at impulse N-1 keeps the reference t_N; a fallback at impulse N publishes the
reference's last impulse.

Impulse bound: every impulse commanded (solved, velocity match, fallback, hold) is at most
``GuidanceConfig.impulse_bound(spent)``: the smaller of u_max * burn (the paper's |u| <= u_max of
(29)/(31)) and what the spacecraft can fly in that burn by guidance's onboard model of its
propulsion (``gnc_core.propulsion``: thrust over the initial mass times the burn, and the rocket
equation over the propellant left after ``spent``, the |dv| of every burn guidance commanded before).
Guidance counts the burns it commanded, not those the plant reports flown: the plant flies only
guidance's commands, so the commanded ones are at least the flown ones (a burn the plant refused
still counts: the estimate of the propellant left is never above the truth), and the bound needs no
input beyond the decision's own states (no wait on another topic, so no loss of determinism). A
decision whose impulse is held to the bound says so in its message.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from gnc_core.guidance import ga, nmpc
from gnc_core.guidance.prediction import ProcessModel
from gnc_core.guidance.reference import SmoothReference
from gnc_core.propulsion import ROUND_OFF, Propulsion

NS_PER_S = 1_000_000_000
FINAL_IMPULSE_MODES = ('feedback', 'predicted')

KIND_TRACKING = 'tracking'     # (29)
KIND_FINAL = 'final'           # (31)
KIND_MATCH = 'match'           # the last, velocity-matching impulse
KIND_MIDCOURSE = 'midcourse'   # a re-solve of (31) inside the last horizon (not in the paper)
KIND_REFERENCE = 'reference'   # fallback: the reference impulse u_d


@dataclasses.dataclass(frozen=True)
class GuidanceConfig:
    """Everything the sequencer needs besides the reference (SI; weights in the paper's units).

    model: the ProcessModel (its burn_duration is the burn [s]); horizon_ga / final_ga: GA settings
    of (29) / (31); tracking_weights (Q, R) / final_weights (Q, R, H); u_max [m/s^2] or None;
    dv_bound [m/s]: GA box on each correction component; final_horizon_factors (low, high): the T_N
    box as factors of the reference T_N; n_nodes, sum_mode: the cost's quadrature (nmpc);
    polish: Levenberg-Marquardt after the GA (not in the paper); seed: GA seed (a stream per horizon);
    final_impulse: 'feedback' | 'predicted'; decision_lead [s]: decide this long before the burn start;
    midcourse_fractions: not in the paper (default none): re-solve the free-final-time problem (31) from
    the feedback at these fractions of the last horizon (from the burn start of impulse N-1 to t_N), with
    a zero reference impulse (a correction burn), each moving t_N again.
    propulsion: the onboard model of the servicer's propulsion (gnc_core.propulsion.Propulsion; default the
    NMPC paper's servicer, as the orbit plant's) or None (no limit but u_max).
    """

    model: ProcessModel
    horizon_ga: ga.GASettings = ga.PAPER_HORIZON
    final_ga: ga.GASettings = ga.PAPER_FINAL
    tracking_weights: nmpc.Weights = nmpc.PAPER_TRACKING_WEIGHTS
    final_weights: nmpc.Weights = nmpc.PAPER_FINAL_WEIGHTS
    u_max: float | None = 40.0
    dv_bound: float = 100.0
    final_horizon_factors: tuple = (0.5, 2.0)
    n_nodes: int = 16
    sum_mode: str = 'mean'
    polish: bool = False
    seed: int = 0
    final_impulse: str = 'feedback'
    decision_lead: float = 0.0
    midcourse_fractions: tuple = ()
    propulsion: Propulsion | None = Propulsion()

    def __post_init__(self):
        if not isinstance(self.model, ProcessModel):
            raise ValueError('model must be a ProcessModel')
        for name in ('horizon_ga', 'final_ga'):
            if not isinstance(getattr(self, name), ga.GASettings):
                raise ValueError(f'{name} must be a GASettings')
        if self.final_weights.H is None:
            raise ValueError('final_weights.H is required (terminal soft constraint of (30))')
        if self.u_max is not None and not (math.isfinite(self.u_max) and self.u_max > 0):
            raise ValueError(f'u_max must be > 0 [m/s^2] or None, got {self.u_max!r}')
        if not (math.isfinite(self.dv_bound) and self.dv_bound > 0):
            raise ValueError(f'dv_bound must be > 0 [m/s], got {self.dv_bound!r}')
        low, high = self.final_horizon_factors
        if not (math.isfinite(low) and math.isfinite(high) and 0 < low < 1 < high):
            raise ValueError(f'final_horizon_factors must satisfy 0 < low < 1 < high, got {(low, high)!r}')
        if self.final_impulse not in FINAL_IMPULSE_MODES:
            raise ValueError(f'final_impulse must be one of {FINAL_IMPULSE_MODES}, got {self.final_impulse!r}')
        if not (math.isfinite(self.decision_lead) and self.decision_lead >= 0):
            raise ValueError(f'decision_lead must be >= 0 [s], got {self.decision_lead!r}')
        fractions = tuple(float(f) for f in self.midcourse_fractions)
        if not all(math.isfinite(f) and 0 < f < 1 for f in fractions) or list(fractions) != sorted(set(fractions)):
            raise ValueError(f'midcourse_fractions must be increasing, each in (0, 1), got {self.midcourse_fractions!r}')
        object.__setattr__(self, 'midcourse_fractions', fractions)
        if self.propulsion is not None and not isinstance(self.propulsion, Propulsion):
            raise ValueError(f'propulsion must be a gnc_core.propulsion.Propulsion or None, got {self.propulsion!r}')

    @property
    def burn_duration(self) -> float:
        return self.model.burn_duration

    def impulse_bound(self, spent_mps: float = 0.0) -> float | None:
        """The largest |dv| [m/s] of the next impulse after burns of |dv| summing to spent_mps [m/s]:
        the smaller of u_max * burn_duration and the onboard propulsion's ``burn_limit`` (thrust over the
        initial mass times the burn; the rocket equation over the propellant left); None: no bound."""
        bounds = [] if self.u_max is None else [self.u_max * self.burn_duration]
        if self.propulsion is not None:
            bounds.append(self.propulsion.burn_limit(self.burn_duration, spent_mps))
        return min(bounds) if bounds else None

    def bound_note(self, delta_v, spent_mps: float = 0.0) -> str:
        """Why ``delta_v`` (3,) [m/s] is as long as it is, if it is held to ``impulse_bound`` (else '')."""
        bound = self.impulse_bound(spent_mps)
        if bound is None or delta_v is None or float(np.linalg.norm(delta_v)) < bound * (1.0 - ROUND_OFF):
            return ''
        parts = [] if self.u_max is None else [f'u_max * burn {self.u_max * self.burn_duration:.6g} m/s']
        if self.propulsion is not None:
            p = self.propulsion
            parts += [f'thrust {p.thrust_delta_v(self.burn_duration):.6g} m/s ({p.thrust_n:g} N / {p.mass_kg:g} kg over '
                      f'{self.burn_duration:g} s)',
                      f'propellant left {p.delta_v_left(spent_mps):.6g} m/s ({spent_mps:.6g} of '
                      f'{p.delta_v_capacity_mps:.6g} m/s commanded)']
        return f'|dv| held to the bound {bound:.6g} m/s (the least of: {"; ".join(parts)})'


@dataclasses.dataclass
class Decision:
    """One impulse decided: what to command and what to report.

    index: impulse k (1-based); kind: tracking | final | match | reference; burn_start [s];
    burn_duration [s]; delta_v (3,) [m/s, ECI]; cost (paper units, NaN if none); predicted_miss [m]
    (NaN if none); solve_wall_time [s]; generations; t_final [s]: the planned t_N after this
    decision; fallback: True when delta_v is the reference impulse because no solve could be used;
    message: why (empty if healthy); solution: the HorizonSolution (None for match/fallback);
    feedback_time [s]: stamp of the states used (NaN for a fallback without state); bounded: True
    when |delta_v| is held to GuidanceConfig.impulse_bound (the message says which limit).
    """

    index: int
    kind: str
    burn_start: float
    burn_duration: float
    delta_v: np.ndarray
    cost: float
    predicted_miss: float
    solve_wall_time: float
    generations: int
    t_final: float
    fallback: bool = False
    message: str = ''
    solution: nmpc.HorizonSolution | None = None
    feedback_time: float = math.nan
    bounded: bool = False


class GuidancePlan:
    """Algorithm 1's sequencing: which impulse is next, when it is due, which problem decides it.

    reference: the SmoothReference (X_d(t) = reference.state(t), u_d = reference.impulses);
    config: GuidanceConfig. Times are sim seconds from the reference's t = 0.
    """

    def __init__(self, reference: SmoothReference, config: GuidanceConfig):
        if not isinstance(reference, SmoothReference):
            raise ValueError('reference must be a SmoothReference')
        if reference.n_impulses < 2:
            raise ValueError('the reference needs at least 2 impulses (a horizon and a velocity match)')
        self.reference = reference
        self.config = config
        schedule = reference.impulses
        self.reference_times = schedule.times.astype(float).copy()
        self.reference_dv = schedule.delta_v.astype(float).copy()
        half = 0.5 * config.burn_duration
        if self.reference_times[0] - half < 0:
            raise ValueError(f'the first impulse (t = {self.reference_times[0]:.3f} s) is less than half a burn '
                             f'({half:.3f} s) after t = 0: its burn cannot be centred on it')
        if np.any(np.diff(self.reference_times) <= config.burn_duration):
            raise ValueError('impulses of the reference are closer than one burn duration')
        self.impulse_times = self.reference_times.copy()    # t_N moves after the last horizon's solve
        self.decisions: list[Decision] = []
        n = self.n_impulses
        # The decisions in order: (impulse index, kind, mid-course fraction or None).
        self.steps = ([(k, self.kind_of(k), None) for k in range(1, n)]
                      + [(n - 1, KIND_MIDCOURSE, f) for f in config.midcourse_fractions] + [(n, KIND_MATCH, None)])
        self._final_start = None                            # burn start of impulse N-1, once decided

    # --- sequencing ---------------------------------------------------------------------------------
    @property
    def n_impulses(self) -> int:
        return int(self.reference_times.size)

    @property
    def next_step(self):
        """(impulse index, kind, mid-course fraction) of the next decision; None when all are decided."""
        i = len(self.decisions)
        return self.steps[i] if i < len(self.steps) else None

    @property
    def next_index(self) -> int | None:
        """Impulse k (1-based) to decide next (N-1 for a mid-course re-solve); None when all are decided."""
        step = self.next_step
        return None if step is None else step[0]

    @property
    def done(self) -> bool:
        return self.next_index is None

    def kind_of(self, k: int) -> str:
        n = self.n_impulses
        if k == n:
            return KIND_MATCH
        return KIND_FINAL if k == n - 1 else KIND_TRACKING

    def planned_burn_start(self, k: int) -> float:
        """Planned burn start t_k - burn/2 [s] of impulse k (with the current t_N)."""
        return float(self.impulse_times[k - 1] - 0.5 * self.config.burn_duration)

    def decision_time(self, k: int) -> float:
        """Decision time [s] of impulse k (the planned burn start minus the lead)."""
        return self.planned_burn_start(k) - self.config.decision_lead

    def next_decision_time(self) -> float | None:
        """Decision time [s] of the next decision (a mid-course one at its fraction of the last horizon)."""
        step = self.next_step
        if step is None:
            return None
        k, kind, fraction = step
        if kind != KIND_MIDCOURSE:
            return self.decision_time(k)
        start = self._final_start if self._final_start is not None else self.planned_burn_start(k)
        return start + fraction * (self.t_final - start) - self.config.decision_lead

    def due(self, t: float) -> bool:
        """True if the next decision is to be taken at time t [s] (the first tick at or after its decision time)."""
        when = self.next_decision_time()
        return when is not None and t >= when - 1e-9

    def due_ns(self, t_ns: int) -> bool:
        when = self.next_decision_time()
        return when is not None and t_ns >= round(when * NS_PER_S)

    # --- decisions ------------------------------------------------------------------------------------
    def decide(self, t: float, servicer_rv, target_rv) -> Decision:
        """Decide the next impulse from the states (6,) (6,) [m, m/s, ECI] stamped at time t [s].

        The burn starts at its planned time if that is after t (with decision_lead > 0: the exact t_k - burn/2,
        between ticks; the feedback is predicted to it with the process model), else at t.
        Returns the Decision (also appended to ``decisions``).
        A solve without a feasible candidate, or one that raises, falls back to the reference impulse.
        """
        k = self.next_index
        if k is None:
            raise RuntimeError('every impulse has been decided')
        servicer_rv = _state(servicer_rv, 'servicer_rv')
        target_rv = _state(target_rv, 'target_rv')
        t0 = self._burn_start(t)
        if t0 > t:
            servicer_rv = self.config.model.coast(servicer_rv, t0 - float(t))
            target_rv = self.config.model.coast(target_rv, t0 - float(t))
        kind = self.next_step[1]
        start = time.perf_counter()
        try:
            if kind == KIND_MATCH:
                decision = self._match(k, t0, servicer_rv, target_rv)
            else:
                decision = self._solve(k, kind, t0, servicer_rv, target_rv)
        except (ValueError, RuntimeError, FloatingPointError) as exc:
            decision = self._reference_decision(k, t0, f'horizon {k}: solve failed ({exc}); keeping the reference '
                                                      f'impulse', time.perf_counter() - start)
        decision.feedback_time = float(t)
        self._append(decision)
        return decision

    def _append(self, decision: Decision) -> None:
        """Record a decision (its message says if its impulse is held to the bound)."""
        note = self.config.bound_note(decision.delta_v, self.total_delta_v())
        if note:
            decision.bounded = True
            decision.message = f'{decision.message}; {note}' if decision.message else f'impulse {decision.index}: {note}'
        self.decisions.append(decision)

    def impulse_bound(self) -> float | None:
        """The largest |dv| [m/s] of the next impulse (GuidanceConfig.impulse_bound after the ones decided)."""
        return self.config.impulse_bound(self.total_delta_v())

    def _burn_start(self, t) -> float:
        """Burn start [s] of the next decision taken at time t: its planned burn start if that is still
        ahead (a decision taken decision_lead early), else t (the tick at or after it)."""
        planned = self.next_decision_time() + self.config.decision_lead
        return planned if planned > float(t) + 1e-6 else float(t)       # (1 us: round-off of t_k - burn/2)

    def fallback(self, t: float, reason: str) -> Decision:
        """Decide the next impulse without feedback (no state arrived): the reference impulse, burn at t + lead."""
        k = self.next_index
        if k is None:
            raise RuntimeError('every impulse has been decided')
        decision = self._reference_decision(k, self._burn_start(t), reason, 0.0)
        self._append(decision)
        return decision

    def _reference_decision(self, k, t0, reason, wall):
        midcourse = self.next_step[1] == KIND_MIDCOURSE
        if self.next_step[1] == KIND_FINAL:
            self._final_start = t0
        dv = np.zeros(3) if midcourse else self._clip(self.reference_dv[k - 1].copy())
        return Decision(index=k, kind=KIND_REFERENCE, burn_start=t0, burn_duration=self.config.burn_duration,
                        delta_v=dv, cost=math.nan,
                        predicted_miss=math.nan, solve_wall_time=wall, generations=0,
                        t_final=float(self.impulse_times[-1]), fallback=True, message=reason)

    def _clip(self, dv):
        dv_max = self.impulse_bound()
        norm = float(np.linalg.norm(dv))
        return dv if dv_max is None or norm <= dv_max else dv * (dv_max / norm)

    def problem(self, k: int, t0: float, servicer_rv, target_rv, midcourse: bool = False, dv_max='next'):
        """The horizon problem of impulse k (< N) with the burn starting at t0 [s] from these states
        (``midcourse``: a re-solve of (31) inside the last horizon, reference impulse zero); its impulse
        bound ``dv_max`` [m/s] is by default the next impulse's (``impulse_bound``)."""
        cfg = self.config
        dv_max = self.impulse_bound() if dv_max == 'next' else dv_max
        common = dict(n_nodes=cfg.n_nodes, dv_max=dv_max, dv_bound=cfg.dv_bound, sum_mode=cfg.sum_mode)
        dv_ref = np.zeros(3) if midcourse else self.reference_dv[k - 1]
        if self.kind_of(k) == KIND_TRACKING:
            horizon = self.planned_burn_start(k + 1) - t0
            return nmpc.HorizonProblem(cfg.model, servicer_rv, t0, horizon, dv_ref, self.reference.state,
                                       cfg.tracking_weights, **common)
        horizon = float(self.impulse_times[-1]) - t0       # to t_N (the last burn's midpoint)
        low, high = cfg.final_horizon_factors
        bounds = (max(low * horizon, cfg.burn_duration * 1.01), high * horizon)
        return nmpc.FinalHorizonProblem(cfg.model, servicer_rv, t0, horizon, dv_ref, self.reference.state,
                                        target_rv, cfg.final_weights, horizon_bounds=bounds, **common)

    def solver_settings(self, k: int, kind: str, index: int) -> tuple[ga.GASettings, str]:
        """(GA settings, name of the GA's random stream) of the solve of impulse k of this kind, the
        ``index``-th decision (0-based; it names a mid-course re-solve's stream)."""
        settings = self.config.horizon_ga if kind == KIND_TRACKING else self.config.final_ga
        return settings, (f'horizon-{k}' if kind != KIND_MIDCOURSE else f'midcourse-{index}')

    def reference_problems(self):
        """The problems ``decide`` solves (impulses 1..N-1, then the mid-course re-solves), built as it builds
        them but each at its planned time on the reference (t_k - burn/2; a mid-course one at its fraction
        of the reference's last horizon) from the reference's own states there (servicer X_d, target
        two-body), without ROS or a plant: a list of (k, kind, problem, GA settings, GA stream). For
        benchmarks and studies of the solver; the plan itself is not advanced. Each impulse bound counts
        the reference impulses before it as spent."""
        out = []
        for k, kind, fraction in self.steps:
            if kind == KIND_MATCH:
                continue
            t0 = self.planned_burn_start(k)
            if kind == KIND_MIDCOURSE:
                t0 += fraction * (self.t_final - t0)
            spent = float(np.linalg.norm(self.reference_dv[:k if kind == KIND_MIDCOURSE else k - 1], axis=1).sum())
            problem = self.problem(k, t0, self.reference.state(t0), self.reference.target_state(t0),
                                   midcourse=kind == KIND_MIDCOURSE, dv_max=self.config.impulse_bound(spent))
            out.append((k, kind, problem) + self.solver_settings(k, kind, len(out)))
        return out

    def _solve(self, k, kind, t0, servicer_rv, target_rv):
        cfg = self.config
        problem = self.problem(k, t0, servicer_rv, target_rv, midcourse=kind == KIND_MIDCOURSE)
        settings, stream = self.solver_settings(k, kind, len(self.decisions))
        solution = problem.solve(settings, rng=ga.make_rng(cfg.seed, stream), polish=cfg.polish)
        if not solution.feasible:
            return self._reference_decision(
                k, t0, f'horizon {k}: no feasible candidate (every candidate impulse leaves an unbound or e >= 0.95 '
                       f'orbit: the reference is not reachable in this horizon); keeping the reference impulse',
                solution.wall_time)
        if kind == KIND_FINAL:
            self._final_start = t0
        if kind in (KIND_FINAL, KIND_MIDCOURSE):
            self.impulse_times[-1] = t0 + solution.horizon
            self._predicted_final_impulse = solution.final_impulse.copy()
        return Decision(index=k, kind=kind, burn_start=t0, burn_duration=cfg.burn_duration,
                        delta_v=solution.dv.copy(), cost=solution.cost, predicted_miss=solution.predicted_miss,
                        solve_wall_time=solution.wall_time, generations=solution.ga.generations,
                        t_final=float(self.impulse_times[-1]), solution=solution)

    def _match(self, k, t0, servicer_rv, target_rv):
        cfg = self.config
        start = time.perf_counter()
        half = 0.5 * cfg.burn_duration
        predicted = getattr(self, '_predicted_final_impulse', None)
        servicer_mid = cfg.model.coast(servicer_rv, half)
        target_mid = cfg.model.coast(target_rv, half)
        miss = float(np.linalg.norm(servicer_mid[:3] - target_mid[:3]))
        if cfg.final_impulse == 'predicted' and predicted is not None:
            dv = predicted
        else:
            dv = target_mid[3:] - servicer_mid[3:]
        self.impulse_times[-1] = t0 + half
        return Decision(index=k, kind=KIND_MATCH, burn_start=t0, burn_duration=cfg.burn_duration,
                        delta_v=self._clip(np.asarray(dv, dtype=float)), cost=math.nan, predicted_miss=miss,
                        solve_wall_time=time.perf_counter() - start, generations=0,
                        t_final=float(self.impulse_times[-1]))

    # --- summaries ------------------------------------------------------------------------------------
    @property
    def t_final(self) -> float:
        return float(self.impulse_times[-1])

    def total_delta_v(self) -> float:
        """Sum of |dv| [m/s] of the impulses decided so far (what the next one's propellant bound counts)."""
        return float(sum(np.linalg.norm(d.delta_v) for d in self.decisions))


def _state(rv, name):
    rv = np.asarray(rv, dtype=float)
    if rv.shape != (6,) or not np.all(np.isfinite(rv)):
        raise ValueError(f'{name} must be 6 finite numbers [m, m/s], got {rv!r}')
    return rv


def state_problem(rv, mu: float) -> str | None:
    """Why an osculating ECI state (6,) [m, m/s] cannot be feedback (None if it can): NaN/Inf, inside
    the Earth, unbound."""
    rv = np.asarray(rv, dtype=float)
    if rv.shape != (6,) or not np.all(np.isfinite(rv)):
        return 'position/velocity contain NaN or Inf'
    r = float(np.linalg.norm(rv[:3]))
    if r < 6.0e6:
        return f'radius {r / 1e3:.3f} km is inside the Earth'
    energy = 0.5 * float(rv[3:] @ rv[3:]) - mu / r
    if energy >= 0:
        return 'the orbit is unbound (specific energy >= 0)'
    return None
