"""Whole-rendezvous benchmark (issue 3, Speed): ``scenarios/rendezvous.yaml`` through the node graph.

    python bench/rendezvous.py [--scenario rendezvous] [--repeats 3] [--modes processes,in-process] [--seed S]

Each repetition is one ``python -m gnc_sim.orchestrator run SCENARIO --out DIR --no-progress``
(``processes``: every node its own process, as ``./gnc run``; ``in-process``: ``--in-process``,
every node in one process), in a temporary folder removed afterwards. From its results.json:
the run's wall time (start-up and shutdown included), ticks per second while ticking, the
real-time factor (sim time / wall time), the sum of the GA solve times the guidance node
reported (``wall/guidance__timing.csv``, horizons 1..N-1) and the final distance (a check that the
run did the rendezvous). Prints every repetition and the medians; ``uptime`` before and after
says how loaded the machine was.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from pathlib import Path

from nmpc_guidance import figures as figures_mod

sys.path.insert(0, str(Path(__file__).resolve().parent))
from orchestrated import run_scenario  # noqa: E402  (bench/orchestrated.py, next to this file)

MODES = ('processes', 'in-process')
RUN_TIMEOUT_S = 1800.0


def load() -> str:
    return ' '.join(f'{x:.2f}' for x in os.getloadavg())


def once(scenario: str, mode: str, seed: int | None = None) -> dict:
    """One run of the scenario; its figures (raises RuntimeError if the run failed)."""
    args = ['--no-progress'] + (['--in-process'] if mode == 'in-process' else []) + \
        ([] if seed is None else ['--seed', str(seed)])
    results, _, solve = run_scenario(scenario, args, figures_mod.solve_times, f'{scenario} ({mode})', RUN_TIMEOUT_S,
                                     prefix='bench-rendezvous-')
    figures = results['figures']
    wall, sim = results['wall_time_s'], results['sim_time_s'] - results['start_s']
    return dict(wall_s=wall, ticking_s=results['phases_s']['ticking'], ticks_per_s=results['ticks_per_s'],
                real_time_factor=sim / wall, solve_sum_s=float(sum(solve)), solve_max_s=max(solve, default=0.0),
                final_distance_m=figures.get('final_distance_m'), process_model=figures.get('process_model'))


def run(scenario: str = 'rendezvous', repeats: int = 3, modes=MODES, seed: int | None = None) -> dict:
    print(f'load average before: {load()}', flush=True)
    medians = {}
    for mode in modes:
        rows = []
        for index in range(repeats):
            row = once(scenario, mode, seed)
            rows.append(row)
            print(f'  {mode} run {index + 1}: {row["wall_s"]:.1f} s wall ({row["ticking_s"]:.1f} s ticking), '
                  f'{row["ticks_per_s"]:.0f} ticks/s, real-time factor {row["real_time_factor"]:.0f}, '
                  f'GA solves {row["solve_sum_s"]:.2f} s (largest {row["solve_max_s"]:.2f} s), '
                  f'final distance {row["final_distance_m"]:.1f} m ({row["process_model"]})', flush=True)
        med = {key: statistics.median(r[key] for r in rows)
               for key in ('wall_s', 'ticks_per_s', 'real_time_factor', 'solve_sum_s', 'solve_max_s')}
        medians[mode] = med
        print(f'{scenario} {mode}: median of {repeats}: {med["wall_s"]:.1f} s wall, {med["ticks_per_s"]:.0f} ticks/s, '
              f'real-time factor {med["real_time_factor"]:.0f}, GA solves {med["solve_sum_s"]:.2f} s '
              f'(largest {med["solve_max_s"]:.2f} s)', flush=True)
    print(f'load average after: {load()}', flush=True)
    return medians


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenario', default='rendezvous')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--modes', default=','.join(MODES), help=f'comma-separated, of {MODES}')
    parser.add_argument('--seed', type=int, help="override the scenario's seed")
    args = parser.parse_args(argv)
    modes = tuple(m for m in args.modes.split(',') if m)
    if args.repeats < 1 or not modes or any(m not in MODES for m in modes):
        parser.error(f'--repeats must be >= 1 and --modes of {MODES}')
    run(args.scenario, args.repeats, modes, args.seed)
    return 0


if __name__ == '__main__':
    sys.exit(main())
