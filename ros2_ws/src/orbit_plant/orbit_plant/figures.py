"""Figures of the orbit-coast scenario (``scenario.figures: orbit_plant.figures:compute``).

For every recorded ``/<name>/orbit_state`` topic: the published states are compared with an
independent DOP853 (scipy, rtol 1e-12) Cowell propagation of the first published state to every
published stamp, with the constant set the plant ran with (``params/orbit_plant.yaml``). Valid for
a coast (no burns, no disturbance); with the 'paper' truth model the difference is the paper
plant's modelling error against Cowell. Returns per spacecraft ``max_position_error_m``,
``max_velocity_error_mps``, ``final_position_error_m``, ``states``, ``duration_s``,
``min_altitude_m`` (|r| - the equatorial radius) and ``final_specific_energy_jpkg``, and writes
``orbit_coast_errors.png`` (error vs time) and ``orbit_coast_orbits.png`` (the orbits in ECI x-y).
``burns_flown``: the number of burns on ``/<name>/applied_burn`` when recorded (then the comparison
is not a coast's). What cannot be computed (a spacecraft's comparison, the plots) is null with
``missing`` saying why (``gnc_sim.recorded.guarded``): the figures of an impacting, escaping, short
or empty run are written too.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from gnc_core.orbit.constants import constants_by_name
from gnc_sim.orchestrator.rundir import node_parameters
from gnc_sim.recorded import attempt, guarded, missing

from orbit_plant import core

NS_PER_S = 1_000_000_000
SUFFIX = '/orbit_state'



def states_from_rows(rows) -> tuple[np.ndarray, np.ndarray]:
    """(times [s] (n,), states (n, 6) [m, m/s]) of recorded OrbitState rows, sorted by stamp."""
    stamped = sorted(((int(r['header.stamp.sec']) * NS_PER_S + int(r['header.stamp.nanosec']), r) for r in rows),
                     key=lambda item: item[0])
    keys = [f'position_eci_m.{c}' for c in 'xyz'] + [f'velocity_eci_mps.{c}' for c in 'xyz']
    times = np.array([t for t, _ in stamped], dtype=float) / NS_PER_S
    states = np.array([[float(r[k]) for k in keys] for _, r in stamped])
    return times, states


def _compute(run_dir: Path, records: Mapping[str, list], figures: dict) -> None:
    params = node_parameters(run_dir, 'orbit_plant')
    constants = constants_by_name(str(params.get('constants', 'standard')))
    figures.update({'truth_model': str(params.get('truth_model', 'cowell')),
                    'constants': constants.name, 'reference': 'DOP853 rtol 1e-12 (scipy)'})
    series = {}
    for topic, rows in sorted(records.items()):
        if not topic.endswith(SUFFIX) or not rows:
            continue
        name = topic[1:-len(SUFFIX)]
        result = attempt(figures, name, _compare, name, rows, constants, figures, names=(name,))
        if result is None:
            continue
        figures[name], series[name] = result
        applied = records.get(f'/{name}/applied_burn')
        if applied is not None:
            figures[name]['burns_flown'] = len(applied)
    if not series:
        missing(figures, 'orbit states', 'no /<name>/orbit_state rows were recorded')
        return
    attempt(figures, 'plots', _plot, run_dir, series, figures['truth_model'], names=('plots',))
    if 'plots' not in figures.get('missing', {}):
        figures['plots'] = ['orbit_coast_errors.png', 'orbit_coast_orbits.png']


def _compare(name, rows, constants, figures):
    """Figures of one spacecraft's published states (altitude, energy) and against DOP853 from its
    first state, and the series (times, states, position error) for the plots. Non-finite states are
    left out (named in ``missing``); a DOP853 coast that cannot be propagated (a trajectory into the
    Earth's centre) leaves the comparison null (named in ``missing``)."""
    times, states = states_from_rows(rows)
    finite = np.all(np.isfinite(states), axis=1)
    if not np.all(finite):
        missing(figures, f'{name} states', f'{int((~finite).sum())} of {len(times)} states are not finite (the first '
                f'at t = {times[~finite][0]:.3f} s): left out')
        times, states = times[finite], states[finite]
    if not len(times):
        raise ValueError('no finite state')
    r = np.linalg.norm(states[:, :3], axis=-1)
    with np.errstate(divide='ignore'):
        energy = 0.5 * np.einsum('ij,ij->i', states[:, 3:], states[:, 3:]) - constants.mu / r
    result = {'states': int(len(times)), 'duration_s': float(times[-1] - times[0]),
              'min_altitude_m': float(r.min() - core.EQUATORIAL_RADIUS_M),
              'final_specific_energy_jpkg': float(energy[-1])}
    reference = attempt(figures, f'{name} vs DOP853', core.coast_reference, states[0], times, constants) \
        if len(times) > 1 else states[:1]
    if reference is None:
        result.update(max_position_error_m=None, final_position_error_m=None, max_velocity_error_mps=None)
        return result, (times, states, np.full(len(times), np.nan))
    dr = np.linalg.norm(states[:, :3] - reference[:, :3], axis=-1)
    dv = np.linalg.norm(states[:, 3:] - reference[:, 3:], axis=-1)
    result.update(max_position_error_m=float(dr.max()), final_position_error_m=float(dr[-1]),
                  max_velocity_error_mps=float(dv.max()))
    return result, (times, states, dr)


compute = guarded(_compute)


def _plot(run_dir: Path, series, truth_model: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, (times, _, dr) in series.items():
        ax.plot(times, np.maximum(dr, 1e-9) * 1e3, label=name)
    ax.set_yscale('log')
    ax.set_xlabel('sim time [s]')
    ax.set_ylabel('|r_published - r_DOP853| [mm]')
    ax.set_title(f'orbit plant ({truth_model}) vs independent DOP853 Cowell')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(run_dir / 'orbit_coast_errors.png', dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    for name, (_, states, _) in series.items():
        ax.plot(states[:, 0] / 1e3, states[:, 1] / 1e3, label=name)
        ax.plot(states[0, 0] / 1e3, states[0, 1] / 1e3, 'o', color=ax.lines[-1].get_color())
    ax.add_patch(plt.Circle((0, 0), core.EQUATORIAL_RADIUS_M / 1e3, color='0.85'))
    ax.set_aspect('equal')
    ax.set_xlabel('x ECI [km]')
    ax.set_ylabel('y ECI [km]')
    ax.set_title('published orbits (dots: start)')
    ax.legend()
    fig.tight_layout()
    fig.savefig(run_dir / 'orbit_coast_orbits.png', dpi=110)
    plt.close(fig)
