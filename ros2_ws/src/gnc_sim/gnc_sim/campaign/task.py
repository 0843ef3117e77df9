"""One campaign run, as a Dask task or in this process: ``./gnc run`` as a subprocess, then its record.

The run goes first into an attempt folder of its own, ``DIR/runs/.<name>.attempt-<id>``, and is
renamed to ``DIR/runs/<name>`` only once the orchestrator has exited: a worker that died mid-run
(its orchestrator gets SIGTERM through PR_SET_PDEATHSIG and stops its nodes) leaves an attempt
folder, never a half-written run folder, and the retry on another worker cannot collide with a
dying orchestrator still writing. Attempts left over are moved to ``DIR/attempts/`` by the next
attempt of the same run, and counted in its record.
"""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import signal
import socket
import subprocess
import time
import uuid
from pathlib import Path

from gnc_sim.orchestrator.results import FINISHED

from .plan import RunSpec, run_command

RUN_LOG = 'campaign-run.log'        # the orchestrator's stdout + stderr, in the run folder
RUN_SPEC = 'campaign-run.json'      # the command and the run's spec, for resuming
ATTEMPTS_DIR = 'attempts'
STOP_GRACE_S = 15.0                 # after a timeout: SIGTERM, then this long before SIGKILL [s]
MAX_STRING_FIGURE = 40              # longer strings are not 'scalar figures' (results.key_figures)
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """preexec_fn: SIGTERM to the orchestrator when the process (thread) that started it dies, so a
    killed Dask worker does not leave a graph running (the orchestrator then stops its nodes)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass   # not Linux: the run's own stall timeouts still end an orphan


def scalar_figures(figures: dict | None) -> dict:
    """Numbers, booleans and short strings of a run's figures (what campaign.json keeps)."""
    return {k: v for k, v in (figures or {}).items()
            if v is None or isinstance(v, (bool, int, float))
            or (isinstance(v, str) and len(v) <= MAX_STRING_FIGURE)}


def run_dir(campaign_dir: Path, name: str) -> Path:
    return Path(campaign_dir) / 'runs' / name


def read_results(folder: Path) -> dict | None:
    """results.json of a run folder, or None if missing or unreadable."""
    try:
        return json.loads((folder / 'results.json').read_text())
    except (OSError, ValueError):
        return None


def _set_aside(folder: Path, campaign_dir: Path, label: str) -> None:
    """Move an earlier attempt out of runs/ (kept, not deleted: every finished run stays on disk)."""
    target_root = Path(campaign_dir) / ATTEMPTS_DIR
    target_root.mkdir(parents=True, exist_ok=True)
    target = target_root / f'{label}-{time.strftime("%Y%m%dT%H%M%S")}-{uuid.uuid4().hex[:6]}'
    shutil.move(str(folder), str(target))


def _stale_attempts(campaign_dir: Path, name: str) -> list[Path]:
    return sorted((Path(campaign_dir) / 'runs').glob(f'.{name}.attempt-*'))


def _execute(command: list[str], timeout_s: float | None) -> tuple[int, str, bool]:
    """Run the orchestrator; (exit code, its output, timed out?). On a timeout it is stopped
    gently (SIGTERM: it stops its nodes and writes results.json), then killed."""
    kwargs = dict(stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, preexec_fn=_die_with_parent)
    if timeout_s is None:
        proc = subprocess.run(command, **kwargs)      # subprocess.run: a test may stand in for it
        return proc.returncode, getattr(proc, 'stdout', None) or '', False
    with subprocess.Popen(command, **kwargs) as proc:
        try:
            output, _ = proc.communicate(timeout=timeout_s)
            return proc.returncode, output or '', False
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGTERM)
            try:
                output, _ = proc.communicate(timeout=STOP_GRACE_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                output, _ = proc.communicate()
            return proc.returncode, output or '', True


def health_warnings(results: dict) -> dict[str, dict[str, int]]:
    """node -> {kind: count} of the warning counts of a run's results.json (empty if none)."""
    return {node: dict(entry.get('warnings') or {}) for node, entry in (results.get('health') or {}).items()
            if entry.get('warnings')}


def failure_reason(results: dict | None, exit_code: int, output: str, timed_out: bool,
                   timeout_s: float | None) -> str | None:
    """None for an ok run, else one sentence saying why it failed."""
    if timed_out:
        return f'timed out after {timeout_s:g} s wall (--run-timeout); stopped'
    if results is None:
        tail = [line for line in output.strip().splitlines() if line.strip()][-1:] or ['no output']
        return f'no results.json (orchestrator exit code {exit_code}): {tail[0]}'
    if results.get('status') in FINISHED and exit_code == 0:
        return None
    failure = results.get('failure') or {}
    return failure.get('reason') or f"status {results.get('status')!r}, exit code {exit_code}"


def run_one(job: dict) -> dict:
    """Run one campaign run (``job``: scenario, campaign_dir, seed, swept, name, fixed, in_process,
    timeout_s) and return its record for campaign.json."""
    start = time.monotonic()
    campaign_dir = Path(job['campaign_dir'])
    spec = RunSpec(job['seed'], tuple(tuple(p) for p in job['swept']), job['name'])
    stale = _stale_attempts(campaign_dir, spec.name)
    for folder in stale:
        _set_aside(folder, campaign_dir, f'{spec.name}-interrupted')
    attempt = campaign_dir / 'runs' / f'.{spec.name}.attempt-{uuid.uuid4().hex[:8]}'
    attempt.parent.mkdir(parents=True, exist_ok=True)
    command = run_command(job['scenario'], spec, job['fixed'], str(attempt), job.get('in_process', False))
    process_start = time.monotonic()
    exit_code, output, timed_out = _execute(command, job.get('timeout_s'))
    process_s = time.monotonic() - process_start
    attempt.mkdir(parents=True, exist_ok=True)       # the orchestrator may have refused before creating it
    (attempt / RUN_LOG).write_text(output)
    (attempt / RUN_SPEC).write_text(json.dumps({'command': command, **job_identity(job)}, indent=2) + '\n')
    final = run_dir(campaign_dir, spec.name)
    if final.exists():
        _set_aside(final, campaign_dir, f'{spec.name}-previous')
    attempt.rename(final)
    results = read_results(final)
    reason = failure_reason(results, exit_code, output, timed_out, job.get('timeout_s'))
    return record(spec, results, reason, exit_code, time.monotonic() - start,
                  interrupted_attempts=len(stale), process_wall_s=process_s)


def job_identity(job: dict) -> dict:
    """What makes a run this run (compared when a campaign resumes into the same folder)."""
    return {'scenario': job['scenario'], 'seed': job['seed'], 'swept': [list(p) for p in job['swept']],
            'fixed': list(job['fixed']), 'in_process': bool(job.get('in_process', False))}


def record(spec: RunSpec, results: dict | None, reason: str | None, exit_code: int | None,
           wall_s: float | None, interrupted_attempts: int = 0, skipped: bool = False,
           process_wall_s: float | None = None) -> dict:
    """One entry of campaign.json's ``runs``."""
    results = results or {}
    return {
        'name': spec.name, 'seed': spec.seed, 'swept': spec.swept_values(),
        'combination': spec.combination(),
        'status': (results.get('status') if results.get('status') in FINISHED else 'ok')
        if reason is None else 'failed', 'failure_reason': reason,
        'health_warnings': health_warnings(results),
        'exit_code': exit_code, 'figures': scalar_figures(results.get('figures')),
        'summary_figures': list((results.get('summary') or {}).keys()),
        'wall_time_s': wall_s, 'process_wall_time_s': process_wall_s, 'run_wall_time_s': results.get('wall_time_s'),
        'skipped': skipped, 'interrupted_attempts': interrupted_attempts,
        'host': socket.gethostname(), 'pid': os.getpid(),
    }


def finished_ok(campaign_dir: Path, job: dict) -> dict | None:
    """The record of a run already on disk with status ok and the same identity, else None."""
    folder = run_dir(campaign_dir, job['name'])
    results = read_results(folder)
    if not results or results.get('status') not in FINISHED or results.get('exit_code', 0) != 0:
        return None
    try:
        saved = json.loads((folder / RUN_SPEC).read_text())
    except (OSError, ValueError):
        return None
    if {k: saved.get(k) for k in job_identity(job)} != job_identity(job):
        return None
    spec = RunSpec(job['seed'], tuple(tuple(p) for p in job['swept']), job['name'])
    return record(spec, results, None, results.get('exit_code', 0), None, skipped=True)
