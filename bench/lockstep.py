"""Lockstep benchmark (issue 2, item 9): ticks/s of a 3-process lockstep graph beside the raw
publish/echo round-trip rate, measured in the same run, in a ROS domain of its own.

The graph is the demo: ``sim_clock`` (lockstep, participants plant and controller), ``demo_plant``
and ``demo_controller``, each its own process started as ``ros2 run`` would, with
``use_sim_time``. A tick needs clock -> plant (tick), plant -> controller (state),
controller -> clock (ack): three hops, so the ceiling is 2/3 of the round-trip rate. The rate is
the clock's own count after tick 0 (start-up excluded).

    python bench/lockstep.py [--repeats 5] [--ticks 3000] [--round-trips 3000] [--variants]

``--variants`` also measures the graph on rclpy's SingleThreadedExecutor (GNC_EXECUTOR=single),
and with the sender checks off (the clock's ``ack_senders: ['*']``, the plant's
``command_sender: '*'``: plain subscriptions), which gives their cost in the same run.
Prints every repetition, the medians and the ratios; ``uptime`` before and after says how loaded
the machine was.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
STEP_S = 0.01
RATE_LINE = re.compile(r'(\d+) ticks/s after tick 0')
PROCESS_TIMEOUT_S = 120.0


def _executable(name: str) -> str:
    from ament_index_python.packages import get_package_prefix
    return str(Path(get_package_prefix('gnc_sim')) / 'lib' / 'gnc_sim' / name)


def _stop(procs: list[subprocess.Popen]) -> None:
    """SIGINT, then SIGKILL after a grace period, for every process still running."""
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(2)
    deadline = time.monotonic() + 5.0
    for proc in procs:
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def round_trips_per_s(env: dict[str, str], executor: str, count: int) -> float:
    """Two processes, ping-pong over reliable /bench/ping and /bench/pong: round trips/s."""
    script = str(HERE / 'pingpong.py')
    procs = [subprocess.Popen([sys.executable, script, 'echo', executor], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        ping = subprocess.run([sys.executable, script, 'ping', executor, str(count)], env=env,
                              capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S)
        result = json.loads(ping.stdout.strip().splitlines()[-1])
        if 'error' in result:
            raise RuntimeError(f'round trip ({executor}): {result["error"]}')
        return float(result['round_trips_per_s'])
    finally:
        _stop(procs)


def lockstep_ticks_per_s(env: dict[str, str], ticks: int, executor: str = 'events',
                         use_sim_time: bool = True, checks: bool = True) -> float:
    """The demo graph in lockstep for ``ticks`` ticks: the clock's ticks/s after tick 0.
    ``checks=False``: every sender accepted (the clock's acks, the plant's commands)."""
    env = dict(env, GNC_EXECUTOR=executor)
    common = ['--ros-args', '-p', f'use_sim_time:={str(use_sim_time).lower()}']
    plant_open = [] if checks else ['-p', "command_sender:='*'"]
    clock_open = [] if checks else ['-p', "ack_senders:=['*']"]
    end_s = f'{(ticks - 1) * STEP_S:.2f}'
    with tempfile.TemporaryDirectory(prefix='gnc-bench-') as tmp:
        logs = [open(Path(tmp) / f'{n}.log', 'w+') for n in ('plant', 'controller')]
        procs = [subprocess.Popen([_executable(exe)] + common + extra, env=env, stdout=log,
                                  stderr=subprocess.STDOUT)
                 for exe, extra, log in (
                     ('demo_plant', ['-p', 'disturbance_torque_std_nm:=1.0e-7', *plant_open],
                      logs[0]),
                     ('demo_controller', [], logs[1]))]
        try:
            clock = subprocess.run(
                [_executable('sim_clock')] + common + [
                    '-p', f'step_s:={STEP_S}', '-p', f'end_s:={end_s}',
                    '-p', 'participants:=[plant,controller]', *clock_open],
                env=env, capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S)
        finally:
            _stop(procs)
            for log in logs:
                log.close()
    found = RATE_LINE.search(clock.stdout + clock.stderr)
    if clock.returncode != 0 or not found:
        raise RuntimeError(f'lockstep run failed (exit {clock.returncode}):\n'
                           f'{clock.stdout}{clock.stderr}')
    return float(found.group(1))


def uptime() -> str:
    try:
        return subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()
    except OSError:
        return os.getloadavg().__repr__()


def run(repeats: int = 5, ticks: int = 3000, round_trips: int = 3000,
        variants: bool = False, out=sys.stdout) -> dict[str, float]:
    """Measure, print a report to ``out`` and return the medians {name: rate}."""
    from gnc_sim.domain import acquire_domain
    plan = [('round trips/s, SingleThreadedExecutor', lambda e: round_trips_per_s(
                e, 'single', round_trips)),
            ('round trips/s, EventsExecutor', lambda e: round_trips_per_s(
                e, 'events', round_trips)),
            ('lockstep ticks/s, EventsExecutor', lambda e: lockstep_ticks_per_s(
                e, ticks, 'events'))]
    if variants:
        plan.append(('lockstep ticks/s, SingleThreadedExecutor', lambda e: lockstep_ticks_per_s(
            e, ticks, 'single')))
        plan.append(('lockstep ticks/s, Events, sender checks off', lambda e: lockstep_ticks_per_s(
            e, ticks, 'events', checks=False)))
    samples: dict[str, list[float]] = {name: [] for name, _ in plan}
    print(f'load before: {uptime()}', file=out, flush=True)
    with acquire_domain() as lease:
        env = lease.env(dict(os.environ))
        print(f'ROS domain {lease.domain_id}; {repeats} repetitions, {ticks} ticks and '
              f'{round_trips} round trips each', file=out, flush=True)
        for rep in range(1, repeats + 1):
            for name, measure in plan:
                value = measure(env)
                samples[name].append(value)
                print(f'  [{rep}/{repeats}] {name}: {value:.0f}', file=out, flush=True)
    print(f'load after:  {uptime()}', file=out, flush=True)
    medians = {name: statistics.median(values) for name, values in samples.items()}
    _report(medians, out)
    return medians


def _report(medians: dict[str, float], out) -> None:
    rt_single = medians['round trips/s, SingleThreadedExecutor']
    rt_events = medians['round trips/s, EventsExecutor']
    ticks = medians['lockstep ticks/s, EventsExecutor']
    print('medians:', file=out)
    for name, value in medians.items():
        print(f'  {name:44s} {value:8.0f}', file=out)
    print(f'lockstep / round trip (SingleThreadedExecutor, the issue\'s reference): '
          f'{ticks / rt_single:.0%}', file=out)
    print(f'lockstep / round trip (EventsExecutor, same executor as the graph):   '
          f'{ticks / rt_events:.0%}', file=out)
    verdict = 'met' if ticks >= 1000 else 'NOT met'
    print(f'target >= 1000 ticks/s: {verdict} ({ticks:.0f} ticks/s)', file=out, flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--ticks', type=int, default=3000)
    parser.add_argument('--round-trips', type=int, default=3000)
    parser.add_argument('--variants', action='store_true',
                        help='also the graph on the SingleThreadedExecutor')
    args = parser.parse_args(argv)
    run(args.repeats, args.ticks, args.round_trips, args.variants)
    return 0


if __name__ == '__main__':
    sys.exit(main())
