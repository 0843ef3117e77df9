"""Campaign benchmark (issue 11): what the Dask engine buys and costs.

    python bench/campaign.py [--runs 8] [--end-s 10] [--mc-cases 1000] [--mc-orbits 10] [--skip-mc]

1. Graph runs: ``--runs`` runs of ``demo`` with ``sim_clock.end_s`` = ``--end-s`` (seeds 1..N),
   measured back to back (the machine is shared, so the ratios are the figures):
   - one after another without Dask: ``python -m gnc_sim.orchestrator run`` in a loop;
   - ``gnc_sim.campaign.run_campaign`` on a LocalCluster of 1 worker, then of 2 workers
     (cluster start-up included in the wall time).
   Prints runs per minute of each, the per-run overhead of the engine (1 worker minus the loop,
   per run: a difference of two noisy walls), the engine's own time around the runs (1 worker:
   wall - start-up - the runs' orchestrator processes, per run and as a share of a run) and the
   scaling efficiency (2-worker throughput / twice the 1-worker one).
2. The detumbling Monte Carlo, ``--mc-cases`` x ``--mc-orbits`` orbits at one gain, in chunks of
   half the cases: ``montecarlo.run`` in this process vs ``gnc_sim.campaign.detumble.run`` on 2
   workers (the same numbers, checked), wall time and speed-up.
``uptime``'s load average before and after each part says how loaded the machine was.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def load() -> str:
    return ' '.join(f'{x:.2f}' for x in os.getloadavg())


def serial_loop(runs: int, end_s: float, root: Path) -> float:
    """Wall time of the runs one after another, plain ./gnc run subprocesses (no campaign code)."""
    start = time.perf_counter()
    for seed in range(1, runs + 1):
        command = [sys.executable, '-m', 'gnc_sim.orchestrator', 'run', 'demo', '--seed', str(seed), '--set',
                   f'sim_clock.end_s={end_s}', '--out', str(root / f'serial-{seed}'), '--no-progress']
        proc = subprocess.run(command, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f'seed {seed} failed: {proc.stderr[-500:]}')
    return time.perf_counter() - start


def on_dask(runs: int, end_s: float, workers: int, root: Path) -> tuple[float, float, float]:
    """Wall time of the same runs as a campaign on a LocalCluster of ``workers``, the part of it
    the cluster took to start, and the sum of the runs' orchestrator process wall times (the
    records' ``process_wall_time_s``: the rest is what the engine spent around the runs)."""
    from gnc_sim.campaign import run_campaign
    start = time.perf_counter()
    document = run_campaign('demo', seeds=list(range(1, runs + 1)), sets=[f'sim_clock.end_s={end_s}'],
                            out=root / f'dask-{workers}', workers=workers, progress=False, make_plots=False)
    wall = time.perf_counter() - start
    if document['counts']['ok'] != runs:
        raise RuntimeError(f"campaign on {workers} workers: {document['failed']}")
    return wall, document['cluster_startup_s'], sum(r['process_wall_time_s'] for r in document['runs'])


def graph_runs(runs: int, end_s: float) -> dict:
    print(f'load average before: {load()}', flush=True)
    with tempfile.TemporaryDirectory(prefix='bench-campaign-') as folder:
        root = Path(folder)
        walls = {'serial': (serial_loop(runs, end_s, root), 0.0, None), 'dask-1': on_dask(runs, end_s, 1, root),
                 'dask-2': on_dask(runs, end_s, 2, root)}
    # throughput of the runs themselves: the cluster's start-up (paid once per campaign) apart
    rates = {k: runs / (w - s) * 60.0 for k, (w, s, _) in walls.items()}
    for name, (wall, startup, _) in walls.items():
        print(f'  {name:7s}: {runs} runs of demo (end_s {end_s:g}) in {wall:6.1f} s wall, of which cluster '
              f'start-up {startup:4.1f} s; {rates[name]:5.1f} runs/min without it', flush=True)
    overhead = ((walls['dask-1'][0] - walls['dask-1'][1]) - walls['serial'][0]) / runs
    # what the engine spent on 1 worker around the orchestrator processes (tasks, files, scheduling,
    # validation, reports, shutdown), per run: not moved by the load on the runs themselves
    wall, startup, processes = walls['dask-1']
    engine_time = (wall - startup - processes) / runs
    run_s = processes / runs
    efficiency = rates['dask-2'] / (2.0 * rates['dask-1'])
    print(f'  engine overhead per run (1 worker vs loop, start-up apart): {overhead:+.2f} s; 2 workers vs 1: '
          f"{rates['dask-2'] / rates['dask-1']:.2f}x (scaling efficiency {100 * efficiency:.0f} %), "
          f"vs the loop {rates['dask-2'] / rates['serial']:.2f}x; load average after: {load()}", flush=True)
    print(f'  engine time around the runs on 1 worker (wall - start-up - the orchestrator processes): '
          f'{engine_time:.3f} s per run = {100 * engine_time / run_s:.1f} % of a run ({run_s:.2f} s)', flush=True)
    return {'walls': walls, 'rates': rates, 'overhead_s': overhead, 'engine_time_s': engine_time,
            'efficiency': efficiency}


def montecarlo(cases: int, orbits: float) -> dict:
    from gnc_core.detumble import montecarlo as mc
    from gnc_sim.campaign import detumble
    print(f'load average before: {load()}', flush=True)
    config = mc.MonteCarloConfig(n_cases=cases, gain_scales=(1.0,), duration_orbits=orbits,
                                 chunk_cases=max(1, cases // 2))
    start = time.perf_counter()
    single = mc.run(config)
    one = time.perf_counter() - start
    start = time.perf_counter()
    spread = detumble.run(config, workers=2, stream=None)
    two = time.perf_counter() - start
    same = all(np.array_equal(a.tF_orbits, b.tF_orbits, equal_nan=True) for a, b in zip(single.gains, spread.gains))
    print(f'  detumbling Monte Carlo {cases} x {orbits:g} orbits, chunks of {config.chunk_cases}: one process '
          f'{one:.1f} s, 2 Dask workers {two:.1f} s (cluster start included): {one / two:.2f}x; same numbers: '
          f'{same}; load average after: {load()}', flush=True)
    return {'one_s': one, 'two_s': two, 'same': same}


def run(runs: int = 8, end_s: float = 10.0, mc_cases: int = 1000, mc_orbits: float = 10.0,
        skip_mc: bool = False) -> dict:
    out = {'graph': graph_runs(runs, end_s)}
    if not skip_mc:
        out['montecarlo'] = montecarlo(mc_cases, mc_orbits)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--runs', type=int, default=8)
    parser.add_argument('--end-s', type=float, default=10.0)
    parser.add_argument('--mc-cases', type=int, default=1000)
    parser.add_argument('--mc-orbits', type=float, default=10.0)
    parser.add_argument('--skip-mc', action='store_true')
    args = parser.parse_args(argv)
    run(args.runs, args.end_s, args.mc_cases, args.mc_orbits, args.skip_mc)
    return 0


if __name__ == '__main__':      # the guard matters: Dask spawns its worker processes
    sys.exit(main())
