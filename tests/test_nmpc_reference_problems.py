"""``GuidancePlan.reference_problems`` (the benchmark's ROS-free horizon problems) and the reference's
cached Kepler segments behind ``SmoothReference.state``.

Truths: what ``GuidancePlan.decide`` itself solves when handed the reference's own states at each
planned burn start (the same impulse, bit for bit: same problem, same GA stream), and
``twobody.kepler_propagate`` from each segment's start state (the same numbers, bit for bit).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from gnc_core.guidance import ga
from gnc_core.guidance.prediction import ProcessModel
from gnc_core.guidance.reference import SmoothReference, design_reference
from gnc_core.guidance.table1 import example_states
from gnc_core.guidance.twobody import kepler_propagate

from nmpc_guidance import core

SMALL_GA = ga.GASettings(population=6, generations=4)


@pytest.fixture(scope='module')
def reference():
    servicer, target = example_states()
    return design_reference(servicer, target)              # 5 impulses, t_f = 9000 s (~3 s)


def test_reference_problems_are_the_problems_decide_solves_on_the_reference(reference):
    config = core.GuidanceConfig(model=ProcessModel('paper'), horizon_ga=SMALL_GA, final_ga=SMALL_GA, seed=3,
                                 midcourse_fractions=(0.5,))
    problems = core.GuidancePlan(reference, config).reference_problems()
    assert [(k, kind) for k, kind, *_ in problems] == [(1, 'tracking'), (2, 'tracking'), (3, 'tracking'),
                                                       (4, 'final'), (4, 'midcourse')]
    plan = core.GuidancePlan(reference, config)
    for k, kind, problem, settings, stream in problems:
        t0 = plan.next_decision_time()
        assert plan.next_step[:2] == (k, kind) and problem.t0 == pytest.approx(t0, abs=1e-9)
        decision = plan.decide(t0, reference.state(t0), reference.target_state(t0))
        solution = problem.solve(settings, rng=ga.make_rng(config.seed, stream))
        assert np.array_equal(solution.dv, decision.delta_v), (k, kind)
        if kind == 'final':       # the mid-course re-solve is planned on the reference's t_N: keep it
            plan.impulse_times[-1] = reference.impulse_times[-1]


def test_reference_state_equals_kepler_propagation_from_each_segment(reference):
    # Any shape of t, scalars included (a scalar index must not hand out a view of the cached elements).
    starts = np.concatenate([[0.0], reference.impulse_times])
    segments = reference.orbit_states()
    t = np.concatenate([np.linspace(0.0, 12000.0, 997), reference.impulse_times])
    index = np.searchsorted(starts, t, side='right') - 1
    expected = kepler_propagate(segments[index], t - starts[index], reference.mu)
    assert np.array_equal(reference.state(t), expected)
    assert np.array_equal(reference.state(t.reshape(2, -1)), expected.reshape(2, -1, 6))
    i = np.searchsorted(starts, 4321.0, side='right') - 1
    scalar = kepler_propagate(segments[i], 4321.0 - starts[i], reference.mu)
    for _ in range(2):
        assert np.array_equal(reference.state(4321.0), scalar)
    assert np.array_equal(reference.state(t), expected)
    rebuilt = SmoothReference.from_summary(json.loads(json.dumps(reference.summary())))
    assert np.allclose(rebuilt.state(t), expected, rtol=0, atol=1e-6)
