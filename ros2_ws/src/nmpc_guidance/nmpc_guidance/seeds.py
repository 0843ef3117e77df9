"""Seed study of a rendezvous scenario: the same graph over disturbance seeds, median and worst figures.

    python -m nmpc_guidance.seeds [SCENARIO] --seeds N [--first-seed S] [--out DIR] [--in-process]
                                  [--set NODE.PARAM=VALUE ...] [--workers N | --scheduler ADDRESS]

A campaign (gnc_sim.campaign, ``./gnc campaign SCENARIO --seeds S-E``): each seed is one ``./gnc run``
(``python -m gnc_sim.orchestrator run SCENARIO --seed s``, its own folder ``DIR/runs/<s>``; one after
another, or on Dask with --workers / --scheduler; DIR/campaign.json and campaign.md beside); the
seed goes to every node (the plant's disturbance streams, the GA).
Writes ``DIR/seeds.json``: per seed final_distance_m, final_relative_speed_mps, total_delta_v_mps,
delta_v_overhead_mps, t_final_s, the largest solve time; and the median and worst (largest) of
final_distance_m and of delta_v_overhead_mps, with the process model. Exit code 1 if a run failed.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess  # noqa: F401  (the runs' subprocess module; a test stands in for subprocess.run)
import sys
from pathlib import Path

from gnc_sim.campaign import run_campaign
from nmpc_guidance import figures as figures_mod

KEYS = ('final_distance_m', 'final_relative_speed_mps', 'total_delta_v_mps', 'reference_delta_v_mps',
        'delta_v_overhead_mps', 't_final_s', 'process_model')


def study(scenario: str, seeds: list[int], out: Path, in_process: bool = False,
          overrides: list[str] | tuple[str, ...] = (), workers: int | None = None,
          scheduler: str | None = None) -> dict:
    """The seed study as a campaign (gnc_sim.campaign): one after another in this process by default,
    on a Dask LocalCluster of ``workers`` or the cluster at ``scheduler`` when given. A seed whose
    run failed or has no final distance is listed in ``failed_seeds``."""
    out = Path(out)
    serial = workers is None and scheduler is None
    document = run_campaign(scenario, seeds=seeds, sets=list(overrides), out=out, workers=workers,
                            scheduler=scheduler, serial=serial, in_process=in_process, make_plots=False)
    rows, failed = [], []
    for record in document['runs']:
        figures = record['figures']
        if record['status'] != 'ok' or figures.get('final_distance_m') is None:
            failed.append(record['seed'])
            print(f"seed {record['seed']}: run failed: {record['failure_reason'] or 'no final distance'}",
                  file=sys.stderr)
            continue
        row = {'seed': record['seed'], **{k: figures.get(k) for k in KEYS},
               'max_solve_time_s': max(figures_mod.solve_times(out / 'runs' / record['name']) or [0.0]),
               'wall_time_s': record['run_wall_time_s']}
        rows.append(row)
        print(f"seed {row['seed']}: final distance {row['final_distance_m']:.1f} m, relative speed "
              f"{row['final_relative_speed_mps']:.3f} m/s, total dv {row['total_delta_v_mps']:.1f} m/s "
              f"(overhead {row['delta_v_overhead_mps']:.1f}), t_N {row['t_final_s']:.1f} s", file=sys.stderr)
    summary = {'scenario': scenario, 'overrides': list(overrides), 'seeds': seeds, 'in_process': in_process,
               'failed_seeds': failed, 'runs': rows}
    if rows:
        distances = [r['final_distance_m'] for r in rows]
        overheads = [r['delta_v_overhead_mps'] for r in rows]
        summary.update(process_model=rows[0]['process_model'],
                       median_final_distance_m=statistics.median(distances), worst_final_distance_m=max(distances),
                       median_delta_v_overhead_mps=statistics.median(overheads),
                       worst_delta_v_overhead_mps=max(overheads),
                       median_total_delta_v_mps=statistics.median(r['total_delta_v_mps'] for r in rows))
    (out / 'seeds.json').write_text(json.dumps(summary, indent=2))
    return summary


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m nmpc_guidance.seeds', description=__doc__.splitlines()[0])
    parser.add_argument('scenario', nargs='?', default='rendezvous')
    parser.add_argument('--seeds', type=int, default=10, help='number of seeds (default 10)')
    parser.add_argument('--first-seed', type=int, default=1)
    parser.add_argument('--out', type=Path, default=Path('runs') / 'rendezvous-seeds')
    parser.add_argument('--in-process', action='store_true')
    parser.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                        help='a parameter override passed to every run (repeatable; as gnc run --set)')
    where = parser.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, help='run the seeds on a Dask LocalCluster of N processes')
    where.add_argument('--scheduler', help='run the seeds on this running Dask scheduler')
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.first_seed < 0:
        parser.error('--seeds must be >= 1 and --first-seed >= 0')
    summary = study(args.scenario, list(range(args.first_seed, args.first_seed + args.seeds)), args.out,
                    args.in_process, args.set, workers=args.workers, scheduler=args.scheduler)
    if 'median_final_distance_m' in summary:
        print(f"{summary['process_model']}: median final distance {summary['median_final_distance_m']:.1f} m, worst "
              f"{summary['worst_final_distance_m']:.1f} m; median dv overhead "
              f"{summary['median_delta_v_overhead_mps']:.1f} m/s over {len(summary['runs'])} seeds")
    print(f"seeds: {args.out / 'seeds.json'}")
    return 1 if summary['failed_seeds'] else 0


if __name__ == '__main__':
    sys.exit(main())
