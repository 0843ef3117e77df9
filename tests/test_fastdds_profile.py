"""The Fast DDS profile (gnc_sim.fastdds_profile): the workspace file, the run's own, and what
it does for a delivered publish between two real processes."""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

from gnc_sim import fastdds_profile
from gnc_sim.orchestrator import load_scenario, rundir

REPO = Path(__file__).resolve().parent.parent
DELIVERY = Path(__file__).resolve().parent / 'support' / 'delivery.py'


def test_the_workspace_file_is_the_generated_profile_of_the_default_topics():
    """tools/fastdds-discovery.xml (env.sh's default) is what the code writes: one text, never two."""
    text = (REPO / 'tools' / 'fastdds-discovery.xml').read_text()
    assert text == fastdds_profile.profile_xml(fastdds_profile.DEFAULT_DELIVERED_TOPICS)


def test_every_shipped_scenario_delivers_only_topics_the_workspace_file_covers():
    assert load_scenario('mission').delivered_topics == ('/mission/phase', '/servicer/impulse_command')
    assert load_scenario('rendezvous-best').delivered_topics == ('/servicer/impulse_command',)
    assert load_scenario('demo').delivered_topics == ()
    for path in sorted((REPO / 'scenarios').glob('*.yaml')):
        assert set(load_scenario(str(path)).delivered_topics) <= set(fastdds_profile.DEFAULT_DELIVERED_TOPICS), path


def test_a_renamed_servicer_gets_its_command_topic_in_the_runs_profile(tmp_path, monkeypatch):
    spec = load_scenario('rendezvous', overrides=['guidance.servicer_name=chaser'])
    assert spec.delivered_topics == ('/chaser/impulse_command',)
    monkeypatch.setenv('GNC_ROOT', str(REPO))
    monkeypatch.setenv(rundir.PROFILES_ENV, str(REPO / 'tools' / 'fastdds-discovery.xml'))   # env.sh's
    rundir.create(spec, tmp_path / 'run')
    text = (tmp_path / 'run' / 'fastdds.xml').read_text()
    assert text == fastdds_profile.profile_xml(['/chaser/impulse_command'])
    assert '<data_writer profile_name="/chaser/impulse_command">' in text and '/servicer/' not in text
    # a profile of the user's own is left in force: no run profile
    own = tmp_path / 'mine.xml'
    own.write_text(text)
    monkeypatch.setenv(rundir.PROFILES_ENV, str(own))
    rundir.create(spec, tmp_path / 'run2')
    assert not (tmp_path / 'run2' / 'fastdds.xml').exists()


def test_a_topic_name_must_be_fully_qualified():
    with pytest.raises(ValueError, match="fully qualified name, got 'chaser/impulse_command'"):
        fastdds_profile.profile_xml(['chaser/impulse_command'])


def _delivery_ms(env: dict, topic: str, n: int = 5) -> list[float]:
    """Each wait of n delivered publishes on ``topic`` from one process to a reader in another."""
    reader = subprocess.Popen([sys.executable, str(DELIVERY), 'reader', topic], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert reader.stdout.readline().strip() == 'ready', reader.stderr.read()
        writer = subprocess.run([sys.executable, str(DELIVERY), 'writer', topic, str(n)], env=env,
                                capture_output=True, text=True, timeout=120)
        assert writer.returncode == 0, writer.stderr[-2000:]
        assert 'rror' not in writer.stderr, writer.stderr[-2000:]     # Fast DDS parsed the profile
        return [float(line) for line in writer.stdout.split()]
    finally:
        reader.terminate()
        reader.wait(timeout=20)


@pytest.mark.ros
def test_the_profile_delivers_a_renamed_servicers_command_in_milliseconds(tmp_path, ros_env):
    """The run's profile for a servicer named 'chaser': a delivered publish on its command topic
    waits ~10 ms (the writer's 10 ms heartbeat asks the reader to acknowledge); the same topic
    under the workspace file, which names only '/servicer/impulse_command', waits for Fast DDS's
    3 s heartbeat. Medians of 5, two processes. Bounds: 0.5 s against 1 s, far from both (measured
    here: ~10 ms and ~2,900 ms)."""
    profile = tmp_path / 'fastdds.xml'
    profile.write_text(fastdds_profile.profile_xml(['/chaser/impulse_command']))
    fast = _delivery_ms(dict(ros_env, **{rundir.PROFILES_ENV: str(profile)}), '/chaser/impulse_command')
    slow = _delivery_ms(dict(ros_env, **{rundir.PROFILES_ENV: str(REPO / 'tools' / 'fastdds-discovery.xml')}),
                        '/chaser/impulse_command', n=2)
    assert statistics.median(fast) < 500.0 and statistics.median(slow) > 1000.0, (fast, slow)
    assert os.environ.get(rundir.PROFILES_ENV) != str(profile)     # (this process left unchanged)
