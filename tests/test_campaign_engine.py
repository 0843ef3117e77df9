"""The campaign driver's resubmission (gnc_sim.campaign.engine.run_dask) on a real Dask cluster.

The scheduler is told to give up on a task after its first worker death (``allowed-failures: 0``),
so that the driver, not the scheduler, must resubmit it: a task whose worker process dies on the
first attempt ends ok on the second, with the retry said; a task whose worker dies every time is
listed failed after ``retries`` resubmissions, with the scheduler's reason; no job is ever missing.
No ROS here: the task is a plain function whose worker dies by ``os._exit``.
"""

from __future__ import annotations

import io
import os
import sys
from pathlib import Path

import cloudpickle
import pytest

from gnc_sim.campaign import engine

# The workers cannot import this test module: ship its functions by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])


def die_on_first_attempts(job: dict) -> dict:
    """Kill this worker process the first ``job['deaths']`` times it is called for the job (a marker
    file counts the attempts), then return an ok record."""
    marker = Path(job['marker'])
    attempts = int(marker.read_text()) if marker.exists() else 0
    marker.write_text(str(attempts + 1))
    if attempts < job['deaths']:
        os._exit(17)
    return {'name': job['name'], 'status': 'ok', 'attempts': attempts + 1}


def _job(tmp_path: Path, name: str, deaths: int) -> dict:
    return {'name': name, 'seed': 1, 'swept': [], 'marker': str(tmp_path / f'{name}.attempts'),
            'deaths': deaths}


@pytest.fixture(scope='module')
def client():
    import dask
    from distributed import Client
    with dask.config.set({'distributed.scheduler.allowed-failures': 0}):
        cluster = engine.local_cluster(1)
        dask_client = Client(cluster)
    yield dask_client
    dask_client.close()
    cluster.close()


def test_the_embedded_cluster_needs_no_fixed_port(client):
    """Port 8787 taken (another campaign, a dashboard): the scheduler's HTTP routes go to a free
    port of the loopback, with no "already in use" warning."""
    import socket
    import warnings
    with socket.socket() as taken:
        try:
            taken.bind(('127.0.0.1', 8787))
        except OSError:
            pass                       # already taken by someone else: the same situation
        taken.listen()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            cluster = engine.local_cluster(1)
            port = cluster.scheduler.http_server.port
            cluster.close()
    assert port != 8787 and not [w for w in caught if 'already in use' in str(w.message)], \
        [str(w.message) for w in caught]


def _drive(client, jobs: list[dict], retries: int) -> tuple[dict[str, dict], str]:
    records: dict[str, dict] = {}
    stream = io.StringIO()
    progress = engine.Progress(total=len(jobs), stream=stream, enabled=False)
    engine.run_dask(client, jobs, lambda rec: records.__setitem__(rec['name'], rec), progress,
                    retries=retries, task=die_on_first_attempts)
    return records, stream.getvalue()


def test_a_task_lost_with_its_worker_is_resubmitted_and_ends_ok(client, tmp_path):
    records, said = _drive(client, [_job(tmp_path, 'once', deaths=1)], retries=2)
    assert records['once']['status'] == 'ok'
    assert records['once']['attempts'] == 2                  # the driver's resubmission ran it
    assert 'run once: task lost (KilledWorker' in said and 'retry 1 of 2' in said, said


def test_a_task_that_always_loses_its_worker_is_listed_failed_with_the_reason(client, tmp_path):
    records, said = _drive(client, [_job(tmp_path, 'always', deaths=99)], retries=1)
    assert set(records) == {'always'}                         # not silently dropped
    failed = records['always']
    assert failed['status'] == 'failed'
    assert failed['failure_reason'].startswith('task failed 2 times, last: KilledWorker'), failed
    assert (tmp_path / 'always.attempts').read_text() == '2'  # first try + one resubmission
    assert 'retry 1 of 1' in said and 'retry 2 of 1' not in said, said
    # (one job at a time: a job queued on the dying worker is lost with it too, and would be retried)
    after, _ = _drive(client, [_job(tmp_path, 'fine', deaths=0)], retries=0)
    assert after['fine']['status'] == 'ok'                    # the restarted worker runs the next one
