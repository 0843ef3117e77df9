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
