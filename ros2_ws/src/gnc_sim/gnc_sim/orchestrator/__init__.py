"""The launch-free orchestrator: runs a scenario file through the node graph.

From a script::

    from gnc_sim.orchestrator import run_scenario
    result = run_scenario('demo', out='/tmp/demo-run', seed=3)
    assert result.ok, result.results['failure']

See docs/scenarios.md (scenario files) and docs/results.md (the output folder and results.json).
Importing this package does not import rclpy; a run does.
"""

from .scenario import Scenario, ScenarioError, load_scenario


def run_scenario(*args, **kwargs):
    """Run a scenario; see :func:`gnc_sim.orchestrator.run.run_scenario`."""
    from .run import run_scenario as _run_scenario
    return _run_scenario(*args, **kwargs)


__all__ = ['Scenario', 'ScenarioError', 'load_scenario', 'run_scenario']
