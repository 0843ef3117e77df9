"""Recorder cost per tick: wall time spent inside the recorder's message callbacks.

Runs a scenario (default ``demo`` with 1,201 ticks, in-process) with every callback that
``Recorder._on_message`` returns wrapped in a timer, plus the time of ``Recorder.flush`` and
``Recorder.close`` (bag summary, metadata.yaml). Works on any recorder version whose message
callbacks come from ``_on_message`` (the CSV-only one before the bags, and the raw one after), so
the two can be measured back to back:

    python bench/recorder_cost.py [SCENARIO] [--set NODE.PARAM=VALUE ...] [--process] [--bag MODE]

``--bag recorded`` runs a copy of the scenario with ``scenario.bag: recorded`` (the same topics as
the CSVs, for a like-for-like comparison with the CSV-only recorder, which knew no such key).

Prints messages, ticks, callback time [s], per message [us] and per tick [us].
"""

from __future__ import annotations

import argparse
import tempfile

import yaml
import time
from pathlib import Path

from gnc_sim.orchestrator import recorder as recorder_mod
from gnc_sim.orchestrator import run_scenario


class Meter:
    """Accumulated wall time [s] and calls of the wrapped functions."""

    def __init__(self) -> None:
        self.callback_s = 0.0
        self.callback_cpu_s = 0.0      # CPU time of the calling thread (robust to preemption)
        self.messages = 0
        self.flush_close_s = 0.0

    def wrap_callback(self, callback):
        def timed(*args):
            start, cpu = time.perf_counter(), time.thread_time()
            try:
                return callback(*args)
            finally:
                self.callback_cpu_s += time.thread_time() - cpu
                self.callback_s += time.perf_counter() - start
                self.messages += 1
        return timed

    def wrap_method(self, method):
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                self.flush_close_s += time.perf_counter() - start
        return timed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('scenario', nargs='?', default='demo')
    parser.add_argument('--set', action='append', default=['sim_clock.end_s=120.0'])
    parser.add_argument('--process', action='store_true', help='one process per node')
    parser.add_argument('--bag', choices=('all', 'recorded', 'none'), default=None)
    args = parser.parse_args()
    meter = Meter()
    cls = recorder_mod.Recorder
    original = cls._on_message
    cls._on_message = lambda self, *a: meter.wrap_callback(original(self, *a))
    cls.flush = meter.wrap_method(cls.flush)
    cls.close = meter.wrap_method(cls.close)
    folder = Path(tempfile.mkdtemp(prefix='recorder-cost-'))
    out = folder / 'run'
    scenario = args.scenario
    if args.bag:
        from gnc_sim.orchestrator.scenario import resolve_path
        document = yaml.safe_load(resolve_path(scenario).read_text())
        document['scenario']['bag'] = args.bag
        scenario = folder / f'{resolve_path(scenario).stem}.yaml'
        scenario.write_text(yaml.safe_dump(document, sort_keys=False))
    result = run_scenario(scenario, out=out, in_process=not args.process,
                          progress=False, overrides=args.set)
    ticks = result.results['ticks']
    print(f'status {result.status}; messages {meter.messages}; ticks {ticks}; '
          f'callbacks {meter.callback_s:.4f} s = {1e6 * meter.callback_s / max(meter.messages, 1):.1f} us/message '
          f'= {1e6 * meter.callback_s / max(ticks, 1):.1f} us/tick; flush+close {meter.flush_close_s:.4f} s; '
          f'cpu {1e6 * meter.callback_cpu_s / max(meter.messages, 1):.1f} us/message = {1e6 * meter.callback_cpu_s / max(ticks, 1):.1f} us/tick; '
          f'with flush+close {1e6 * (meter.callback_s + meter.flush_close_s) / max(ticks, 1):.1f} us/tick; '
          f'wall {result.results["wall_time_s"]:.2f} s; out {out}')


if __name__ == '__main__':
    main()
