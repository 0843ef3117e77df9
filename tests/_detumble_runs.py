"""The batch detumbling simulation as the core tests run it: the validated integrator settings and
the mark of the minutes-long paper-case runs."""

from __future__ import annotations

import os

import pytest

from gnc_core.detumble import simulate as sim

LONG = pytest.mark.skipif(bool(os.environ.get('GNC_QUICK')),
                          reason='minutes long: unset GNC_QUICK to run')
STEP_ANGLE = 0.1  # rad per step (simulate's default): halving it and MAX_STEP moves case B's
MAX_STEP = 5.0  # s                                   t_95, t_F by < 1e-4 orbit (test_detumble_simulate)


def run(case, **overrides):
    """simulate() of a paper case (gnc_core.detumble.paper_cases) at the validated step."""
    kwargs = dict(case, step_angle=STEP_ANGLE, max_step=MAX_STEP)
    kwargs.update(overrides)
    return sim.simulate(**kwargs)
