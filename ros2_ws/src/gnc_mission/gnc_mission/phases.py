"""The mission's phases and when they change (ROS-free core of the mission manager).

Phases (gnc_msgs/MissionPhase constants):

1. ``detumble``: from the first state; the magnetorquers damp the tumble, guidance does not fire.
2. ``rendezvous``: once the body's absolute angular rate |omega| [rad/s] has stayed below
   ``rate_threshold_radps`` for ``dwell_s`` of sim time without interruption (checked on every
   attitude state the manager is given: the dwell starts at the first state below the threshold
   and restarts whenever a state is above it). Guidance then designs the reference online and flies it.
3. ``hold``: once guidance reports the velocity-matching impulse (a GuidanceStatus of kind
   ``match``): the servicer is at the target and guidance keeps it there.
4. ``failed``: guidance reports that no reference can be designed (kind ``design`` with fallback),
   with guidance's reason.

Every change carries its sim time [ns] (the stamp of the state or status that caused it), why, and
|omega| then; the sequence is 0 for the first phase, then 1, 2, ...
"""

from __future__ import annotations

import dataclasses
import math

DETUMBLE, RENDEZVOUS, HOLD, FAILED = 1, 2, 3, 4
NAMES = {DETUMBLE: 'detumble', RENDEZVOUS: 'rendezvous', HOLD: 'hold', FAILED: 'failed'}
NS_PER_S = 1_000_000_000


@dataclasses.dataclass(frozen=True)
class PhaseChange:
    """A new phase: its constant, sim time it begins [ns], reason, sequence number, |omega| [rad/s]."""

    phase: int
    t_ns: int
    reason: str
    sequence: int
    body_rate_radps: float

    @property
    def name(self) -> str:
        return NAMES[self.phase]


class PhaseMachine:
    """Decides the phase from the attitude states and guidance's reports (all times integer ns)."""

    def __init__(self, rate_threshold_radps: float, dwell_s: float) -> None:
        if not (math.isfinite(rate_threshold_radps) and rate_threshold_radps > 0):
            raise ValueError(f'rate_threshold_radps must be > 0, got {rate_threshold_radps!r}')
        if not (math.isfinite(dwell_s) and dwell_s >= 0):
            raise ValueError(f'dwell_s must be >= 0, got {dwell_s!r}')
        self.rate_threshold = float(rate_threshold_radps)
        self.dwell_ns = round(dwell_s * NS_PER_S)
        self.changes: list[PhaseChange] = []
        self._below_since_ns: int | None = None

    @property
    def phase(self) -> int | None:
        return self.changes[-1].phase if self.changes else None

    def _change(self, phase: int, t_ns: int, reason: str, rate: float) -> PhaseChange:
        change = PhaseChange(phase, t_ns, reason, len(self.changes), rate)
        self.changes.append(change)
        return change

    def on_attitude(self, t_ns: int, body_rate_radps: float) -> PhaseChange | None:
        """An attitude state stamped t_ns with |omega| [rad/s]; the phase change it causes, if any.
        A non-finite rate counts as above the threshold (a tumble cannot be ruled out)."""
        rate = float(body_rate_radps)
        if self.phase is None:
            return self._change(DETUMBLE, t_ns, f'released tumbling at |omega| = {rate:.6g} rad/s; '
                                                f'rendezvous once |omega| < {self.rate_threshold:g} rad/s '
                                                f'for {self.dwell_ns / NS_PER_S:g} s', rate)
        if self.phase != DETUMBLE:
            return None
        if not (math.isfinite(rate) and rate < self.rate_threshold):
            self._below_since_ns = None
            return None
        if self._below_since_ns is None:
            self._below_since_ns = t_ns
        if t_ns - self._below_since_ns < self.dwell_ns:
            return None
        since = self._below_since_ns / NS_PER_S
        return self._change(RENDEZVOUS, t_ns, f'detumbled: |omega| < {self.rate_threshold:g} rad/s since '
                                              f't = {since:.3f} s ({self.dwell_ns / NS_PER_S:g} s), now '
                                              f'{rate:.3g} rad/s', rate)

    def on_guidance(self, t_ns: int, kind: str, fallback: bool, message: str,
                    predicted_miss_m: float = math.nan, body_rate_radps: float = math.nan) -> PhaseChange | None:
        """A guidance status (stamp t_ns, kind, fallback, message); the phase change it causes, if any.
        body_rate_radps: |omega| of the attitude state stamped t_ns (NaN if unknown); the status arrives
        at no particular tick, so the caller looks the rate up by stamp for a reproducible record."""
        if self.phase != RENDEZVOUS:
            return None
        if kind == 'design' and fallback:
            return self._change(FAILED, t_ns, f'no rendezvous: {message}', body_rate_radps)
        if kind == 'match':
            return self._change(HOLD, t_ns, f'arrived: velocity-matching impulse decided at t = '
                                            f'{t_ns / NS_PER_S:.3f} s (predicted miss {predicted_miss_m:.1f} m); '
                                            'holding at the target', body_rate_radps)
        return None
