"""Figures of the demo scenario for results.json (``figures: gnc_sim.demo.figures:compute``).

``compute(run_dir, records)`` takes the recorded rows (``{topic: [flattened row dict]}``, values as
recorded or as CSV strings) and the run's ``params/<node>.yaml`` files and returns:

- ``initial_rate_radps``, ``final_rate_radps``, ``final_time_s``, ``states``: from the plant's
  recorded states;
- ``closed_form_final_rate_radps``: omega_0 (1 - a h)^N, the ZOH closed form without
  disturbance and saturation (``gnc_sim.demo.dynamics``), and ``final_rate_error_radps``, the
  recorded minus that (disturbance and saturation make them differ);
- ``decay_time_constant_s`` (1/a), ``continuous_final_rate_radps`` (omega_0 exp(-a t));
- ``commands``, ``saturated_commands``, ``max_abs_dipole_am2``: from the recorded commands.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

from gnc_sim.demo import dynamics
from gnc_sim.orchestrator.rundir import node_parameters
from gnc_sim.recorded import guarded, missing

STATE_TOPIC = '/demo/attitude_state'
COMMAND_TOPIC = '/demo/dipole_command'
NS_PER_S = 1_000_000_000



def _as_bool(value: Any) -> bool:
    return value if isinstance(value, bool) else str(value).strip().lower() == 'true'


def _stamp_s(row: Mapping[str, Any]) -> float:
    return (int(row['header.stamp.sec']) * NS_PER_S + int(row['header.stamp.nanosec'])) / NS_PER_S


def plant_and_controller(run_dir: Path) -> tuple[dynamics.PlantParams, dynamics.ControllerParams]:
    """The demo nodes' parameters as run (defaults where a file or key is missing)."""
    p, c = node_parameters(run_dir, 'plant'), node_parameters(run_dir, 'controller')
    dp, dc = dynamics.PlantParams(), dynamics.ControllerParams()
    plant = dynamics.PlantParams(
        inertia_kgm2=float(p.get('inertia_kgm2', dp.inertia_kgm2)),
        initial_rate_radps=float(p.get('initial_rate_radps', dp.initial_rate_radps)),
        field_body_t=tuple(float(v) for v in p.get('field_body_t', dp.field_body_t)),
        disturbance_torque_std_nm=float(p.get('disturbance_torque_std_nm',
                                              dp.disturbance_torque_std_nm)),
        seed=int(p.get('seed', dp.seed)))
    ctrl = dynamics.ControllerParams(
        gain=float(c.get('gain', dc.gain)),
        dipole_limit_am2=float(c.get('dipole_limit_am2', dc.dipole_limit_am2)))
    return plant, ctrl


def _compute(run_dir: Path, records: Mapping[str, list[Mapping[str, Any]]], figures: dict) -> None:
    """The demo's figures (see the module docstring); {} parts are left out when not recorded, and
    named in ``missing`` (never an exception: ``gnc_sim.recorded.guarded``)."""
    states = sorted(records.get(STATE_TOPIC) or [], key=_stamp_s)
    commands = records.get(COMMAND_TOPIC) or []
    figures.update({'states': len(states), 'commands': len(commands)})
    if not states:
        missing(figures, 'decay', f'no {STATE_TOPIC} recorded')
    if not commands:
        missing(figures, 'commands', f'no {COMMAND_TOPIC} recorded')
    plant, ctrl = plant_and_controller(Path(run_dir))
    a = dynamics.decay_rate_per_s(plant, ctrl)
    figures['decay_time_constant_s'] = 1.0 / a if a > 0 else math.inf
    if states:
        rates = [float(r['angular_velocity_body_radps.z']) for r in states]
        t0, t_end = _stamp_s(states[0]), _stamp_s(states[-1])
        steps = len(states) - 1
        step_s = (t_end - t0) / steps if steps else 0.0
        closed = dynamics.closed_form_rate(plant, ctrl, step_s, steps)
        figures.update({
            'initial_rate_radps': rates[0],
            'final_rate_radps': rates[-1],
            'final_time_s': t_end,
            'closed_form_final_rate_radps': closed,
            'final_rate_error_radps': rates[-1] - closed,
            'continuous_final_rate_radps': dynamics.continuous_rate(plant, ctrl, t_end - t0),
        })
    if commands:
        figures['saturated_commands'] = sum(
            any(_as_bool(c.get(f'saturated.{i}', False)) for i in range(3)) for c in commands)
        figures['max_abs_dipole_am2'] = max(
            abs(float(c[f'dipole_body_am2.{axis}'])) for c in commands for axis in 'xyz')


compute = guarded(_compute)
