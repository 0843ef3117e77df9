"""``./gnc bench``: every benchmark of the project, one after the other.

    ./gnc bench [--quick]

``--quick`` runs fewer repetitions (a smoke test of the benchmarks themselves). Figures and what
they mean: docs/clock-protocol.md (lockstep, participant periods), docs/detumbling-results.md (detumbling Monte Carlo,
case B through the graph), the README (GA solve time per horizon, the rendezvous through the graph,
the mission through the graph: docs/mission-results.md), docs/campaigns.md (campaigns on Dask).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import campaign  # noqa: E402  (bench/campaign.py)
import detumble_graph  # noqa: E402  (bench/detumble_graph.py)
import detumble_mc  # noqa: E402  (bench/detumble_mc.py)
import ga_solve  # noqa: E402  (bench/ga_solve.py)
import lockstep  # noqa: E402  (bench/lockstep.py, next to this file)
import mission  # noqa: E402  (bench/mission.py)
import periods  # noqa: E402  (bench/periods.py)
import rendezvous  # noqa: E402  (bench/rendezvous.py)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description='Run every benchmark.')
    parser.add_argument('--quick', action='store_true', help='fewer repetitions and ticks')
    args = parser.parse_args(argv)
    print('== lockstep: 3-process demo graph vs raw round trip (bench/lockstep.py)', flush=True)
    if args.quick:
        lockstep.run(repeats=1, ticks=1000, round_trips=1000)
    else:
        lockstep.run(repeats=5, ticks=3000, round_trips=3000, variants=True)
    print('== participant periods: 0.2 s pair + 1 s orbit plant, due every tick vs at its period '
          '(bench/periods.py)', flush=True)
    if args.quick:
        periods.run(repeats=1, ticks=500)
    else:
        periods.run(repeats=5, ticks=3000)
    print('== detumbling Monte Carlo: 1000 case-B-like cases x 10 orbits, one gain (bench/detumble_mc.py)',
          flush=True)
    if args.quick:
        detumble_mc.run(cases=100, orbits=0.25)
    else:
        detumble_mc.run(cases=1000, orbits=10.0)
    print('== detumbling case B through the graph, 0.2 s control, multi-process and in-process '
          '(bench/detumble_graph.py)', flush=True)
    if args.quick:
        detumble_graph.run(orbits=0.1, repeats=1)
    else:
        detumble_graph.run(repeats=3)
    print('== GA solve time per horizon of the rendezvous example, paper settings (bench/ga_solve.py)', flush=True)
    ga_solve.run(seeds=(1, 2) if args.quick else (1, 2, 3, 4, 5))
    print('== the rendezvous scenario through the graph, multi-process and in-process (bench/rendezvous.py)',
          flush=True)
    rendezvous.run(repeats=1 if args.quick else 3)
    print('== the mission through the graph, multi-process and in-process, beside its halves (bench/mission.py)',
          flush=True)
    mission.run(repeats=1, end_s=300.0 if args.quick else None)
    print('== campaigns on Dask: demo runs one after another vs 1 and 2 workers; the detumbling Monte Carlo '
          'on 2 workers vs one process (bench/campaign.py)', flush=True)
    if args.quick:
        campaign.run(runs=2, end_s=2.0, mc_cases=100, mc_orbits=0.25)
    else:
        campaign.run(runs=8, end_s=10.0, mc_cases=1000, mc_orbits=10.0)
    return 0


if __name__ == '__main__':
    sys.exit(main())
