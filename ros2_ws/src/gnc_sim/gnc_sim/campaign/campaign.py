"""A campaign from end to end: plan, validate, skip what is done, execute, report.

Layout of ``DIR`` (docs/campaigns.md)::

    DIR/campaign.json            every run (seed, swept values, status, reason, scalar figures, wall
                                 time) and the statistics per figure and sweep value combination;
                                 rewritten while the campaign runs (``complete: false``, at most every
                                 PARTIAL_INTERVAL_S) so an overnight campaign can be read before it ends
    DIR/campaign.md              the key figures' tables (median, percentiles, worst per combination)
    DIR/plots/*.png              histogram per key figure; key figure versus each swept parameter
    DIR/runs/<seed>-<values>/    each run's own ./gnc run folder (results.json, CSVs, bag, logs),
                                 plus campaign-run.json (its command) and campaign-run.log (its output)
    DIR/attempts/                earlier attempts of runs that were run again (kept, not deleted)
"""

from __future__ import annotations

import datetime as dt
import json
import os
import sys
import time
from pathlib import Path
from typing import TextIO

from gnc_sim.orchestrator.results import FINISHED
from gnc_sim.orchestrator.scenario import load_scenario, resolve_path

from . import engine, report
from .plan import PlanError, Sweep, parse_sweep, plan
from .task import finished_ok

PARTIAL_INTERVAL_S = 10.0     # campaign.json is rewritten at most this often while runs finish [s]


def default_out(scenario_name: str) -> Path:
    stamp = dt.datetime.now(dt.timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    return Path(os.environ.get('GNC_ROOT') or Path.cwd()) / 'runs' / f'campaign-{scenario_name}-{stamp}'


def _validate(scenario_file: Path, runs, fixed: list[str], in_process: bool) -> None:
    """Every sweep combination's scenario must load (ScenarioError names the key) before any start."""
    checked = set()
    for spec in runs:
        if spec.swept not in checked:
            load_scenario(scenario_file, seed=spec.seed, in_process=in_process, overrides=spec.overrides(fixed))
            checked.add(spec.swept)


def _check_same_campaign(out: Path, scenario_file: Path, fixed: list[str], in_process: bool) -> None:
    """Resuming into a folder of another campaign would mix runs: refuse it."""
    existing = out / 'campaign.json'
    if not existing.exists():
        return
    try:
        old = json.loads(existing.read_text())
    except ValueError:
        return
    mine = {'scenario_file': str(scenario_file), 'fixed': list(fixed), 'in_process': in_process}
    theirs = {k: old.get(k) for k in mine}
    if theirs != mine:
        raise PlanError(f'--out {out}: holds another campaign ({theirs}); this one is {mine}')


def _jobs(scenario_file: Path, out: Path, runs, fixed, in_process, timeout_s) -> list[dict]:
    return [{'scenario': str(scenario_file), 'campaign_dir': str(out), 'seed': spec.seed,
             'swept': [list(p) for p in spec.swept], 'name': spec.name, 'fixed': list(fixed),
             'in_process': in_process, 'timeout_s': timeout_s} for spec in runs]


def run_campaign(scenario: str, seeds: list[int] | None = None, sweeps: list[str | Sweep] = (),
                 sets: list[str] = (), out: str | os.PathLike | None = None, workers: int | None = None,
                 scheduler: str | None = None, serial: bool = False, retries: int = 2,
                 in_process: bool = False, run_timeout_s: float | None = None, progress: bool = True,
                 make_plots: bool = True, stream: TextIO | None = None) -> dict:
    """Run a campaign (see the module docstring); returns campaign.json's document.

    Raises PlanError or ScenarioError (nothing started) for bad options or scenarios.
    """
    stream = stream or sys.stderr
    scenario_file = resolve_path(scenario)
    sweeps = [s if isinstance(s, Sweep) else parse_sweep(s) for s in sweeps]
    runs = plan(list(seeds) if seeds else [None], sweeps)
    fixed = list(sets)
    _validate(scenario_file, runs, fixed, in_process)
    out = Path(out) if out is not None else default_out(scenario_file.stem)
    _check_same_campaign(out, scenario_file, fixed, in_process)
    (out / 'runs').mkdir(parents=True, exist_ok=True)
    jobs = _jobs(scenario_file, out, runs, fixed, in_process, run_timeout_s)
    records: dict[str, dict] = {}
    meter = engine.Progress(total=len(jobs), stream=stream, enabled=progress)
    identity = {'scenario': scenario_file.stem, 'scenario_file': str(scenario_file), 'fixed': fixed,
                'in_process': in_process, 'seeds': [s for s in dict.fromkeys(r.seed for r in runs)],
                'sweeps': [{'key': s.key, 'values': list(s.values), 'texts': list(s.texts)} for s in sweeps],
                'planned': len(jobs)}
    last_partial = [time.monotonic()]

    def document_of(extra: dict) -> dict:
        return report.build({**identity, **extra}, [records[j['name']] for j in jobs if j['name'] in records])

    def on_record(rec: dict) -> None:
        records[rec['name']] = rec
        meter.finished(rec['status'] in FINISHED, skipped=rec.get('skipped', False))
        if rec['status'] not in FINISHED and progress:
            print(f"campaign: run {rec['name']} failed: {rec['failure_reason']}", file=stream, flush=True)
        elif rec['status'] == 'ok_with_warnings' and progress:
            print(f"campaign: run {rec['name']} finished with warnings: {rec.get('health_warnings')}",
                  file=stream, flush=True)
        if time.monotonic() - last_partial[0] >= PARTIAL_INTERVAL_S and len(records) < len(jobs):
            report.write_json(out / 'campaign.json', document_of({'complete': False}))
            last_partial[0] = time.monotonic()

    todo = []
    for job in jobs:              # resuming: a run already ok on disk is not run again
        done = finished_ok(out, job)
        if done:
            on_record(done)
        else:
            todo.append(job)
    started = time.monotonic()
    how = engine.execute(todo, on_record, meter, workers=workers, scheduler=scheduler, serial=serial,
                         retries=retries)
    meter.show(running=0, force=True)
    document = document_of({'complete': True, 'executed': len(todo), 'wall_time_s': time.monotonic() - started,
                            'finished_utc': dt.datetime.now(dt.timezone.utc).isoformat(timespec='seconds'),
                            **how})
    report.write_json(out / 'campaign.json', document)
    (out / 'campaign.md').write_text(report.markdown(document))
    if make_plots and document['key_figures']:
        report.plots(document, out / 'plots')
    print(f"campaign: {document['counts']['ok']} ok, {document['counts']['failed']} failed of "
          f"{len(jobs)}; {out / 'campaign.json'}", file=stream, flush=True)
    return document
