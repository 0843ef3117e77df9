"""Campaigns (gnc_sim.campaign, ``./gnc campaign``): real graph runs on a real Dask cluster.

- a campaign run is exactly the single ``./gnc run`` of the same seed and overrides (CSVs byte for
  byte, figures equal); a node that fails is listed with its reason; rerunning into the same folder
  skips the runs that are ok and runs the failed ones again;
- ``--scheduler``: a ``dask scheduler`` and ``dask worker`` processes started here on 127.0.0.1;
  a worker killed mid-run loses only that run, which ends ok (rescheduled) or is listed failed
  with a reason, never missing;
- the plan (seeds, sweeps, folder names) and the statistics, without ROS.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gnc_sim.campaign import plan, report
from gnc_sim.campaign.plan import PlanError

REPO = Path(__file__).resolve().parent.parent
SHORT = ['--set', 'sim_clock.end_s=3.0']


def campaign(args: list[str], env=None, timeout: float = 400) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'gnc_sim.campaign', *args], env=env, capture_output=True,
                          text=True, timeout=timeout)


def csvs(folder: Path) -> dict[str, bytes]:
    """The reproducible CSVs of a run folder (wall/ excluded: wall-clock quantities)."""
    return {p.name: p.read_bytes() for p in folder.glob('*.csv')}


# --- the plan and the statistics (no ROS) -------------------------------------------------------

def test_seed_specs():
    assert plan.parse_seeds('1-3,10,2,20-21') == [1, 2, 3, 10, 20, 21]
    assert plan.parse_seeds('7') == [7] and len(plan.parse_seeds('1-1000')) == 1000
    for bad in ('3-1', 'a', '1,,2', '-2'):
        with pytest.raises(PlanError):
            plan.parse_seeds(bad)


def test_sweeps_keep_yaml_values_and_make_a_grid():
    lists = plan.parse_sweep('plant.field_body_t=[1.0e-5, 0.0, 0.0],[0.0, 2.0e-5, 0.0]')
    assert lists.texts == ('[1.0e-5, 0.0, 0.0]', '[0.0, 2.0e-5, 0.0]') and lists.values[1] == [0.0, 2.0e-5, 0.0]
    gains = plan.parse_sweep('controller.gain=1.0e-4,2.0e-4')
    runs = plan.plan([1, 2], [gains, plan.parse_sweep('guidance.process_model=paper,first_order')])
    assert len(runs) == 8 and len({r.name for r in runs}) == 8
    assert runs[0].name == '1-1.0e-4-paper' and runs[0].overrides(['a.b=1'])[-1] == 'guidance.process_model=paper'
    assert runs[0].overrides(['a.b=1'])[0] == 'a.b=1'          # fixed first, the swept value wins
    assert plan.plan([None], [])[0].name == 'default'
    for bad in ('controller.gain', 'gain=1,2', 'controller.gain=1,1', 'controller.gain=[1,'):
        with pytest.raises(PlanError):
            plan.parse_sweep(bad)


def test_statistics_and_tail_percentiles():
    small = report.statistics(list(range(99)))
    assert small['count'] == 99 and 'p1' not in small and small['median'] == 49.0 and small['max'] == 98.0
    large = report.statistics([float(v) for v in range(1, 101)])
    assert large['count'] == 100 and large['p1'] == pytest.approx(1.99) and large['p99'] == pytest.approx(99.01)
    assert large['p5'] == pytest.approx(5.95) and large['min'] == 1.0


def test_summary_counts_only_ok_runs_per_combination():
    def run(name, gain, status, value):
        return {'name': name, 'seed': 1, 'swept': {'c.gain': gain}, 'combination': f'c.gain={gain}',
                'status': status, 'failure_reason': None if status == 'ok' else 'crashed',
                'figures': {'x': value, 'flag': True}, 'summary_figures': ['x'], 'skipped': False}
    runs = [run('a', 1, 'ok', 1.0), run('b', 1, 'ok', 3.0), run('c', 2, 'failed', 100.0), run('d', 2, 'ok', None)]
    document = report.build({'scenario': 's', 'sweeps': [{'key': 'c.gain'}]}, runs)
    assert document['summary']['c.gain=1']['figures']['x'] == {'count': 2, 'median': 2.0, 'p5': 1.1, 'p95': 2.9,
                                                               'min': 1.0, 'max': 3.0}
    assert document['summary']['c.gain=2']['figures'] == {} and document['summary']['c.gain=2']['failed'] == 1
    assert document['counts']['failed'] == 1 and document['failed'][0]['reason'] == 'crashed'
    assert document['key_figures'] == ['x'] and '| c.gain=1 | 2 / 2 | 2 | 2 |' in report.markdown(document)


def test_bad_scenario_override_starts_nothing(tmp_path):
    proc = campaign(['demo', '--seeds', '1-2', '--sweep', 'nosuchnode.gain=1,2', '--out', str(tmp_path / 'c')])
    assert proc.returncode == 2 and 'nosuchnode' in proc.stderr and not (tmp_path / 'c').exists()


# --- real graph runs on a real LocalCluster ------------------------------------------------------

@pytest.mark.ros
def test_campaign_runs_are_the_single_runs_and_resume(tmp_path, ros_env):
    """2 gains x 2 plant crash times (off, or a crash at 0.2 s: a failed run by design) at seed 3,
    2 workers. (A value the plant refuses, such as a negative inertia, is refused before anything
    starts: test_scenario_check.py.)"""
    out = tmp_path / 'c'
    args = ['demo', '--seeds', '3', '--sweep', 'controller.gain=1.0e-4,2.0e-4', '--sweep',
            'plant.fault_crash_at_s=-1.0,0.2', *SHORT, '--out', str(out), '--workers', '2']
    first = campaign(args, env=ros_env)
    assert first.returncode == 1, first.stderr[-3000:]        # the crashing plant fails, by design
    document = json.loads((out / 'campaign.json').read_text())
    runs = {r['name']: r for r in document['runs']}
    assert sorted(runs) == ['3-1.0e-4--1.0', '3-1.0e-4-0.2', '3-2.0e-4--1.0', '3-2.0e-4-0.2']
    assert document['counts'] == {'planned': 4, 'finished': 4, 'ok': 2, 'ok_with_warnings': 0, 'failed': 2,
                                  'skipped': 0}
    assert document['complete'] is True
    bad = runs['3-2.0e-4-0.2']
    assert bad['status'] == 'failed' and 'plant' in bad['failure_reason']
    assert document['engine'] == 'dask' and document['workers'] == 2
    assert document['summary']['controller.gain=2.0e-4, plant.fault_crash_at_s=-1.0']['figures']['final_rate_radps']['count'] == 1
    assert 'final_rate_radps' in (out / 'campaign.md').read_text()
    assert (out / 'plots' / 'final_rate_radps-vs-controller.gain.png').read_bytes()[:4] == b'\x89PNG'
    assert 'campaign:' in first.stderr and 'ETA' in first.stderr
    # the same run alone: ./gnc run with the same seed and overrides
    single = tmp_path / 'single'
    proc = subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', 'demo', '--seed', '3', *SHORT,
                           '--set', 'controller.gain=2.0e-4', '--set', 'plant.fault_crash_at_s=-1.0', '--out',
                           str(single), '--no-progress'], env=ros_env, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-2000:]
    ran = out / 'runs' / '3-2.0e-4--1.0'
    assert csvs(ran) == csvs(single) and len(csvs(single)) == 2
    single_figures = json.loads((single / 'results.json').read_text())['figures']
    assert json.loads((ran / 'results.json').read_text())['figures'] == single_figures
    assert runs['3-2.0e-4--1.0']['figures']['final_rate_radps'] == single_figures['final_rate_radps']
    assert csvs(out / 'runs' / '3-1.0e-4--1.0') != csvs(single)          # the sweep did reach the node
    # resume: the ok runs are skipped (their folders untouched), the failed ones run again
    stamp = (ran / 'results.json').stat().st_mtime_ns
    again = campaign(args, env=ros_env)
    assert again.returncode == 1, again.stderr[-3000:]
    resumed = json.loads((out / 'campaign.json').read_text())
    assert resumed['counts']['skipped'] == 2 and resumed['executed'] == 2 and resumed['counts']['ok'] == 2
    assert (ran / 'results.json').stat().st_mtime_ns == stamp
    assert len(list((out / 'attempts').glob('3-2.0e-4-0.2-previous-*'))) == 1   # the first failure, kept


# --- an existing Dask cluster, and a worker killed mid-run -------------------------------------

def _start(command: list[str], env, log: Path) -> subprocess.Popen:
    handle = open(log, 'w')
    return subprocess.Popen(command, env=env, stdout=handle, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    """Stop a process group this test started: SIGTERM, then SIGKILL."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)


def _wait_for(condition, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f'timed out waiting for {what}')


def _victim(out: Path, client) -> tuple[str, str] | None:
    """(run name, worker address) of a run whose graph is up (its attempt folder has run.env) and
    whose task a worker is processing now, if any."""
    processing = client.processing()
    for folder in (out / 'runs').glob('.*.attempt-*'):
        name = folder.name[1:].split('.attempt-')[0]
        for address, keys in processing.items():
            if (folder / 'run.env').exists() and any(f'-run-{name}-' in key for key in keys):
                return name, address
    return None


@pytest.mark.ros
def test_external_scheduler_and_a_worker_killed_mid_run(tmp_path, ros_env):
    from distributed import Client
    dask_cli = Path(sys.executable).parent / 'dask'
    scheduler_file = tmp_path / 'scheduler.json'
    scheduler = _start([str(dask_cli), 'scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
                        '--scheduler-file', str(scheduler_file)], ros_env, tmp_path / 'scheduler.log')
    workers = client = run = None
    try:
        _wait_for(scheduler_file.exists, 60, 'the scheduler file')
        workers = _start([str(dask_cli), 'worker', '--scheduler-file', str(scheduler_file), '--nworkers', '2',
                          '--nthreads', '1', '--host', '127.0.0.1', '--no-dashboard'], ros_env,
                         tmp_path / 'workers.log')
        client = Client(scheduler_file=str(scheduler_file), timeout='60s')
        client.wait_for_workers(2, timeout=120)
        address = client.scheduler.address
        out = tmp_path / 'c'
        run = subprocess.Popen([sys.executable, '-m', 'gnc_sim.campaign', 'demo', '--seeds', '1-4',
                                '--set', 'sim_clock.end_s=12.0', '--scheduler', address, '--out', str(out)],
                               env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        pids = client.run(os.getpid)                          # worker address -> its process id
        victim, doomed = _wait_for(lambda: _victim(out, client), 180, 'a run with its graph up')
        os.kill(pids[doomed], signal.SIGKILL)                 # the worker process, mid-run
        stdout, stderr = run.communicate(timeout=400)
        assert run.returncode in (0, 1), stderr[-3000:]
        document = json.loads((out / 'campaign.json').read_text())
        assert document['scheduler'] == address and document['counts']['finished'] == 4
        names = sorted(r['name'] for r in document['runs'])
        assert names == ['1', '2', '3', '4']                 # none dropped
        for record in document['runs']:
            assert record['status'] == 'ok' or record['failure_reason'], record
        killed = next(r for r in document['runs'] if r['name'] == victim)
        # its first attempt was interrupted and kept aside; the run itself ended ok or says why not
        assert killed['interrupted_attempts'] >= 1 or killed['status'] == 'failed', killed
        assert list((out / 'attempts').glob(f'{victim}-interrupted-*')) or killed['status'] == 'failed'
    finally:
        if run is not None and run.poll() is None:
            run.kill()
            run.communicate()
        if client is not None:
            client.close()
        if workers is not None:
            _stop(workers)
        _stop(scheduler)
