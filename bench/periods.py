"""Participant periods benchmark: ticks/s of a multi-rate lockstep graph, every participant due
every tick vs each at its own period, interleaved, in a ROS domain of its own.

The graph: ``sim_clock`` (lockstep, step 0.2 s), the 0.2 s pair ``demo_plant`` and
``demo_controller`` (every tick), and ``orbit_plant`` (J2 Cowell truth of servicer and target,
two OrbitState messages per tick it works on) as the 1 s participant: ``lockstep_period_s`` 0
(due every tick, as before the periods) or 1.0 (due every fifth tick). Each process is started
as ``ros2 run`` would, with ``use_sim_time``. The rate is the clock's own count after tick 0;
beside it, the CPU time (user + system, start-up included) each participant process used by the
end of the run, from /proc: a figure that depends less on the machine's load than the rate.

    python bench/periods.py [--repeats 5] [--ticks 3000]

Prints every repetition, the medians and their ratios, and ``uptime`` before and after.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lockstep import PROCESS_TIMEOUT_S, RATE_LINE, _stop, uptime  # noqa: E402  (bench/lockstep.py)

STEP_S = 0.2
SLOW_PERIOD_S = 1.0


def _executable(package: str, name: str) -> str:
    from ament_index_python.packages import get_package_prefix
    return str(Path(get_package_prefix(package)) / 'lib' / package / name)


def _cpu_s(pid: int) -> float:
    """User + system CPU time [s] of a running process (Linux /proc/<pid>/stat)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def graph_ticks_per_s(env: dict[str, str], ticks: int,
                      slow_period_s: float) -> tuple[float, dict[str, float]]:
    """The 0.2 s pair beside the orbit plant at ``slow_period_s`` (0 = every tick): (ticks/s,
    CPU seconds of each participant process {executable: s})."""
    common = ['--ros-args', '-p', 'use_sim_time:=true']
    nodes = (('gnc_sim', 'demo_plant', ['-p', 'disturbance_torque_std_nm:=1.0e-7']),
             ('gnc_sim', 'demo_controller', []),
             ('orbit_plant', 'orbit_plant', ['-p', f'lockstep_period_s:={slow_period_s}']))
    end_s = f'{(ticks - 1) * STEP_S:.1f}'
    with tempfile.TemporaryDirectory(prefix='gnc-bench-') as tmp:
        logs = [open(Path(tmp) / f'{exe}.log', 'w+') for _, exe, _ in nodes]
        procs = [subprocess.Popen([_executable(pkg, exe)] + common + extra, env=env, stdout=log,
                                  stderr=subprocess.STDOUT)
                 for (pkg, exe, extra), log in zip(nodes, logs)]
        try:
            clock = subprocess.run(
                [_executable('gnc_sim', 'sim_clock')] + common + [
                    '-p', f'step_s:={STEP_S}', '-p', f'end_s:={end_s}',
                    '-p', 'participants:=[plant,controller,orbit_plant]'],
                env=env, capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S)
            cpu = {exe: _cpu_s(proc.pid) for (_, exe, _), proc in zip(nodes, procs)}
        finally:
            _stop(procs)
            for log in logs:
                log.close()
    found = RATE_LINE.search(clock.stdout + clock.stderr)
    if clock.returncode != 0 or not found:
        raise RuntimeError(f'lockstep run failed (exit {clock.returncode}):\n'
                           f'{clock.stdout}{clock.stderr}')
    return float(found.group(1)), cpu


def run(repeats: int = 5, ticks: int = 3000, out=sys.stdout) -> dict[str, float]:
    """Measure (interleaved), print a report to ``out`` and return the medians {name: ticks/s}."""
    from gnc_sim.domain import acquire_domain
    plan = [('every participant due every tick', 0.0),
            (f'orbit plant at lockstep_period_s {SLOW_PERIOD_S:g}', SLOW_PERIOD_S)]
    samples: dict[str, list[float]] = {name: [] for name, _ in plan}
    cpu: dict[str, list[float]] = {name: [] for name, _ in plan}     # the orbit plant's
    print(f'load before: {uptime()}', file=out, flush=True)
    with acquire_domain() as lease:
        env = lease.env(dict(os.environ))
        print(f'ROS domain {lease.domain_id}; {repeats} repetitions of {ticks} ticks of {STEP_S} s '
              '(clock, demo plant + controller every tick, orbit plant)', file=out, flush=True)
        for rep in range(1, repeats + 1):
            for name, period in plan:
                value, used = graph_ticks_per_s(env, ticks, period)
                samples[name].append(value)
                cpu[name].append(used['orbit_plant'])
                shown = ', '.join(f'{exe} {s:.2f}' for exe, s in used.items())
                print(f'  [{rep}/{repeats}] {name}: {value:.0f} ticks/s; CPU [s]: {shown}',
                      file=out, flush=True)
    print(f'load after:  {uptime()}', file=out, flush=True)
    medians = {name: statistics.median(values) for name, values in samples.items()}
    print('medians:', file=out)
    for name, value in medians.items():
        print(f'  {name:44s} {value:8.0f} ticks/s', file=out)
    every, periodic = (medians[name] for name, _ in plan)
    print(f'with periods / every tick: {periodic / every:.2f}x', file=out)
    cpu_every, cpu_periodic = (statistics.median(cpu[name]) for name, _ in plan)
    print(f'orbit plant CPU per run (median, start-up included): {cpu_every:.2f} s every tick, '
          f'{cpu_periodic:.2f} s with periods; {(cpu_every - cpu_periodic) / ticks * 1e6:.0f} us '
          'saved per tick', file=out, flush=True)
    return medians


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--ticks', type=int, default=3000)
    args = parser.parse_args(argv)
    run(args.repeats, args.ticks)
    return 0


if __name__ == '__main__':
    sys.exit(main())
