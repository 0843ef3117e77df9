"""Soak (issue 10, item 6): the mission for many orbits, each node's memory sampled as it runs.

    python bench/soak.py [--orbits 10] [--interval-s 5] [--out DIR]

Runs ``python -m gnc_sim.orchestrator run mission`` (multi-process, as a user does) with its end at
``--orbits`` Keplerian periods of the servicer's orbit (a = 7,000 km: 5,828.5 s each), and every
``--interval-s`` of wall time reads each node's resident memory (``VmRSS`` of ``/proc/PID/status``;
the node found by its ``__node:=NAME`` argument and the run folder on its command line; the
orchestrator, which hosts the recorder, by its pid). Prints, per process: RSS at the first
sample, at each tenth of the run and at the end [MB], and the growth from 10 % to 90 % of the run
[MB] and per orbit (the last samples of the orchestrator fall in its figures phase, which reads the
recorded rows back from the CSVs). Target: flat (Python's allocator and DDS history buffers
settle within the first tenth; a leak grows with every orbit).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ORBIT_S = 2.0 * math.pi * math.sqrt(7_000_000.0 ** 3 / 3.986004418e14)
NODES = ('sim_clock', 'orbit_plant', 'attitude_plant', 'detumble_ctrl', 'mission_manager', 'guidance')


def rss_mb(pid: int) -> float | None:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def node_pids(out: Path) -> dict[str, int]:
    found = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            words = [w.decode(errors='replace') for w in (entry / 'cmdline').read_bytes().split(b'\0')]
        except OSError:
            continue
        if not any(str(out) in w for w in words):
            continue
        for name in NODES:
            if f'__node:={name}' in words:
                found[name] = int(entry.name)
    return found


def soak(orbits: float, interval_s: float, out: Path) -> dict:
    end_s = round(orbits * ORBIT_S)
    command = [sys.executable, '-m', 'gnc_sim.orchestrator', 'run', 'mission', '--out', str(out),
               '--no-progress', '--set', f'sim_clock.end_s={end_s}.0']
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    samples: dict[str, list[tuple[float, float]]] = {}
    started = time.monotonic()
    pids: dict[str, int] = {}
    while proc.poll() is None:
        pids.update(node_pids(out))
        pids['orchestrator'] = proc.pid
        now = time.monotonic() - started
        for name, pid in pids.items():
            value = rss_mb(pid)
            if value is not None:
                samples.setdefault(name, []).append((now, value))
        time.sleep(interval_s)
    stderr = proc.stderr.read()
    results = json.loads((out / 'results.json').read_text()) if (out / 'results.json').exists() else {}
    if proc.returncode != 0:
        print(stderr[-3000:], file=sys.stderr)
    return {'end_s': end_s, 'orbits': end_s / ORBIT_S, 'status': results.get('status'),
            'wall_s': results.get('wall_time_s'), 'samples': samples}


def report(run: dict) -> None:
    print(f"mission soak: {run['orbits']:.2f} orbits ({run['end_s']} s of sim time), status "
          f"{run['status']}, {run['wall_s']:.0f} s wall" if run['wall_s'] else f"status {run['status']}")
    tenths = [f'{k}0%' for k in range(1, 10)]
    print('| process | first | ' + ' | '.join(tenths) + ' | end | growth 10% -> 90% | per orbit |')
    print('| --- ' * (len(tenths) + 5) + '|')
    for name, series in run['samples'].items():
        values = [v for _, v in series]
        if len(values) < 10:
            continue
        at = [values[min(len(values) - 1, round(k * (len(values) - 1) / 10))] for k in range(1, 10)]
        growth = at[8] - at[0]       # while ticking (the end can be the figures phase: the rows read back)
        per_orbit = growth / (0.8 * run['orbits'])
        print(f'| {name} | {values[0]:.1f} | ' + ' | '.join(f'{v:.1f}' for v in at) +
              f' | {values[-1]:.1f} | {growth:+.1f} MB | {per_orbit:+.2f} MB |')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--orbits', type=float, default=10.0)
    parser.add_argument('--interval-s', type=float, default=5.0)
    parser.add_argument('--out', type=Path, default=None, help='run folder (default: a temporary one)')
    args = parser.parse_args()
    if args.out is not None:
        report(soak(args.orbits, args.interval_s, args.out))
        return
    with tempfile.TemporaryDirectory(prefix='soak-') as folder:
        report(soak(args.orbits, args.interval_s, Path(folder) / 'run'))


if __name__ == '__main__':
    main()
