"""Guidance across the mission's phases (ROS-free): wait, design online, fly Algorithm 1, hold.

Modes, in order:

- ``waiting``: no reference yet (``reference.source: online``). Nothing is commanded. When the
  mission manager starts the rendezvous phase at sim time t_c, guidance designs the reference at
  the first tick at or after t_c + ``design_delay`` from the servicer and target states stamped at
  that tick (``gnc_core.guidance.online.design_online``: least Delta v within the maximum transfer
  time, perigee floor kept). The reference's t = 0 is that tick (the plan's *epoch*). A design that
  cannot be made fails the mission (mode ``failed``), with the designer's reason.
- ``flying``: Algorithm 1 over the reference (``core.GuidancePlan``), its times shifted by the
  epoch. With a reference given at start-up (``paper_example``, ``file``) the epoch is 0 and this is
  the first mode.
- ``holding`` (``hold_period`` > 0): after the velocity-matching impulse, a hold correction
  (``gnc_core.guidance.hold``) at the end of that burn and then every ``hold_period``, each aiming at
  the target (plus ``hold_offset_rtn``) one period later. Each is bounded as the plan's impulses are
  (``core.GuidanceConfig.impulse_bound``, counting every burn commanded before it).

Times are integer ns at this interface (the sim clock's); decisions come back as
``core.Decision`` with absolute burn starts [s]. A decision of kind ``design`` commands nothing
(``delta_v`` None).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable

import numpy as np

from gnc_core.guidance import hold
from gnc_core.guidance.reference import ReferenceRefused, SmoothReference

from nmpc_guidance import core

NS_PER_S = core.NS_PER_S
WAITING, FLYING, HOLDING, DONE, FAILED = 'waiting', 'flying', 'holding', 'done', 'failed'
KIND_DESIGN = 'design'
KIND_HOLD = 'hold'


@dataclasses.dataclass(frozen=True)
class MissionSettings:
    """design_delay [s]: from the rendezvous phase's start to the design tick (>= one tick, so the
    phase message is at guidance before it is needed); hold_period [s] (0: no hold);
    hold_offset_rtn (3,) [m]: aim point in the target's RTN frame; hold_radius [m]: a hold decision
    that finds the servicer farther from the target says so in its message (not a fallback)."""

    design_delay: float = 1.0
    hold_period: float = 0.0
    hold_offset_rtn: tuple = (0.0, 0.0, 0.0)
    hold_radius: float = 100.0


class MissionGuidance:
    """One guidance across the phases; ``designer(servicer_rv, target_rv) -> (SmoothReference, summary)``
    designs online (raising ReferenceRefused with the reason when it cannot)."""

    def __init__(self, config: core.GuidanceConfig, settings: MissionSettings,
                 reference: SmoothReference | None = None,
                 designer: Callable | None = None) -> None:
        if (reference is None) == (designer is None):
            raise ValueError('give either a reference (designed at start-up) or a designer (online), not both')
        self.config = config
        self.settings = settings
        self.designer = designer
        self.plan: core.GuidancePlan | None = None
        self.epoch_ns = 0
        self.design_summary: dict | None = None
        self.rendezvous_ns: int | None = None       # when the rendezvous phase began
        self.hold_next_ns: int | None = None
        self.hold_count = 0
        self.hold_delta_v = 0.0                     # sum of |dv| of the hold burns commanded [m/s]
        self.failure = ''
        self.mode = WAITING
        if reference is not None:
            self._fly(reference, 0)

    # --- phases -----------------------------------------------------------------------------------
    def start_rendezvous(self, t_ns: int) -> None:
        """The mission manager's rendezvous phase began at t_ns (only the first one counts)."""
        if self.rendezvous_ns is None:
            self.rendezvous_ns = int(t_ns)

    def design_due_ns(self) -> int | None:
        if self.mode != WAITING or self.rendezvous_ns is None:
            return None
        return self.rendezvous_ns + round(self.settings.design_delay * NS_PER_S)

    def _fly(self, reference: SmoothReference, epoch_ns: int) -> None:
        try:
            self.plan = core.GuidancePlan(reference, self.config)
        except ValueError as exc:
            raise ReferenceRefused(str(exc)) from None
        self.epoch_ns = int(epoch_ns)
        self.mode = FLYING

    @property
    def next_index(self) -> int | None:
        if self.mode == FLYING:
            return self.plan.next_index
        if self.mode == HOLDING:
            return self.plan.n_impulses + self.hold_count + 1
        return None

    def due_ns(self, t_ns: int) -> bool:
        """True when a decision is to be taken at the tick t_ns (it needs both states stamped t_ns)."""
        if self.mode == WAITING:
            due = self.design_due_ns()
            return due is not None and t_ns >= due
        if self.mode == FLYING:
            return self.plan.due_ns(t_ns - self.epoch_ns)
        if self.mode == HOLDING:
            return t_ns >= self.hold_next_ns
        return False

    # --- decisions --------------------------------------------------------------------------------
    def decide(self, t_ns: int, servicer_rv, target_rv) -> core.Decision:
        """The decision due at t_ns from the states stamped t_ns (ECI, m, m/s)."""
        if self.mode == WAITING:
            return self._design(t_ns, servicer_rv, target_rv)
        if self.mode == HOLDING:
            return self._hold(t_ns, servicer_rv, target_rv)
        decision = self.plan.decide((t_ns - self.epoch_ns) / NS_PER_S, servicer_rv, target_rv)
        return self._after_plan(decision)

    def fallback(self, t_ns: int, reason: str) -> core.Decision:
        """No states came for the decision due at t_ns. Flying: the reference impulse; holding: no burn
        this time; waiting: the design cannot be made, the mission fails."""
        if self.mode == FLYING:
            return self._after_plan(self.plan.fallback((t_ns - self.epoch_ns) / NS_PER_S, reason))
        if self.mode == WAITING:
            self.mode, self.failure = FAILED, f'no reference designed: {reason}'
            return _no_command(0, KIND_DESIGN, t_ns / NS_PER_S, self.failure, fallback=True)
        decision = _no_command(self.next_index, KIND_HOLD, t_ns / NS_PER_S, reason, fallback=True)
        self._schedule_next_hold(t_ns)
        return decision

    def _after_plan(self, decision: core.Decision) -> core.Decision:
        """Shift the plan's decision to absolute time; after the last impulse, hold (or done)."""
        epoch_s = self.epoch_ns / NS_PER_S
        decision = dataclasses.replace(decision, burn_start=decision.burn_start + epoch_s,
                                       t_final=decision.t_final + epoch_s,
                                       feedback_time=decision.feedback_time + epoch_s)
        if self.plan.done:
            burn_end_ns = round((decision.burn_start + decision.burn_duration) * NS_PER_S)
            if self.settings.hold_period > 0:
                self.mode, self.hold_next_ns = HOLDING, burn_end_ns
            else:
                self.mode = DONE
        return decision

    def _design(self, t_ns, servicer_rv, target_rv) -> core.Decision:
        start = time.perf_counter()
        t_s = t_ns / NS_PER_S
        try:
            reference, summary = self.designer(servicer_rv, target_rv)
            self._fly(reference, t_ns)
        except ReferenceRefused as exc:
            self.mode, self.failure = FAILED, f'no reference from the states at t = {t_s:.3f} s: {exc}'
            return _no_command(0, KIND_DESIGN, t_s, self.failure, fallback=True,
                               wall=time.perf_counter() - start)
        self.design_summary = dict(summary, design_time_s=t_s)
        return _no_command(0, KIND_DESIGN, t_s, '', wall=time.perf_counter() - start,
                           t_final=t_s + float(reference.impulse_times[-1]))

    def _hold(self, t_ns, servicer_rv, target_rv) -> core.Decision:
        start = time.perf_counter()
        cfg = self.config
        index = self.next_index
        t_s = t_ns / NS_PER_S
        self._schedule_next_hold(t_ns)
        spent = self.commanded_delta_v()
        try:
            correction = hold.hold_correction(cfg.model, servicer_rv, target_rv, self.settings.hold_period,
                                              self.settings.hold_offset_rtn, cfg.impulse_bound(spent))
        except (ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
            return _no_command(index, KIND_HOLD, t_s, f'hold correction {index}: failed ({exc}); no burn',
                               fallback=True, wall=time.perf_counter() - start)
        distance = float(np.linalg.norm(np.asarray(servicer_rv[:3]) - np.asarray(target_rv[:3])))
        outside = (f'hold correction {index}: the servicer is {distance:.1f} m from the target, outside the hold '
                   f'radius of {self.settings.hold_radius:g} m' if distance > self.settings.hold_radius else '')
        note = cfg.bound_note(correction.delta_v, spent)
        if note:
            outside = f'{outside}; {note}' if outside else f'hold correction {index}: {note}'
        self.hold_delta_v += float(np.linalg.norm(correction.delta_v))
        return core.Decision(index=index, kind=KIND_HOLD, burn_start=t_s, burn_duration=cfg.burn_duration,
                             delta_v=correction.delta_v, cost=math.nan, predicted_miss=correction.predicted_miss,
                             solve_wall_time=time.perf_counter() - start, generations=0,
                             t_final=self.plan.t_final + self.epoch_ns / NS_PER_S, message=outside, feedback_time=t_s,
                             bounded=bool(note))

    def commanded_delta_v(self) -> float:
        """Sum of |dv| [m/s] of every burn commanded so far (the plan's and the holds'): what the
        propellant bound of the next one counts as spent (core.GuidanceConfig.impulse_bound)."""
        return (0.0 if self.plan is None else self.plan.total_delta_v()) + self.hold_delta_v

    def _schedule_next_hold(self, t_ns: int) -> None:
        self.hold_count += 1
        self.hold_next_ns = t_ns + round(self.settings.hold_period * NS_PER_S)


def _no_command(index, kind, t_s, message, fallback=False, wall=0.0, t_final=math.nan) -> core.Decision:
    return core.Decision(index=index, kind=kind, burn_start=t_s, burn_duration=0.0, delta_v=None, cost=math.nan,
                         predicted_miss=math.nan, solve_wall_time=wall, generations=0, t_final=t_final,
                         fallback=fallback, message=message, feedback_time=t_s)
