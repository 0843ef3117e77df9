"""Figures of the rendezvous scenario (``scenario.figures: nmpc_guidance.figures:compute``).

From the recorded ``/servicer/orbit_state``, ``/target/orbit_state``, ``/servicer/impulse_command``
and ``/guidance/status``, and the guidance parameters (``params/guidance.yaml``, to rebuild the
same reference, a deterministic design):

- ``t_final_s``: t_N, the midpoint of the last (velocity-matching) burn; ``final_distance_m`` and
  ``final_relative_speed_mps``: servicer-target distance and relative speed at the end of that
  burn (the first recorded state at or after t_N + burn/2); ``closest_approach_m`` after t_N - burn/2;
- ``total_delta_v_mps`` (sum of the commanded |dv|), ``reference_delta_v_mps`` (the reference's
  sum |dv_i|), ``delta_v_overhead_mps``; the reference's t_f;
- per horizon (``horizons``): impulse, kind (tracking (29), final (31), midcourse (a re-solve of (31),
  not in the paper), match), burn start, |dv|, cost, predicted miss, solve wall time, generations,
  fallback (the wall-clock solve times are not figures, since they differ from run to run: they
  are on ``/guidance/timing``, recorded apart under ``wall/``; ``solve_times`` reads them);
- ``table2``: per coast flown (Table 2 of the paper): averaged classical a, e, argument of perigee
  (and the paper's omega = -argp) over the recorded states of the coast, its duration T_i and the
  |dv_i| that ends it; ``table2_reference``: the designed reference's orbits the same way; the file
  ``table2.md`` puts flown, reference and the paper's Table 2 side by side;
- ``process_model``; ``completed``: the last impulse was commanded (the run reached t_N);
- ``missing``: what could not be computed and why (``gnc_sim.recorded.guarded``: a bad trajectory, an
  escaping or impacting servicer, a short or empty record gives the figures it can, never an exception).
Plots: ``rendezvous_distance.png`` (distance to the target and to the reference), ``rendezvous_xy.png``
(the paper's Figs. 9-10), ``rendezvous_control.png`` (the commanded acceleration over each burn beside
u_d: Fig. 8), ``rendezvous_delta_v.png`` (commanded minus reference Delta v per impulse, ECI components:
Fig. 11, beside the commanded and reference Delta v).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from gnc_core.guidance import table1
from gnc_core.orbit import elements as el
from gnc_sim.offline_params import flatten
from gnc_sim.orchestrator.rundir import node_parameters
from gnc_sim.recorded import attempt, guarded, missing, orbit_states, pyplot, stamp_s

GUIDANCE_NODE = 'guidance'



def solve_times(run_dir: Path) -> list[float]:
    """Wall-clock seconds of each guidance decision that solved a horizon problem, from the run's
    ``wall/guidance__timing.csv`` (recorded when the scenario records /guidance/timing with wall: true);
    empty if it was not recorded."""
    path = Path(run_dir) / 'wall' / 'guidance__timing.csv'
    if not path.exists():
        return []
    with open(path, newline='') as handle:
        return [float(row['wall_time_s']) for row in csv.DictReader(handle)
                if row['kind'] in ('tracking', 'final', 'midcourse')]


def _boolean(value) -> bool:
    return value if isinstance(value, bool) else str(value) == 'True'


def designer_from_params(run_dir: Path):
    """The guidance node's online designer, built from its params file with the node's own declarations
    and validation (``gnc_sim.offline_params``): designer(servicer_rv, target_rv) -> (reference, summary)."""
    from gnc_sim.offline_params import OfflineParameters
    from nmpc_guidance.node import guidance_config, online_designer
    config, params = guidance_config(OfflineParameters(node_parameters(run_dir, GUIDANCE_NODE)))
    return online_designer(config, params)


def reference_from_params(run_dir: Path):
    """Rebuild the guidance node's reference from its params file (None if it cannot)."""
    from gnc_core.guidance.prediction import ProcessModel
    from gnc_core.orbit.constants import constants_by_name
    from nmpc_guidance import core
    from nmpc_guidance.node import build_reference
    flat = flatten(node_parameters(run_dir, GUIDANCE_NODE))
    constants = constants_by_name(str(flat.get('constants', 'standard')))
    config = core.GuidanceConfig(model=ProcessModel('first_order', constants, float(flat.get('burn_duration_s', 30.0))))
    params = dict(source=flat.get('reference.source', 'paper_example'), file=flat.get('reference.file', ''),
                  transfer_time_s=float(flat.get('reference.transfer_time_s', 9000.0)),
                  n_impulses=int(flat.get('reference.n_impulses', 5)),
                  floor_altitude_m=float(flat.get('reference.floor_altitude_m', 150e3)),
                  min_coast_s=float(flat.get('reference.min_coast_s', 60.0)))
    return build_reference(config, params)


def _compute(run_dir: Path, records: Mapping[str, list], figures: dict) -> None:
    flat = flatten(node_parameters(run_dir, GUIDANCE_NODE))
    figures['process_model'] = str(flat.get('process_model', 'first_order'))
    reference = reference_from_params(run_dir)
    mu = reference.mu
    figures['reference_delta_v_mps'] = reference.total_delta_v
    figures['reference_t_final_s'] = reference.transfer_time
    commands = sorted(records.get('/servicer/impulse_command', []), key=lambda r: stamp_s(r, 'burn_start'))
    statuses = sorted(records.get('/guidance/status', []), key=lambda r: stamp_s(r))
    dvs = [np.array([float(c[f'delta_v_eci_mps.{a}']) for a in 'xyz']) for c in commands]
    figures['total_delta_v_mps'] = float(sum(np.linalg.norm(d) for d in dvs))
    figures['delta_v_overhead_mps'] = figures['total_delta_v_mps'] - reference.total_delta_v
    # Complete when the last (velocity-matching) impulse N was commanded; mid-course re-solves of the
    # last horizon (option) add commands with horizon N-1.
    figures['completed'] = any(int(st['horizon']) == reference.n_impulses for st in statuses)
    horizons = []
    for s in statuses:
        horizons.append(dict(horizon=int(s['horizon']), stamp_s=stamp_s(s), cost=float(s['cost']),
                             predicted_miss_m=float(s['predicted_miss_m']),
                             generations=int(s['generations']),
                             fallback=_boolean(s.get('fallback', False)), message=str(s.get('message', ''))))
    kinds = _kinds([h['horizon'] for h in horizons], reference.n_impulses)
    for h, c, d, kind in zip(horizons, commands, dvs, kinds):
        h['burn_start_s'] = stamp_s(c, 'burn_start')
        h['delta_v_mps'] = float(np.linalg.norm(d))
        h['kind'] = kind
    figures['horizons'] = horizons
    ts, xs = orbit_states(records.get('/servicer/orbit_state', []))
    tt, xt = orbit_states(records.get('/target/orbit_state', []))
    figures['t_final_s'] = None
    if not figures['completed']:
        missing(figures, 'arrival', f'the last impulse ({reference.n_impulses}) was not commanded')
    elif not (ts.size and tt.size):
        missing(figures, 'arrival', 'no servicer or no target state was recorded')
    if figures['completed'] and ts.size and tt.size:
        last = commands[-1]
        burn = float(last['burn_duration_s'])
        t_n = stamp_s(last, 'burn_start') + 0.5 * burn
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
        else:
            missing(figures, 'arrival', 'no recorded state after the last burn',
                    names=('final_distance_m', 'final_relative_speed_mps'))
        near = common >= t_n - 0.5 * burn
        if np.any(near):
            figures['closest_approach_m'] = float(dist[near].min())
        ref_dist = attempt(figures, 'reference deviation', lambda: np.linalg.norm(
            xs[:, :3] - reference.state(ts)[:, :3], axis=1), names=('max_reference_deviation_m',))
        if ref_dist is not None:
            figures['max_reference_deviation_m'] = float(ref_dist[ts <= t_n].max()) if np.any(ts <= t_n) else None
        figures['table2_reference'] = _reference_table(reference)
        table = attempt(figures, 'table2', _table2, ts, xs, commands, dvs, kinds, mu, names=('table2',))
        if table is not None:
            figures['table2'] = table
            (run_dir / 'table2.md').write_text(table2_markdown(figures['table2'], figures['table2_reference']))
            figures['tables'] = ['table2.md']
        plots = [('rendezvous_distance.png', 'rendezvous_xy.png'), ('rendezvous_control.png',),
                 ('rendezvous_delta_v.png',)]
        done = [attempt(figures, f'plot {names[0]}', function) is not None for names, function in zip(plots, (
            lambda: _plot(run_dir, common, dist, ts, ref_dist if ref_dist is not None else np.full(ts.size, np.nan),
                          xs, xt, reference, t_n) or True,
            lambda: _plot_control(run_dir, commands, dvs, reference, float(flat.get('burn_duration_s', 30.0))) or True,
            lambda: _plot_delta_v(run_dir, np.array(dvs), kinds, reference.impulses.delta_v) or True))]
        figures['plots'] = [name for names, ok in zip(plots, done) if ok for name in names]


compute = guarded(_compute)


def _table2(ts, xs, commands, dvs, kinds, mu):
    """Per coast flown (Table 2): averaged classical a [m], e, argument of perigee, T_i [s], |dv_i| [m/s].

    The coast of orbit i runs from the end of burn i-1 to the start of burn i (the first from t = 0,
    the last to the end of the record); T_i is the time between the midpoints of burns i-1 and i
    (the equivalent impulse times; T_1 from t = 0), as the reference's coast durations. a and e are the averages of the osculating values over the
    recorded states of the coast (the paper averages because J2 makes them oscillate); the argument
    of perigee is the circular mean of the classical omega (``argp_deg``) and, for the comparison with
    the paper, ``omega_paper_deg`` = -argp, the paper's omega under its literal convention (errata).
    ``ended_by`` is the kind of the command that ends the coast (tracking, final, midcourse, match).
    """
    edges = [0.0] + [stamp_s(c, 'burn_start') for c in commands]
    ends = [stamp_s(c, 'burn_start') + float(c['burn_duration_s']) for c in commands]
    starts = [0.0] + ends
    impulse_times = [0.0] + [stamp_s(c, 'burn_start') + 0.5 * float(c['burn_duration_s']) for c in commands]
    rows = []
    for i in range(len(edges)):
        end = edges[i + 1] if i + 1 < len(edges) else ts[-1] + 1
        mask = (ts >= starts[i]) & (ts < end)
        if not np.any(mask):
            continue
        coe = el.cartesian_to_classical(xs[mask], mu)
        argp = float(np.degrees(np.angle(np.mean(np.exp(1j * coe[:, 4])))))
        rows.append(dict(orbit=i + 1, a_m=float(coe[:, 0].mean()), e=float(coe[:, 1].mean()), argp_deg=argp,
                         omega_paper_deg=-argp,
                         T_s=float(impulse_times[i + 1] - impulse_times[i]) if i + 1 < len(edges) else None,
                         delta_v_mps=float(np.linalg.norm(dvs[i])) if i < len(dvs) else None,
                         ended_by=kinds[i] if i < len(kinds) else None))
    return rows


CIRCULAR_E = 1e-6   # below this eccentricity the argument of perigee is round-off, reported as None


def _reference_table(reference):
    """The designed reference's orbits 1..N+1 as Table 2 rows (two-body: a, e exact; omega_paper, T_i, |dv_i|)."""
    summary = reference.summary()
    n = reference.n_impulses
    return [dict(orbit=i + 1, a_m=summary['orbit_a_m'][i], e=summary['orbit_e'][i],
                 omega_paper_deg=(float(np.degrees(el.wrap_to_pi(summary['orbit_omega_paper_rad'][i])))
                                  if summary['orbit_e'][i] > CIRCULAR_E else None),   # no perigee on a circle
                 T_s=summary['coast_durations_s'][i] if i < n else None,
                 delta_v_mps=abs(summary['delta_v_mps'][i]) if i < n else None) for i in range(n + 1)]


def _cell(value, fmt):
    return '-' if value is None else format(value, fmt)


def table2_markdown(flown, reference_rows) -> str:
    """Table 2 beside the paper's: flown (averaged), the designed reference, the paper's Table 2."""
    lines = ['| orbit | ended by | a [km] flown / ref / paper | e flown / ref / paper | omega_paper [deg] flown / ref / paper '
             '| T_i [s] flown / ref / paper | \\|dv_i\\| [km/s] flown / ref / paper |',
             '| --- | --- | --- | --- | --- | --- | --- |']
    paired = _pair_with_reference(flown)
    for row, k in zip(flown, paired):
        ref = reference_rows[k] if k < len(reference_rows) else None
        paper = _paper_table2_row(k)
        if row['ended_by'] == 'midcourse':     # T_i and dv_i of the reference belong to the orbit's last part
            ref = ref and {**ref, 'T_s': None, 'delta_v_mps': None}
            paper = paper and paper[:3] + (None, None)

        def trio(flown_value, ref_value, paper_value, fmt):
            return ' / '.join(_cell(v, fmt) for v in (flown_value, ref_value, paper_value))
        km = (lambda v: None if v is None else v / 1e3)
        lines.append(
            f"| {row['orbit']} | {row['ended_by'] or '-'} "
            f"| {trio(km(row['a_m']), km(ref['a_m']) if ref else None, paper[0] if paper else None, '.1f')} "
            f"| {trio(row['e'], ref['e'] if ref else None, paper[1] if paper else None, '.4f')} "
            f"| {trio(row['omega_paper_deg'], ref['omega_paper_deg'] if ref else None, paper[2] if paper else None, '.2f')} "
            f"| {trio(row['T_s'], ref['T_s'] if ref else None, paper[3] if paper else None, '.1f')} "
            f"| {trio(km(row['delta_v_mps']), km(ref['delta_v_mps']) if ref else None, paper[4] if paper else None, '.3f')} |")
    totals = [sum(r['delta_v_mps'] or 0.0 for r in rows) / 1e3 for rows in (flown, reference_rows)]
    lines.append(f"| sum | | | | | | {totals[0]:.3f} / {totals[1]:.3f} / "
                 f"{sum(table1.TABLE2_DV_KMS):.3f} |")
    return '\n'.join(lines) + '\n'


def _paper_table2_row(k):
    """Row k (0-based) of the paper's Table 2: (a [km], e, omega [deg], T_i [s] or None, |dv_i| [km/s] or None)."""
    if k >= len(table1.TABLE2_A_KM):
        return None
    timed = k < len(table1.TABLE2_T_S)
    return (table1.TABLE2_A_KM[k], table1.TABLE2_E[k], table1.TABLE2_OMEGA_DEG[k],
            table1.TABLE2_T_S[k] if timed else None, table1.TABLE2_DV_KMS[k] if timed else None)


def _pair_with_reference(flown):
    """Reference orbit index (0-based) of each flown coast. A mid-course burn splits the reference's last
    orbit into parts: the coast after it belongs to the same reference orbit as the one before it."""
    out, midcourse_before = [], 0
    for index, row in enumerate(flown):
        out.append(index - midcourse_before)
        midcourse_before += row.get('ended_by') == 'midcourse'
    return out


def _plot(run_dir, common, dist, ts, ref_dist, xs, xt, reference, t_n):
    plt = pyplot()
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


def _kinds(horizon_numbers, n_impulses):
    """Kind of each command from its status' horizon number: tracking (29), final (31), midcourse (a
    re-solve of (31), not in the paper), match (the last, velocity-matching impulse)."""
    kinds, seen_final = [], False
    for k in horizon_numbers:
        if k >= n_impulses:
            kinds.append('match')
        elif k == n_impulses - 1:
            kinds.append('midcourse' if seen_final else 'final')
            seen_final = True
        else:
            kinds.append('tracking')
    return kinds


def _reference_partner(kinds):
    """Index of the reference impulse each command stands for (None for a mid-course burn)."""
    out, k = [], 0
    for kind in kinds:
        out.append(None if kind == 'midcourse' else k)
        k += kind != 'midcourse'
    return out


def _plot_control(run_dir, commands, dvs, reference, burn_duration):
    """Fig. 8: the commanded acceleration u(t) = dv / burn over each burn, ECI components, beside u_d."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    starts = [stamp_s(c, 'burn_start') for c in commands]
    ref_starts = reference.impulse_times - 0.5 * burn_duration
    for c, ax in enumerate(axes):
        for series, times, label, style in ((dvs, starts, 'NMPC u (commanded)', '-'),
                                            (reference.impulses.delta_v, ref_starts, 'reference u_d', '--')):
            t = np.repeat(np.array(times, dtype=float), 4) + np.tile([0, 0, burn_duration, burn_duration], len(times))
            u = np.concatenate([[0.0, d[c], d[c], 0.0] for d in series]) / burn_duration
            ax.plot(t, u, style, label=label, lw=1)
        ax.set_ylabel(f'u_{"xyz"[c]} ECI [m/s^2]')
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    axes[-1].set_xlabel('t [s]')
    fig.suptitle('control input (cf. the paper\'s Fig. 8)')
    fig.tight_layout()
    fig.savefig(run_dir / 'rendezvous_control.png', dpi=120)
    plt.close(fig)


def _plot_delta_v(run_dir, flown, kinds, reference):
    """Fig. 11: commanded minus reference Delta v per impulse, ECI components (a mid-course burn's
    reference is zero), beside the commanded Delta v itself."""
    plt = pyplot()
    partner = _reference_partner(kinds)
    matched = np.array([reference[k] if k is not None and k < len(reference) else np.zeros(3) for k in partner])
    fig, axes = plt.subplots(3, 2, figsize=(10, 6), sharex=True)
    index = np.arange(1, len(flown) + 1)
    labels = [f'{i}' if kind != 'midcourse' else f'{i}\n(mc)' for i, kind in zip(index, kinds)]
    for c in range(3):
        ax = axes[c, 0]
        ax.bar(index, flown[:, c] - matched[:, c], 0.6)
        ax.set_ylabel(f'dv_{"xyz"[c]} - u_d [m/s]')
        ax.grid(True, alpha=0.3)
        ax = axes[c, 1]
        ax.bar(index - 0.2, flown[:, c], 0.4, label='NMPC (commanded)')
        ax.bar(index + 0.2, matched[:, c], 0.4, label='reference u_d')
        ax.set_ylabel(f'dv_{"xyz"[c]} ECI [m/s]')
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_title("difference from the reference (cf. the paper's Fig. 11)")
    axes[0, 1].set_title('commanded and reference')
    axes[0, 1].legend()
    for ax in axes[-1]:
        ax.set_xticks(index, labels)
        ax.set_xlabel('impulse')
    fig.tight_layout()
    fig.savefig(run_dir / 'rendezvous_delta_v.png', dpi=120)
    plt.close(fig)
