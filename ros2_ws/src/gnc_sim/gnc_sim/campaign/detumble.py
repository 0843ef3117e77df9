"""The detumbling Monte Carlo (gnc_core.detumble.montecarlo) on the campaign's Dask engine.

Every (gain, chunk) pair is one task, :func:`gnc_core.detumble.montecarlo.run_chunk`, computed
from the configuration alone (each worker samples the same N cases and takes its slice: the same
random streams), so the merged result is bit for bit the one :func:`montecarlo.run` gives in one
process (tests/test_detumble_montecarlo.py compares them). A task lost with its worker is
resubmitted (up to ``retries``); a study with a chunk that still failed raises, since a table
over part of the cases would be a different study.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from gnc_core.detumble import montecarlo as mc

from . import engine


class ChunkFailed(RuntimeError):
    """A chunk of the study could not be computed (after its retries)."""


def _submit(client, config, index, scale, bounds, number):
    a, b = bounds[number]
    return client.submit(mc.run_chunk, config, scale, a, b, pure=False,
                         key=f'detumble-mc-g{index}-c{number}-{time.monotonic_ns()}')


def _progress_line(done: int, total: int, started: float) -> str:
    elapsed = time.monotonic() - started
    eta = elapsed * (total - done) / done if done else float('nan')
    return f'detumble-mc: {done}/{total} chunks done, {elapsed:.0f} s, ETA {eta:.0f} s'


def run(config: mc.MonteCarloConfig, workers: int | None = None, scheduler: str | None = None,
        retries: int = 2, stream: TextIO | None = sys.stderr) -> mc.MonteCarloResult:
    """The study with its chunks on a Dask cluster (a LocalCluster of ``workers``, or ``scheduler``)."""
    from distributed import as_completed
    start = time.perf_counter()
    bounds = mc.chunks(config)
    client, cluster = engine.client_for(workers, scheduler)
    try:
        futures = {_submit(client, config, i, s, bounds, n): (i, n, 1)
                   for i, s in enumerate(config.gain_scales) for n in range(len(bounds))}
        parts: dict[tuple[int, int], mc.GainResult] = {}
        total, started, last = len(futures), time.monotonic(), 0.0
        queue = as_completed(list(futures))
        for future in queue:
            index, number, tries = futures.pop(future)
            try:
                parts[(index, number)] = future.result()
            except Exception as exc:       # KilledWorker, an error in the chunk
                if tries > retries:
                    raise ChunkFailed(f'gain {config.gain_scales[index]:g}, chunk {number}: '
                                      f'{type(exc).__name__}: {exc}') from exc
                again = _submit(client, config, index, config.gain_scales[index], bounds, number)
                futures[again] = (index, number, tries + 1)
                queue.add(again)
            if stream is not None and (time.monotonic() - last > engine.PROGRESS_INTERVAL_S or len(parts) == total):
                last = time.monotonic()
                print(_progress_line(len(parts), total, started), file=stream, flush=True)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    result = mc.MonteCarloResult(config=config, cases=mc.sample(config))
    result.gains = [mc.merge([parts[(i, n)] for n in range(len(bounds))]) for i in range(len(config.gain_scales))]
    result.wall_s = time.perf_counter() - start
    return result
