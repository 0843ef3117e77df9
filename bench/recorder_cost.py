"""Recorder cost per tick: wall time spent inside the recorder's message callbacks.

Runs a scenario (default ``demo`` with 1,201 ticks, in-process) with every callback that
``Recorder._on_message`` returns wrapped in a timer, plus the time of ``Recorder.flush`` and
``Recorder.close`` (bag summary, metadata.yaml). Works on any recorder version whose message
callbacks come from ``_on_message`` (the CSV-only one before the bags, and the raw one after), so
the two can be measured back to back:

    python bench/recorder_cost.py [SCENARIO] [--set NODE.PARAM=VALUE ...] [--process]

Prints messages, ticks, callback time [s], per message [us] and per tick [us].
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from gnc_sim.orchestrator import recorder as recorder_mod
from gnc_sim.orchestrator import run_scenario


class Meter:
    """Accumulated wall time [s] and calls of the wrapped functions."""

    def __init__(self) -> None:
        self.callback_s = 0.0
        self.messages = 0
        self.flush_close_s = 0.0

    def wrap_callback(self, callback):
        def timed(*args):
            start = time.perf_counter()
            try:
                return callback(*args)
            finally:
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
    args = parser.parse_args()
    meter = Meter()
    cls = recorder_mod.Recorder
    original = cls._on_message
    cls._on_message = lambda self, *a: meter.wrap_callback(original(self, *a))
    cls.flush = meter.wrap_method(cls.flush)
    cls.close = meter.wrap_method(cls.close)
    out = Path(tempfile.mkdtemp(prefix='recorder-cost-')) / 'run'
    result = run_scenario(args.scenario, out=out, in_process=not args.process,
                          progress=False, overrides=args.set)
    ticks = result.results['ticks']
    print(f'status {result.status}; messages {meter.messages}; ticks {ticks}; '
          f'callbacks {meter.callback_s:.4f} s = {1e6 * meter.callback_s / max(meter.messages, 1):.1f} us/message '
          f'= {1e6 * meter.callback_s / max(ticks, 1):.1f} us/tick; flush+close {meter.flush_close_s:.4f} s; '
          f'with flush+close {1e6 * (meter.callback_s + meter.flush_close_s) / max(ticks, 1):.1f} us/tick; '
          f'wall {result.results["wall_time_s"]:.2f} s; out {out}')


if __name__ == '__main__':
    main()
