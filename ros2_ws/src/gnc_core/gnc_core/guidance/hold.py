"""Holding near the target after arrival (phase 3 of the mission; not in the NMPC paper) (SI, ECI).

After the velocity-matching impulse the servicer drifts away from the target: the residual
relative velocity, the differential J2 and the random disturbance take it from tens of metres at
arrival to over a hundred metres within 20 minutes. The hold is a sequence of targeting hops:
at each hold decision (every ``period`` seconds) one finite burn of ``burn_duration`` is chosen so
that, coasting afterwards, the servicer's position one period later is the aim point (the target's
position plus a fixed offset in the target's RTN frame). The next decision then re-aims from the
feedback, so the errors of one hop (disturbance, model) are flown out by the next.

The burn is found by Newton's method on the predicted position at the end of the hop, with the
Jacobian by central differences of the process model (one batch of 7 predictions per iteration);
the relative geometry is tens of metres, so the map from Delta v to position is linear to
millimetres and two iterations converge to round-off.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..orbit import gauss
from ..orbit._checks import as_vectors
from .prediction import ProcessModel

FD_STEP_MPS = 1e-3       # central-difference step on each Delta v component [m/s]
NEWTON_ITERATIONS = 3


@dataclasses.dataclass(frozen=True)
class HoldCorrection:
    """One hold burn: delta_v (3,) [m/s, ECI] over [t0, t0 + burn_duration]; predicted_miss [m]: distance
    from the aim point at the end of the hop with it; drift_miss [m]: the same without it."""

    delta_v: np.ndarray
    predicted_miss: float
    drift_miss: float


def hold_correction(model: ProcessModel, servicer_rv, target_rv, period: float,
                    offset_rtn=(0.0, 0.0, 0.0), dv_max: float | None = None) -> HoldCorrection:
    """The burn starting now that puts the servicer at the aim point ``period`` seconds from now.

    servicer_rv, target_rv: osculating ECI states (6,) at the burn start [m, m/s]; period [s] (longer
    than the model's burn); offset_rtn (3,) [m]: aim point relative to the target in its RTN frame at
    the end of the hop; dv_max [m/s]: the burn's |Delta v| is scaled down to it if larger (None: no limit).
    """
    servicer_rv = as_vectors(servicer_rv, 'servicer_rv', 6)
    target_rv = as_vectors(target_rv, 'target_rv', 6)
    period = float(period)
    if not (np.isfinite(period) and period > model.burn_duration):
        raise ValueError(f'period must be longer than the burn ({model.burn_duration} s), got {period!r}')
    target_end = model.coast(target_rv, np.array([period]))[0]
    aim = target_end[:3] + gauss.rtn_to_eci(np.asarray(offset_rtn, dtype=float), target_end)
    steps = np.concatenate([np.zeros((1, 3)), FD_STEP_MPS * np.eye(3), -FD_STEP_MPS * np.eye(3)])
    dv = np.zeros(3)
    drift = None
    for _ in range(NEWTON_ITERATIONS):
        _, states, valid = model.predict(servicer_rv, dv + steps, period, [1.0])
        if not np.all(valid):
            raise ValueError('a hold candidate left the servicer on an unbound or too eccentric orbit')
        ends = states[:, 0, :3]
        residual = ends[0] - aim
        if drift is None:
            drift = float(np.linalg.norm(residual))
        jacobian = (ends[1:4] - ends[4:7]).T / (2 * FD_STEP_MPS)
        dv = dv - np.linalg.solve(jacobian, residual)
    norm = float(np.linalg.norm(dv))
    if dv_max is not None and norm > dv_max:
        dv = dv * (dv_max / norm)
    _, states, _ = model.predict(servicer_rv, dv[None, :], period, [1.0])
    miss = float(np.linalg.norm(states[0, 0, :3] - aim))
    return HoldCorrection(delta_v=dv, predicted_miss=miss, drift_miss=drift)
