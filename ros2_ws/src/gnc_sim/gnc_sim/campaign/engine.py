"""Where a campaign's runs execute: a Dask cluster (embedded LocalCluster or an existing scheduler)
or, for comparison, this process one run after another; retries, and the progress line.

Each task is :func:`gnc_sim.campaign.task.run_one`, which runs the orchestrator as a subprocess,
so a crashing run loses only itself. A Dask worker that dies mid-run makes the scheduler reschedule
its task (up to the scheduler's ``allowed-failures``); when the scheduler gives up
(``KilledWorker``), or a task raises, this driver resubmits it up to ``retries`` times, and then
lists the run as failed with the reason: no run is ever silently dropped.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, TextIO

from .task import run_one

PROGRESS_INTERVAL_S = 5.0        # a progress line this often when stderr is not a terminal [s]
TTY_INTERVAL_S = 0.5             # redraw interval on a terminal [s]
WAIT_S = 0.5                     # longest wait for a task before the loop looks again [s]


def default_workers() -> int:
    """One single-threaded worker process per core the process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


@dataclass
class Progress:
    """done / failed / running / queued and an ETA, on one line of stderr."""

    total: int
    stream: TextIO = sys.stderr
    enabled: bool = True
    done: int = 0
    failed: int = 0
    skipped: int = 0
    started: float = field(default_factory=time.monotonic)
    _last: float = 0.0

    def finished(self, ok: bool, skipped: bool = False) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        self.skipped += 1 if skipped else 0

    def line(self, running: int) -> str:
        executed = self.done - self.skipped
        elapsed = time.monotonic() - self.started
        remaining = self.total - self.done
        rate = executed / elapsed * 60.0 if executed and elapsed > 0 else None
        eta = f'{remaining / rate:.1f} min' if rate else 'unknown'
        queued = max(0, remaining - running)
        speed = f'{rate:.1f} runs/min' if rate else '- runs/min'
        return (f'campaign: {self.done}/{self.total} done ({self.skipped} skipped), {self.failed} failed, '
                f'{running} running, {queued} queued, {speed}, ETA {eta}')

    def _tty(self) -> bool:
        return getattr(self.stream, 'isatty', lambda: False)()

    def due(self) -> bool:
        """Whether a line is to be shown now (so that the running count is asked only then)."""
        interval = TTY_INTERVAL_S if self._tty() else PROGRESS_INTERVAL_S
        return self.enabled and time.monotonic() - self._last >= interval

    def show(self, running: int, force: bool = False) -> None:
        if not self.enabled or not (force or self.due()):
            return
        tty = self._tty()
        self._last = time.monotonic()
        end = '\n' if force or not tty else ''
        self.stream.write(('\r\033[K' if tty else '') + self.line(running) + end)
        self.stream.flush()


def run_serial(jobs: list[dict], on_record: Callable[[dict], None], progress: Progress) -> None:
    """Every job here, one after another (no Dask): the baseline the benchmark compares with."""
    for job in jobs:
        progress.show(running=1)
        on_record(run_one(job))
        progress.show(running=0)


def _failed_record(job: dict, reason: str) -> dict:
    from .plan import RunSpec
    from .task import record
    spec = RunSpec(job['seed'], tuple(tuple(p) for p in job['swept']), job['name'])
    return record(spec, None, reason, None, None)


def _running(client, keys: set) -> int:
    """How many of our tasks are running now: those the workers are processing, at most one per
    worker thread (the scheduler also hands a worker a task to queue behind the running one)."""
    try:
        processing = client.processing()
        threads = {w: info.get('nthreads', 1) for w, info in client.scheduler_info()['workers'].items()}
    except Exception:       # a scheduler that went away: the futures will say so
        return 0
    return sum(min(threads.get(worker, 1), sum(1 for key in keys_of if key in keys))
               for worker, keys_of in processing.items())


def run_dask(client, jobs: list[dict], on_record: Callable[[dict], None], progress: Progress,
             retries: int = 2, task: Callable[[dict], dict] = run_one) -> None:
    """Submit ``task(job)`` for every job to the cluster behind ``client``; resubmit a failed task
    up to ``retries`` times; every job ends in ``on_record`` (ok, failed run, or failed task with the
    reason). ``task`` is :func:`run_one` but for the engine's own tests."""
    from distributed import wait
    tries: dict[str, int] = {}
    pending = {}

    def submit(job: dict):
        return client.submit(task, job, pure=False, key=f"campaign-run-{job['name']}-{os.urandom(4).hex()}")

    for job in jobs:
        pending[submit(job)] = job
        tries[job['name']] = 1
    while pending:
        if progress.due():
            progress.show(running=_running(client, {f.key for f in pending}))
        try:
            wait(list(pending), timeout=WAIT_S, return_when='FIRST_COMPLETED')
        except TimeoutError:       # nothing finished within WAIT_S: show progress, wait again
            continue
        for future in [f for f in pending if f.done()]:
            job = pending.pop(future)
            outcome = _collect(future)
            if isinstance(outcome, dict):
                on_record(outcome)
            elif tries[job['name']] <= retries:
                tries[job['name']] += 1
                print(f"campaign: run {job['name']}: task lost ({outcome}); retry "
                      f"{tries[job['name']] - 1} of {retries}", file=progress.stream, flush=True)
                pending[submit(job)] = job
            else:
                on_record(_failed_record(job, f"task failed {tries[job['name']]} times, last: {outcome}"))


def _collect(future) -> dict | str:
    """The record a finished task returned, or a one-line reason why the task failed."""
    try:
        return future.result()
    except BaseException as exc:      # KilledWorker, CancelledError, an exception in run_one
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else ''
        return f'{type(exc).__name__}: {text}'[:300]


def local_cluster(workers: int):
    """An embedded LocalCluster: ``workers`` processes of one thread each, no dashboard.

    The scheduler serves its HTTP routes (health, metrics) even without a dashboard, by default
    on port 8787; on a free port of the loopback instead, so that two campaigns at once (or a
    Dask dashboard already open) do not meet there ("Port 8787 is already in use")."""
    from distributed import LocalCluster
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                        dashboard_address=None, silence_logs=logging.ERROR,
                        scheduler_kwargs={'dashboard_address': '127.0.0.1:0'})


def client_for(workers: int | None, scheduler: str | None):
    """(client, cluster or None): a client of the given scheduler (unchanged), else of a new
    LocalCluster sized ``workers`` (default: one per core)."""
    from distributed import Client
    if scheduler:
        return Client(scheduler, timeout='30s'), None
    cluster = local_cluster(workers or default_workers())
    return Client(cluster), cluster


def execute(jobs: Iterable[dict], on_record: Callable[[dict], None], progress: Progress,
            workers: int | None = None, scheduler: str | None = None, serial: bool = False,
            retries: int = 2) -> dict:
    """Run the jobs; returns how they ran (engine, workers, scheduler address)."""
    jobs = list(jobs)
    if serial:
        run_serial(jobs, on_record, progress)
        return {'engine': 'serial', 'workers': 1, 'scheduler': None, 'cluster_startup_s': 0.0}
    started = time.monotonic()
    client, cluster = client_for(workers, scheduler)
    try:
        info = client.scheduler_info()
        n_workers = len(info.get('workers', {}))
        startup_s = time.monotonic() - started     # the cluster's start (or connection), not the runs'
        if jobs:
            run_dask(client, jobs, on_record, progress, retries=retries)
        return {'engine': 'dask', 'workers': n_workers, 'scheduler': scheduler or 'LocalCluster',
                'scheduler_address': client.scheduler.address, 'cluster_startup_s': startup_s}
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
