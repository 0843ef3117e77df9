"""Shared fixtures: every test that talks ROS gets a domain id of its own (see gnc_sim.domain)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from gnc_sim.domain import acquire_domain

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def ros_domain(monkeypatch):
    """A leased ROS_DOMAIN_ID with localhost discovery, exported to this process and children."""
    with acquire_domain() as lease:
        for key, value in lease.env({}).items():
            monkeypatch.setenv(key, value)
        monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
        yield lease


@pytest.fixture
def ros_env(ros_domain):
    """Environment dict for subprocesses of a test (this process's env plus the domain)."""
    return ros_domain.env(dict(os.environ))


@pytest.fixture(scope='module')
def ros_domain_factory():
    """For module-scoped fixtures: ``with ros_domain_factory() as lease: ... lease.env()``."""
    return acquire_domain


def pytest_collection_modifyitems(config, items):
    """``./gnc test`` (pytest-xdist, ``--dist loadfile --no-loadscope-reorder``) hands out whole
    files in the order of this list: first the files marked ``heavy`` (minutes of CPU), so that
    they run beside the rest instead of last, then the others by their number of tests, most first
    (xdist's own reordering, which ``--no-loadscope-reorder`` turns off so that this order holds).
    ``--dist loadgroup`` would be finer, but under pytest 9.2 it ignores the groups
    (pytest-dev/pytest-xdist#1386)."""
    files: dict[str, list] = {}
    for item in items:
        files.setdefault(item.nodeid.split('::', 1)[0], []).append(item)
    order = sorted(files.values(), key=lambda tests: (not any(t.get_closest_marker('heavy') for t in tests),
                                                       -len(tests)))
    items[:] = [item for tests in order for item in tests]
