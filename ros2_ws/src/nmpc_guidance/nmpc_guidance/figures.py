"""Figures of the rendezvous scenario (``scenario.figures: nmpc_guidance.figures:compute``).

From the recorded ``/servicer/orbit_state``, ``/target/orbit_state``, ``/servicer/impulse_command``
and ``/guidance/status``, and the guidance parameters (``params/guidance.yaml``, to rebuild the
same reference, a deterministic design):

- ``t_final_s``: t_N, the midpoint of the last (velocity-matching) burn; ``final_distance_m`` and
  ``final_relative_speed_mps``: servicer-target distance and relative speed at the end of that
  burn (the first recorded state at or after t_N + burn/2); ``closest_approach_m`` after t_N - burn/2;
- ``total_delta_v_mps`` (sum of the commanded |dv|), ``reference_delta_v_mps`` (the reference's
  sum |dv_i|), ``delta_v_overhead_mps``; the reference's t_f;
- per horizon (``horizons``): impulse, burn start, |dv|, cost, predicted miss, solve wall time,
  generations, fallback; ``solve_time_s`` (list, one per solved horizon 1..N-1);
- ``table2``: per orbit flown (Table 2 of the paper): averaged classical a, e, argument of perigee
  over the recorded states of the coast, its duration T_i and the |dv_i| that ends it;
- ``process_model``; ``completed``: the last impulse was commanded (the run reached t_N).
Plots: ``rendezvous_distance.png`` (distance to the target and to the reference), ``rendezvous_xy.png``
(the paper's Figs. 9-10), ``rendezvous_delta_v.png`` (commanded and reference Delta v per impulse, ECI
components: Figs. 8 and 11).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from gnc_sim.orchestrator.rundir import node_parameters

NS_PER_S = 1_000_000_000
GUIDANCE_NODE = 'guidance'



def _flat(params: dict, prefix: str = '') -> dict:
    out = {}
    for key, value in params.items():
        if isinstance(value, dict):
            out.update(_flat(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


def _stamp(row, field='header.stamp') -> float:
    return int(row[f'{field}.sec']) + int(row[f'{field}.nanosec']) / NS_PER_S


def _states(rows):
    keys = [f'position_eci_m.{c}' for c in 'xyz'] + [f'velocity_eci_mps.{c}' for c in 'xyz']
    pairs = sorted((_stamp(r), [float(r[k]) for k in keys]) for r in rows)
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


def _boolean(value) -> bool:
    return value if isinstance(value, bool) else str(value) == 'True'


def reference_from_params(run_dir: Path):
    """Rebuild the guidance node's reference from its params file (None if it cannot)."""
    from gnc_core.guidance.prediction import ProcessModel
    from gnc_core.orbit.constants import constants_by_name
    from nmpc_guidance import core
    from nmpc_guidance.node import build_reference
    flat = _flat(node_parameters(run_dir, GUIDANCE_NODE))
    constants = constants_by_name(str(flat.get('constants', 'standard')))
    config = core.GuidanceConfig(model=ProcessModel('first_order', constants, float(flat.get('burn_duration_s', 30.0))))
    params = dict(source=flat.get('reference.source', 'paper_example'), file=flat.get('reference.file', ''),
                  transfer_time_s=float(flat.get('reference.transfer_time_s', 9000.0)),
                  n_impulses=int(flat.get('reference.n_impulses', 5)),
                  floor_altitude_m=float(flat.get('reference.floor_altitude_m', 150e3)),
                  min_coast_s=float(flat.get('reference.min_coast_s', 60.0)))
    return build_reference(config, params)


def compute(run_dir, records: Mapping[str, list]) -> dict[str, Any]:
    from gnc_core.orbit import elements as el
    run_dir = Path(run_dir)
    flat = _flat(node_parameters(run_dir, GUIDANCE_NODE))
    figures: dict[str, Any] = {'process_model': str(flat.get('process_model', 'first_order'))}
    reference = reference_from_params(run_dir)
    mu = reference.mu
    figures['reference_delta_v_mps'] = reference.total_delta_v
    figures['reference_t_final_s'] = reference.transfer_time
    commands = sorted(records.get('/servicer/impulse_command', []), key=lambda r: _stamp(r, 'burn_start'))
    statuses = sorted(records.get('/guidance/status', []), key=lambda r: _stamp(r))
    dvs = [np.array([float(c[f'delta_v_eci_mps.{a}']) for a in 'xyz']) for c in commands]
    figures['total_delta_v_mps'] = float(sum(np.linalg.norm(d) for d in dvs))
    figures['delta_v_overhead_mps'] = figures['total_delta_v_mps'] - reference.total_delta_v
    # Complete when the last (velocity-matching) impulse N was commanded; mid-course re-solves of the
    # last horizon (option) add commands with horizon N-1.
    figures['completed'] = any(int(st['horizon']) == reference.n_impulses for st in statuses)
    horizons = []
    for s in statuses:
        horizons.append(dict(horizon=int(s['horizon']), stamp_s=_stamp(s), cost=float(s['cost']),
                             predicted_miss_m=float(s['predicted_miss_m']),
                             solve_wall_time_s=float(s['solve_wall_time_s']), generations=int(s['generations']),
                             fallback=_boolean(s.get('fallback', False)), message=str(s.get('message', ''))))
    for h, c, d in zip(horizons, commands, dvs):
        h['burn_start_s'] = _stamp(c, 'burn_start')
        h['delta_v_mps'] = float(np.linalg.norm(d))
    figures['horizons'] = horizons
    figures['solve_time_s'] = [h['solve_wall_time_s'] for h in horizons if h['horizon'] < reference.n_impulses]
    ts, xs = _states(records.get('/servicer/orbit_state', []))
    tt, xt = _states(records.get('/target/orbit_state', []))
    figures['t_final_s'] = None
    if figures['completed'] and ts.size and tt.size:
        last = commands[-1]
        burn = float(last['burn_duration_s'])
        t_n = _stamp(last, 'burn_start') + 0.5 * burn
        figures['t_final_s'] = t_n
        common = np.intersect1d(np.round(ts, 6), np.round(tt, 6))
        s_idx = np.searchsorted(np.round(ts, 6), common)
        t_idx = np.searchsorted(np.round(tt, 6), common)
        rel = xs[s_idx] - xt[t_idx]
        dist = np.linalg.norm(rel[:, :3], axis=1)
        speed = np.linalg.norm(rel[:, 3:], axis=1)
        after = np.nonzero(common >= t_n + 0.5 * burn - 1e-6)[0]
        if after.size:
            figures['final_distance_m'] = float(dist[after[0]])
            figures['final_relative_speed_mps'] = float(speed[after[0]])
            figures['final_state_time_s'] = float(common[after[0]])
        near = common >= t_n - 0.5 * burn
        if np.any(near):
            figures['closest_approach_m'] = float(dist[near].min())
        ref_dist = np.linalg.norm(xs[:, :3] - reference.state(ts)[:, :3], axis=1)
        figures['max_reference_deviation_m'] = float(ref_dist[ts <= t_n].max()) if np.any(ts <= t_n) else None
        figures['table2'] = _table2(ts, xs, commands, dvs, mu, el)
        _plot(run_dir, common, dist, ts, ref_dist, xs, xt, reference, t_n)
        _plot_delta_v(run_dir, np.array(dvs), reference.impulses.delta_v)
        figures['plots'] = ['rendezvous_distance.png', 'rendezvous_xy.png', 'rendezvous_delta_v.png']
    return figures


def _table2(ts, xs, commands, dvs, mu, el):
    """Per orbit flown: mean a [m], e, argument of perigee [deg] over its coast, T_i [s], |dv_i| [m/s]."""
    edges = [0.0] + [_stamp(c, 'burn_start') for c in commands]
    ends = [_stamp(c, 'burn_start') + float(c['burn_duration_s']) for c in commands]
    starts = [0.0] + ends
    rows = []
    for i in range(len(edges)):
        end = edges[i + 1] if i + 1 < len(edges) else ts[-1] + 1
        mask = (ts >= starts[i]) & (ts < end)
        if not np.any(mask):
            continue
        coe = el.cartesian_to_classical(xs[mask], mu)
        rows.append(dict(orbit=i + 1, a_m=float(coe[:, 0].mean()), e=float(coe[:, 1].mean()),
                         argp_deg=float(np.degrees(np.angle(np.mean(np.exp(1j * (coe[:, 3] + coe[:, 4])))))),
                         T_s=float(edges[i + 1] - edges[i]) if i + 1 < len(edges) else None,
                         delta_v_mps=float(np.linalg.norm(dvs[i])) if i < len(dvs) else None))
    return rows


def _plot(run_dir, common, dist, ts, ref_dist, xs, xt, reference, t_n):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(common, np.maximum(dist, 1e-3) / 1e3, label='servicer - target')
    ax.semilogy(ts, np.maximum(ref_dist, 1e-3) / 1e3, label='servicer - reference X_d')
    ax.axvline(t_n, color='k', lw=0.5, ls='--')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('distance [km]')
    ax.legend()
    ax.grid(True, which='both', alpha=0.3)
    fig.tight_layout()
    fig.savefig(run_dir / 'rendezvous_distance.png', dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(xs[:, 0] / 1e3, xs[:, 1] / 1e3, label='servicer (flown)')
    ax.plot(xt[:, 0] / 1e3, xt[:, 1] / 1e3, label='target', alpha=0.6)
    xd = reference.state(ts)
    ax.plot(xd[:, 0] / 1e3, xd[:, 1] / 1e3, '--', label='reference X_d', alpha=0.8)
    ax.set_aspect('equal')
    ax.set_xlabel('x ECI [km]')
    ax.set_ylabel('y ECI [km]')
    ax.legend()
    fig.tight_layout()
    fig.savefig(run_dir / 'rendezvous_xy.png', dpi=120)
    plt.close(fig)


def _plot_delta_v(run_dir, flown, reference):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    index = np.arange(1, len(flown) + 1)
    for c, ax in enumerate(axes):
        ax.bar(index - 0.2, flown[:, c], 0.4, label='NMPC (commanded)')
        ax.bar(index[:len(reference)] + 0.2, reference[:len(index), c], 0.4, label='reference u_d')
        ax.set_ylabel(f'dv_{"xyz"[c]} ECI [m/s]')
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    axes[-1].set_xlabel('impulse')
    fig.tight_layout()
    fig.savefig(run_dir / 'rendezvous_delta_v.png', dpi=120)
    plt.close(fig)
