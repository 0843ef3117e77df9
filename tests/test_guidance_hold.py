"""The hold correction (gnc_core.guidance.hold) against an independent truth: DOP853 through the finite burn."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gnc_core.guidance.hold import hold_correction
from gnc_core.guidance.prediction import ProcessModel
from gnc_core.guidance.table1 import example_states
from gnc_core.orbit import cowell, gauss
from gnc_core.orbit.constants import STANDARD

BURN_S = 30.0
PERIOD_S = 300.0


def _fly(rv0, delta_v, burn, period):
    """DOP853 (rtol 1e-12) of point mass + J2 through a constant ECI acceleration delta_v / burn over
    [0, burn], then a coast to ``period``: the state at ``period`` (6,)."""
    def rhs(_t, y, acc):
        return np.concatenate([y[3:], cowell.j2_acceleration(y[:3], STANDARD) + acc])
    options = dict(method='DOP853', rtol=1e-12, atol=1e-6)
    mid = solve_ivp(rhs, (0.0, burn), rv0, args=(np.asarray(delta_v) / burn,), **options).y[:, -1]
    return solve_ivp(rhs, (burn, period), mid, args=(np.zeros(3),), **options).y[:, -1]


def _near_target(offset_rtn_m, velocity_rtn_mps):
    _, target = example_states(STANDARD)
    servicer = target.copy()
    servicer[:3] += gauss.rtn_to_eci(np.asarray(offset_rtn_m, dtype=float), target)
    servicer[3:] += gauss.rtn_to_eci(np.asarray(velocity_rtn_mps, dtype=float), target)
    return servicer, target


@pytest.mark.parametrize('model_name, tolerance_m', [('first_order', 0.05), ('cowell', 0.05), ('paper', 3.0)])
def test_a_hold_hop_ends_at_the_target_in_the_truth(model_name, tolerance_m):
    """80 m behind and drifting at ~0.1 m/s: one hop of 300 s brings the servicer back to the target.
    The model's own prediction meets the aim point to round-off; flown in the truth, the miss is the
    model's differential error over 300 s at ~100 m separation: millimetres for the full first-order
    map and Cowell (5 cm allows a factor 10), about 1 m for the paper's model (no short-periodic terms)."""
    servicer, target = _near_target([20.0, -80.0, 10.0], [0.05, 0.1, -0.02])
    model = ProcessModel(model_name, STANDARD, BURN_S, 30.0)
    correction = hold_correction(model, servicer, target, PERIOD_S)
    assert correction.predicted_miss < 1e-3
    assert correction.drift_miss > 30.0          # without the burn it drifts far from the aim point
    flown = _fly(servicer, correction.delta_v, BURN_S, PERIOD_S)
    target_end = _fly(target, np.zeros(3), BURN_S, PERIOD_S)
    assert np.linalg.norm(flown[:3] - target_end[:3]) < tolerance_m
    # A tens-of-metres hop costs centimetres per second
    assert 0.01 < np.linalg.norm(correction.delta_v) < 1.0


def test_the_aim_point_offset_is_in_the_targets_rtn_frame():
    servicer, target = _near_target([0.0, -30.0, 0.0], [0.0, 0.0, 0.0])
    model = ProcessModel('first_order', STANDARD, BURN_S, 30.0)
    offset = np.array([0.0, -50.0, 0.0])        # 50 m behind the target
    correction = hold_correction(model, servicer, target, PERIOD_S, offset_rtn=offset)
    flown = _fly(servicer, correction.delta_v, BURN_S, PERIOD_S)
    target_end = _fly(target, np.zeros(3), BURN_S, PERIOD_S)
    relative_rtn = gauss.eci_to_rtn(flown[:3] - target_end[:3], target_end)
    assert np.allclose(relative_rtn, offset, atol=0.05)


def test_the_burn_is_limited_and_bad_periods_are_refused():
    servicer, target = _near_target([0.0, -2000.0, 0.0], [0.0, 0.0, 0.0])
    model = ProcessModel('first_order', STANDARD, BURN_S, 30.0)
    limited = hold_correction(model, servicer, target, PERIOD_S, dv_max=0.5)
    assert np.linalg.norm(limited.delta_v) == pytest.approx(0.5)
    assert limited.predicted_miss > 1.0           # a limited burn does not reach the aim point
    for bad in (BURN_S, 0.0, float('nan')):
        with pytest.raises(ValueError, match='period must be longer than the burn'):
            hold_correction(model, servicer, target, bad)
    with pytest.raises(ValueError):
        hold_correction(model, servicer[:5], target, PERIOD_S)
