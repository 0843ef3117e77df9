"""Graph-speed benchmark (issue 4, Speed): detumbling case B through the node graph at the default
control period (0.2 s clock = control period), run by the orchestrator exactly as a user runs it
(``python -m gnc_sim.orchestrator run detumble-b``), every node its own process, and the same
in-process (``--in-process``: every node in one process, one executor).

    python bench/detumble_graph.py [--scenario detumble-b] [--orbits 2] [--repeats 3]
                                   [--modes multi,in-process]

Each run's figures come from its ``results.json``: ``ticks``, ``ticks_per_s`` (the clock's rate
between the first and the last tick), ``wall_time_s`` (the whole run: start-up, ticking, stop and
the figures) and ``sim_time_s``. Printed per run and as medians per mode: wall time, ticks per
second and the real-time factor (sim time / wall time), both for the ticking phase and for the
whole run. ``uptime`` before and after says how loaded the machine was (2 cores, shared).
``--orbits`` other than the scenario's 2 runs a copy of the scenario with the clock's ``end_s``
changed (the ``--quick`` variant of ``./gnc bench`` uses 0.1 orbit).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lockstep import uptime  # noqa: E402  (bench/lockstep.py, next to this file)

ROOT = Path(__file__).resolve().parent.parent
ORBIT_S = 5855.0          # the paper's orbit period (Table 1)
RUN_TIMEOUT_S = 3600.0
MODES = {'multi': [], 'in-process': ['--in-process']}


def scenario_file(name: str, orbits: float | None, directory: Path) -> Path:
    """The scenario's file, or a copy of it with the clock's end_s set to ``orbits`` orbits."""
    path = ROOT / 'scenarios' / f'{name}.yaml'
    if orbits is None:
        return path
    document = yaml.safe_load(path.read_text())
    clock = document['sim_clock']['ros__parameters']
    step = float(clock['step_s'])
    clock['end_s'] = round(round(orbits * ORBIT_S / step) * step, 9)     # a whole number of steps
    copy = directory / f'{name}-{orbits:g}orbits.yaml'
    copy.write_text(yaml.safe_dump(document, sort_keys=False))
    return copy


def run_once(scenario: Path, mode: str, out: Path) -> dict[str, float]:
    """One orchestrator run; its speed figures from results.json."""
    command = [sys.executable, '-m', 'gnc_sim.orchestrator', 'run', str(scenario), '--out', str(out),
               '--no-progress', *MODES[mode]]
    start = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    outside = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f'{" ".join(command)} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}')
    results = json.loads((out / 'results.json').read_text())
    ticking = results['phases_s']['ticking']
    sim_time = results['sim_time_s']
    return {'ticks': results['ticks'], 'ticks_per_s': results['ticks_per_s'],
            'ticking_s': ticking, 'wall_s': results['wall_time_s'], 'process_s': outside,
            'rtf_ticking': sim_time / ticking, 'rtf_wall': sim_time / results['wall_time_s'],
            'sim_time_s': sim_time}


def run(scenario: str = 'detumble-b', orbits: float | None = None, repeats: int = 3,
        modes: tuple[str, ...] = ('multi', 'in-process'), out=sys.stdout) -> dict[str, dict[str, float]]:
    """Measure, print a report to ``out`` and return the medians {mode: {figure: value}}."""
    print(f'load before: {uptime()}', file=out, flush=True)
    medians = {}
    with tempfile.TemporaryDirectory(prefix='gnc-bench-graph-') as tmp:
        path = scenario_file(scenario, orbits, Path(tmp))
        print(f'{scenario}{"" if orbits is None else f" cut to {orbits:g} orbits"}: {repeats} '
              f'repetitions per mode', file=out, flush=True)
        for mode in modes:
            samples = []
            for rep in range(1, repeats + 1):
                figures = run_once(path, mode, Path(tmp) / f'{mode}-{rep}')
                samples.append(figures)
                print(f'  [{mode} {rep}/{repeats}] {figures["ticks"]} ticks, sim {figures["sim_time_s"]:.1f} s: '
                      f'ticking {figures["ticking_s"]:.1f} s wall ({figures["ticks_per_s"]:.0f} ticks/s, '
                      f'real-time factor {figures["rtf_ticking"]:.1f}); whole run {figures["wall_s"]:.1f} s '
                      f'(real-time factor {figures["rtf_wall"]:.1f})', file=out, flush=True)
            medians[mode] = {key: statistics.median(s[key] for s in samples) for key in samples[0]}
    print(f'load after:  {uptime()}', file=out, flush=True)
    print('medians:', file=out)
    for mode, m in medians.items():
        print(f'  {mode:10s} {m["ticks_per_s"]:7.0f} ticks/s, real-time factor {m["rtf_ticking"]:6.1f} '
              f'(ticking {m["ticking_s"]:.1f} s wall); whole run {m["wall_s"]:.1f} s wall, '
              f'real-time factor {m["rtf_wall"]:.1f}', file=out)
    if len(medians) == 2:
        print(f'in-process / multi-process ticks/s: '
              f'{medians["in-process"]["ticks_per_s"] / medians["multi"]["ticks_per_s"]:.2f}', file=out)
    out.flush()
    return medians


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenario', default='detumble-b')
    parser.add_argument('--orbits', type=float, default=None,
                        help="sim time in orbits of 5855 s (default: the scenario's own, 2 orbits)")
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--modes', default='multi,in-process', help='comma-separated: multi, in-process')
    args = parser.parse_args(argv)
    modes = tuple(m for m in args.modes.split(',') if m)
    unknown = [m for m in modes if m not in MODES]
    if unknown or not modes:
        parser.error(f'--modes must be a comma-separated subset of {", ".join(MODES)}, got {args.modes!r}')
    if args.repeats < 1:
        parser.error('--repeats must be >= 1')
    run(args.scenario, args.orbits, args.repeats, modes)
    return 0


if __name__ == '__main__':
    sys.exit(main())
