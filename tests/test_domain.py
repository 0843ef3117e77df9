"""ROS domain leases (gnc_sim.domain): exclusive across processes, least recently used first."""

from __future__ import annotations

import subprocess
import sys

import pytest

from gnc_sim import domain


@pytest.fixture
def locks(tmp_path, monkeypatch):
    monkeypatch.setattr(domain, 'LOCK_DIR', tmp_path)
    monkeypatch.setattr(domain, 'DOMAIN_RANGE', range(1, 4))
    return tmp_path


def test_a_released_id_is_not_handed_out_again_while_others_were_left_alone_longer(locks):
    with domain.acquire_domain() as first:
        with domain.acquire_domain() as second:
            assert (first.domain_id, second.domain_id) == (1, 2)
    # 1 and 2 were just used; 3 never: it comes next, then the older of the two.
    with domain.acquire_domain() as third:
        assert third.domain_id == 3
        with domain.acquire_domain() as fourth:
            assert fourth.domain_id == 1


def test_a_lease_held_by_another_process_is_skipped_and_all_taken_is_an_error(locks):
    holder = subprocess.Popen(
        [sys.executable, '-c', 'import fcntl, sys; h = open(sys.argv[1], "a"); '
         'fcntl.flock(h, fcntl.LOCK_EX); print("held", flush=True); sys.stdin.read()',
         str(locks / '1.lock')], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == 'held\n'
        with domain.acquire_domain() as a, domain.acquire_domain() as b:
            assert {a.domain_id, b.domain_id} == {2, 3}
            with pytest.raises(RuntimeError, match='no free ROS domain id in 1..3'):
                domain.acquire_domain()
    finally:
        holder.stdin.close()
        holder.wait(timeout=10)
    with domain.acquire_domain() as again:   # the holder exited: its id is free again
        assert again.domain_id == 1
