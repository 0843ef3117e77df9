"""The set-up step is idempotent: a second run reinstalls nothing and rebuilds nothing."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

from conftest import REPO


def load_bootstrap():
    spec = importlib.util.spec_from_file_location('bootstrap', REPO / 'tools' / 'bootstrap.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_second_setup_run_does_nothing():
    # The test session itself was set up by ./gnc test, so this run must find nothing to do.
    result = subprocess.run([sys.executable, str(REPO / 'tools' / 'bootstrap.py')],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert 'installing' not in result.stderr and 'building' not in result.stderr, result.stderr


def test_only_changed_or_missing_packages_are_rebuilt():
    bootstrap = load_bootstrap()
    old = {'gnc_msgs': 'a', 'gnc_sim': 'b', 'orbit_plant': 'c'}
    new = {'gnc_msgs': 'a', 'gnc_sim': 'B', 'orbit_plant': 'c', 'detumble_ctrl': 'd'}
    installed = {'gnc_msgs', 'gnc_sim', 'orbit_plant'}
    assert bootstrap.changed_packages(old, new, installed.__contains__) == [
        'gnc_sim', 'detumble_ctrl']
    assert bootstrap.changed_packages(new, new, lambda name: True) == []
    assert bootstrap.changed_packages(new, new, lambda name: name != 'orbit_plant') == [
        'orbit_plant']


def test_package_hash_sees_content_changes(tmp_path):
    bootstrap = load_bootstrap()
    (tmp_path / 'a.py').write_text('x = 1\n')
    first = bootstrap.package_hash(tmp_path)
    (tmp_path / '__pycache__').mkdir()
    (tmp_path / '__pycache__' / 'a.cpython-311.pyc').write_bytes(b'junk')
    assert bootstrap.package_hash(tmp_path) == first  # byte-code is not a source change
    (tmp_path / 'a.py').write_text('x = 2\n')
    assert bootstrap.package_hash(tmp_path) != first
