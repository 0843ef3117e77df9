#!/usr/bin/env python3
"""Print the Table 1 reproduction and the designed reference beside it; plot total Delta v against transfer time.

    python tools/reference_report.py [--out runs/reference/] [--transfer-time 9000] [--impulses 5]
                                     [--sweep 8500:12000:250] [--no-sweep]

Writes into --out: reference.json (the designed reference, SI), sweep.json and delta_v_vs_transfer_time.png.
Table 1 is recomputed with the paper's constants (mu = 398601.2 km^3/s^2); the reference is designed with
the standard constants unless --paper-constants is given. Units printed: km, km/s, deg, s.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from gnc_core.guidance import design, table1
from gnc_core.guidance.reference import EQUATORIAL_RADIUS_M, SmoothReference
from gnc_core.orbit.constants import PAPER, STANDARD

DEG = 180.0 / np.pi


def _fmt(values, digits=1):
    return ' '.join(f'{v:9.{digits}f}' for v in values)


def print_table1(rep):
    print('=== Table 1 reproduction (paper constants, eqs. 14-20; literal convention nu = theta + omega) ===')
    print('near-tangent points theta_i [deg] (roots of (14)):', _fmt(rep['theta'] * DEG, 2))
    print('radius gaps |r_i - r_i+1| there [km]             :', _fmt(rep['radius_gap'] / 1e3, 2))
    shifts = rep['adjustment_in_half_widths']
    print(f'exact tangency after moving a, e, omega of orbits 2-5 by at most {np.abs(shifts).max():.2f} '
          f'rounding half-widths (a: 5 km, e and omega: half the last printed digit)')
    print('T_i printed                [s]:', _fmt(rep['times_printed']), f' t_f = {rep["tf_printed"]:.1f}')
    print('T_i omega-less (nu = theta) [s]:', _fmt(rep['times_omega_less']), f' t_f = {rep["tf_omega_less"]:.1f}')
    rel = (rep['times_omega_less'] - rep['times_printed']) / rep['times_printed'] * 100
    print('   difference to printed   [%]:', _fmt(rel, 2))
    print('T_i correct Kepler timing  [s]:', _fmt(rep['times_correct']), f' t_f = {rep["tf_correct"]:.1f}')
    print('|dv_i| printed          [km/s]:', _fmt(rep['delta_v_printed'] / 1e3, 3))
    print('dv_i (17) at theta_i    [km/s]:', _fmt(rep['delta_v'] / 1e3, 3), '  (signed: < 0 braking)')
    lo, hi = rep['delta_v_shared_range'].T / 1e3
    print('|dv| range by vis-viva over the radii both orbits share [km/s]:',
          ', '.join(f'[{a:.3f}, {b:.3f}]' for a, b in zip(lo, hi)))
    print('perigee radii [km]:', _fmt(rep['perigee'] / 1e3), f' (equatorial radius {EQUATORIAL_RADIUS_M / 1e3:.3f})')
    print(f'orbit 2 perigee is {(EQUATORIAL_RADIUS_M - rep["perigee"][1]) / 1e3:.1f} km below the equatorial radius')
    print(f'miss with correct timing: {rep["miss_at_printed_tf"] / 1e3:.1f} km at t = 6391 s, '
          f'{rep["miss_at_own_final_impulse"] / 1e3:.1f} km at its own last impulse')
    servicer, target = table1.example_states(PAPER)
    flown = SmoothReference.from_impulses(servicer, target, *table1.flown_impulses(PAPER), PAPER, enforce_floor=False)
    print(f'flown with tangential impulses (17) at those times: miss {flown.rendezvous_error()[0] / 1e3:.1f} km at '
          f'its last impulse; refused as a reference: orbit 2 perigee altitude '
          f'{(flown.perigee_radii()[1] - EQUATORIAL_RADIUS_M) / 1e3:.1f} km')
    res = rep['chasing_residual']
    print(f'(16) residual: correct timing {res[True] * DEG:.3f} deg, omega-less timing {res[False] * DEG:.3f} deg')


def print_reference(ref, title):
    orbits = ref.orbits()
    summary = ref.summary()
    print(f'=== {title} ===')
    print('orbit      a [km]       e   omega_paper [deg]  argp [deg]  perigee alt [km]')
    for k in range(ref.n_impulses + 1):
        omega = '-' if orbits['e'][k] < 1e-9 else f'{(orbits["omega_paper"][k] * DEG + 180) % 360 - 180:9.2f}'
        argp = '-' if orbits['e'][k] < 1e-9 else f'{orbits["argp"][k] * DEG:9.2f}'
        alt = (ref.perigee_radii()[k] - EQUATORIAL_RADIUS_M) / 1e3
        print(f'{k + 1:5d} {orbits["a"][k] / 1e3:11.2f} {orbits["e"][k]:8.4f} {omega:>18} {argp:>11} {alt:14.2f}')
    print('T_i [s]     :', _fmt(ref.coast_durations))
    print('theta_i[deg]:', _fmt(ref.impulse_angles() * DEG, 2))
    print('dv_i [km/s] :', _fmt(ref.delta_v_tangential / 1e3, 3))
    print(f't_f = {ref.transfer_time:.1f} s, sum |dv| = {ref.total_delta_v / 1e3:.4f} km/s, '
          f'two-body miss {summary["rendezvous_miss_m"]:.2e} m / {summary["rendezvous_speed_mismatch_mps"]:.2e} m/s')


def print_side_by_side(ref):
    """Table 1 (as printed) and the designed reference, orbit by orbit (omega in the paper's convention)."""
    orbits = ref.orbits()
    print('=== Table 1 (printed)                          | designed reference ===')
    print('orbit  a [km]     e   omega [deg] T_i [s] |dv| [km/s] |  a [km]     e   omega [deg] T_i [s]  dv [km/s]')
    for k in range(max(6, ref.n_impulses + 1)):
        left = ' ' * 52
        if k < 6:
            t_i = f'{table1.TABLE1_T_S[k]:7.1f}' if k < 5 else '      -'
            dv = f'{table1.TABLE1_DV_KMS[k]:10.3f}' if k < 5 else '         -'
            left = (f'{k + 1:5d} {table1.TABLE1_A_KM[k]:7.0f} {table1.TABLE1_E[k]:6.3f} '
                    f'{table1.TABLE1_OMEGA_DEG[k]:11.2f} {t_i} {dv}')
        right = ''
        if k <= ref.n_impulses:
            omega = (orbits['omega_paper'][k] * DEG + 180) % 360 - 180
            omega = '          -' if orbits['e'][k] < 1e-9 else f'{omega:11.2f}'
            t_i = f'{ref.coast_durations[k]:7.1f}' if k < ref.n_impulses else '      -'
            dv = f'{ref.delta_v_tangential[k] / 1e3:10.3f}' if k < ref.n_impulses else '         -'
            right = f'{orbits["a"][k] / 1e3:8.1f} {orbits["e"][k]:6.4f} {omega} {t_i} {dv}'
        print(f'{left} | {right}')
    print(f't_f [s]: Table 1 {table1.TABLE1_TF_S:.0f} (correct Kepler timing: 6593, misses by ~1,357 km) | '
          f'designed {ref.transfer_time:.0f}')
    print(f'sum |dv| [km/s]: Table 1 {sum(table1.TABLE1_DV_KMS):.3f} | designed {ref.total_delta_v / 1e3:.3f}')


def sweep(servicer, target, times, n_impulses, constants, start_guess):
    """Least total Delta v at each transfer time (continuation from the previous design)."""
    rows, previous = [], start_guess
    for t_f in times:
        guesses = [g for g in (previous, design.table1_guess() if n_impulses == 5 else None) if g is not None]
        try:
            ref = design.design_reference(servicer, target, n_impulses=n_impulses, transfer_time=float(t_f),
                                          constants=constants, guesses=guesses, n_seeded=2)
            rows.append(dict(transfer_time_s=float(t_f), total_delta_v_mps=ref.total_delta_v, feasible=True))
            previous = design.guess_from_reference(ref)
            print(f'  t_f = {t_f:7.0f} s: sum |dv| = {ref.total_delta_v / 1e3:.4f} km/s')
        except design.ReferenceDesignError:
            rows.append(dict(transfer_time_s=float(t_f), total_delta_v_mps=None, feasible=False))
            print(f'  t_f = {t_f:7.0f} s: no feasible design found')
    return rows


def plot(rows, chosen, out_path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    feasible = [r for r in rows if r['feasible']]
    infeasible = [r for r in rows if not r['feasible']]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot([r['transfer_time_s'] for r in feasible], [r['total_delta_v_mps'] / 1e3 for r in feasible], 'o-',
            label='designed (tangent, two-body rendezvous, perigee >= 150 km)')
    for r in infeasible:
        ax.axvline(r['transfer_time_s'], color='0.8', lw=1)
    if infeasible:
        ax.plot([], [], color='0.8', label='no feasible design found')
    ax.plot([chosen.transfer_time], [chosen.total_delta_v / 1e3], 's', ms=9, mfc='none', color='C3',
            label=f'chosen reference ({chosen.transfer_time:.0f} s)')
    ax.plot([table1.TABLE1_TF_S], [sum(table1.TABLE1_DV_KMS)], 'x', ms=9, color='k',
            label='Table 1 as printed (not flyable)')
    ax.set_xlabel('transfer time t_f [s]')
    ax.set_ylabel('total |Delta v| [km/s]')
    ax.set_title(f'{chosen.n_impulses}-impulse smooth reference: Delta v vs transfer time')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='runs/reference/', help='output folder (default runs/reference/)')
    parser.add_argument('--transfer-time', type=float, default=9000.0, help='t_f of the reference [s]')
    parser.add_argument('--impulses', type=int, default=5, help='number of impulses N')
    parser.add_argument('--sweep', default='8500:12000:250', help='start:stop:step of the t_f sweep [s]')
    parser.add_argument('--no-sweep', action='store_true', help='skip the sweep and the plot')
    parser.add_argument('--paper-constants', action='store_true', help='design with the paper constants')
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    constants = PAPER if args.paper_constants else STANDARD

    print_table1(table1.reproduction())
    servicer, target = table1.example_states(constants)
    started = time.perf_counter()
    guesses = [design.table1_guess()] if args.impulses == 5 else []
    ref = design.design_reference(servicer, target, n_impulses=args.impulses, transfer_time=args.transfer_time,
                                  constants=constants, guesses=guesses)
    elapsed = time.perf_counter() - started
    print()
    print_reference(ref, f'designed reference ({constants.name} constants, floor 150 km, design {elapsed:.1f} s)')
    print()
    print_side_by_side(ref)
    (out / 'reference.json').write_text(json.dumps(ref.summary(), indent=1))
    if not args.no_sweep:
        start, stop, step = (float(v) for v in args.sweep.split(':'))
        times = np.arange(start, stop + 0.5 * step, step)
        print('\n=== sweep: least total Delta v against transfer time ===')
        # continuation outward from the chosen design in both directions, so each start is close
        upper = sweep(servicer, target, times[times >= args.transfer_time], args.impulses, constants,
                      design.guess_from_reference(ref))
        lower = sweep(servicer, target, times[times < args.transfer_time][::-1], args.impulses, constants,
                      design.guess_from_reference(ref))
        rows = sorted(lower + upper, key=lambda r: r['transfer_time_s'])
        (out / 'sweep.json').write_text(json.dumps(rows, indent=1))
        plot(rows, ref, out / 'delta_v_vs_transfer_time.png')
        print(f'wrote {out / "delta_v_vs_transfer_time.png"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
