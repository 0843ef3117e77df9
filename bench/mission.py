"""Mission benchmark (issue 8, Speed): the whole mission through the graph, multi-process and in-process,
beside its two halves run alone in the same go, and where the time goes.

    python bench/mission.py [--repeats 1] [--modes processes,in-process] [--end-s 24000] [--no-halves] [--halves-only]

Each run is ``python -m gnc_sim.orchestrator run SCENARIO`` exactly as a user runs it. Per run, from
its ``results.json``: wall time, real-time factor (sim time / wall time), ticks per second, and where
the time goes: start-up, ticking and shut-down (``phases_s``) and the figures (their time, from the
progress stream), the CPU seconds of each node's process (``nodes[].cpu_s``; in-process every
node is in ``orchestrator_cpu_s``) and the guidance decisions' wall time (``wall/guidance__timing.csv``:
the online design, the GA solves, the hold corrections). The halves: the detumble half (``detumble-b``,
the attitude graph alone, 0.2 s control) and the rendezvous half (``rendezvous-best``, the orbit graph
alone), each over its own scenario's span. ``--end-s`` shortens the mission (the ``--quick`` smoke run of
``./gnc bench``). Medians over ``--repeats``; the load average before and after says how busy the
2 cores were: compare ratios measured in one go, not absolute figures from different days.
"""

from __future__ import annotations

import argparse
import csv
import re
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lockstep import uptime  # noqa: E402  (bench/lockstep.py, next to this file)
from orchestrated import run_scenario  # noqa: E402

MODES = ('processes', 'in-process')
HALVES = ('detumble-b', 'rendezvous-best')
RUN_TIMEOUT_S = 7200.0
FIGURES_LINE = re.compile(r'figures: done in ([0-9.]+) s')


def once(scenario: str, mode: str, overrides=()) -> dict:
    """One run; its figures of speed (RuntimeError if the run failed)."""
    args = (['--in-process'] if mode == 'in-process' else []) + [a for o in overrides for a in ('--set', o)]
    results, stderr, decisions = run_scenario(scenario, args, lambda out: _decisions(out / 'wall' / 'guidance__timing.csv'),
                                              f'{scenario} ({mode})', RUN_TIMEOUT_S, prefix='bench-mission-')
    figures_s = FIGURES_LINE.search(stderr)
    sim = results['sim_time_s'] - results['start_s']
    cpu = {n['name']: n['cpu_s'] for n in results['nodes'] if n.get('cpu_s') is not None}
    cpu['orchestrator'] = results.get('orchestrator_cpu_s')
    return dict(wall_s=results['wall_time_s'], real_time_factor=sim / results['wall_time_s'],
                ticks=results['ticks'], ticks_per_s=results['ticks_per_s'], phases_s=results['phases_s'],
                figures_s=float(figures_s.group(1)) if figures_s else None, cpu_s=cpu, decisions_s=decisions,
                summary=_summary(results))


def _summary(results: dict) -> str:
    """The scenario's key figures (results.json ``summary``) as ``name=value``: the same in every mode
    and repeat of a scenario, which the reader can check line by line."""
    return ', '.join(f'{name}={value!r}' for name, value in (results.get('summary') or {}).items())


def _decisions(path: Path) -> dict:
    """Guidance's wall seconds per kind of decision (summed), from the run's wall/ timing CSV."""
    if not path.exists():
        return {}
    totals: dict[str, float] = {}
    with open(path, newline='') as handle:
        for row in csv.DictReader(handle):
            totals[row['kind']] = totals.get(row['kind'], 0.0) + float(row['wall_time_s'])
    return totals


def _describe(label: str, row: dict) -> str:
    phases = row['phases_s']
    cpu = ', '.join(f'{k} {v:.1f}' for k, v in row['cpu_s'].items() if v is not None)
    decisions = ', '.join(f'{k} {v:.2f}' for k, v in row['decisions_s'].items())
    figures = f"{row['figures_s']:.1f}" if row['figures_s'] is not None else '?'
    return (f'  {label}: {row["wall_s"]:.1f} s wall, real-time factor {row["real_time_factor"]:.0f}, '
            f'{row["ticks"]} ticks at {row["ticks_per_s"]:.0f} ticks/s; start-up {phases["startup"]:.1f} s, '
            f'ticking {phases["ticking"]:.1f} s, shut-down {phases["shutdown"]:.1f} s, figures {figures} s; '
            f'CPU s: {cpu}; guidance wall s: {decisions or "-"}; figures: {row["summary"] or "-"}')


def run(repeats: int = 1, modes=MODES, end_s: float | None = None, halves: bool = True,
        mission: bool = True) -> dict:
    print(f'uptime before: {uptime()}', flush=True)
    overrides = [] if end_s is None else [f'sim_clock.end_s={end_s}']
    medians = {}
    plan = [('mission', mode, overrides) for mode in modes] if mission else []
    if halves:
        plan += [(half, mode, ['sim_clock.end_s=600.0'] if end_s is not None else []) for half in HALVES
                 for mode in modes]
    for scenario, mode, extra in plan:
        rows = []
        for index in range(repeats):
            row = once(scenario, mode, extra)
            rows.append(row)
            print(_describe(f'{scenario} {mode} run {index + 1}', row), flush=True)
        med = {key: statistics.median(r[key] for r in rows) for key in ('wall_s', 'real_time_factor', 'ticks_per_s')}
        medians[(scenario, mode)] = med
        print(f'{scenario} {mode}: median of {repeats}: {med["wall_s"]:.1f} s wall, real-time factor '
              f'{med["real_time_factor"]:.0f}, {med["ticks_per_s"]:.0f} ticks/s', flush=True)
    print(f'uptime after: {uptime()}', flush=True)
    return medians


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=1)
    parser.add_argument('--modes', default=','.join(MODES), help=f'comma-separated, of {MODES}')
    parser.add_argument('--end-s', type=float, help="the mission's end [s] (default: the scenario's)")
    parser.add_argument('--no-halves', action='store_true', help='the mission only')
    parser.add_argument('--halves-only', action='store_true', help='the two halves only')
    args = parser.parse_args(argv)
    modes = tuple(m for m in args.modes.split(',') if m)
    if args.repeats < 1 or not modes or any(m not in MODES for m in modes):
        parser.error(f'--repeats must be >= 1 and --modes of {MODES}')
    run(args.repeats, modes, args.end_s, not args.no_halves, not args.halves_only)
    return 0


if __name__ == '__main__':
    sys.exit(main())
