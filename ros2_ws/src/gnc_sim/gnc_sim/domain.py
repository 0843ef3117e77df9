"""A ROS domain of one's own: parallel runs and tests on one host never see each other.

A run holds an exclusive ``flock`` on ``$TMPDIR/gnc-ros-domains/<id>.lock`` for as long as it
lives; the lock is released by the kernel when the holder exits, even on a crash, so no stale
reservation survives. Discovery is limited to localhost. The locks are shared by every process
of the host (test workers, other suites, runs), and a new lease takes the free id left alone
longest (see ``acquire_domain``).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

# Domain ids 1..100: 0 is the default everybody else uses; Fast DDS maps ids up to 232 to ports.
DOMAIN_RANGE = range(1, 101)
LOCK_DIR = Path(tempfile.gettempdir()) / 'gnc-ros-domains'


class DomainLease:
    """An exclusively held ROS_DOMAIN_ID; release() or garbage collection frees it."""

    def __init__(self, domain_id: int, handle) -> None:
        self.domain_id = domain_id
        self._handle = handle

    def env(self, base: dict[str, str] | None = None) -> dict[str, str]:
        """Environment for processes of this run: its domain, localhost-only discovery."""
        env = dict(os.environ if base is None else base)
        env['ROS_DOMAIN_ID'] = str(self.domain_id)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env.pop('ROS_LOCALHOST_ONLY', None)  # deprecated in Jazzy; the range above replaces it
        return env

    def release(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def __enter__(self) -> 'DomainLease':
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def acquire_domain() -> DomainLease:
    """Lease the free domain id used least recently; raises RuntimeError when all are taken.

    Each lease touches its lock file, so the next one goes to the id left alone longest: a
    domain just released still holds the discovery data of the participants that left it (a
    process killed outright stays in the others' graphs for its 20 s lease), which a run started
    at once on the same id would see (stale nodes in ``ros2 node list``, stale endpoints). Many
    processes lease at once (pytest-xdist workers, other suites on this host): the flock decides,
    and the loser of a race takes the next id.
    """
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    for domain_id in sorted(DOMAIN_RANGE, key=_last_leased):
        path = LOCK_DIR / f'{domain_id}.lock'
        handle = open(path, 'a')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        try:
            os.utime(path)          # leased now: the last id the next lease will pick
        except OSError:
            pass
        return DomainLease(domain_id, handle)
    raise RuntimeError(f'no free ROS domain id in {DOMAIN_RANGE.start}..{DOMAIN_RANGE.stop - 1} '
                       f'(locks in {LOCK_DIR})')


def _last_leased(domain_id: int) -> tuple[float, int]:
    """When the id was last leased (its lock file's mtime; never: 0), then the id."""
    try:
        return (LOCK_DIR / f'{domain_id}.lock').stat().st_mtime, domain_id
    except OSError:
        return 0.0, domain_id
