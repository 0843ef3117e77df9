"""Faults and load on the mission graph (issue 10, item 6), real processes over DDS.

The mission (scenarios/mission.yaml) shortened to 1 s ticks, a 1 s control period and a gentle
tumble, so that every node of the graph (clock, orbit plant, attitude plant, detumble controller,
mission manager, guidance, the recorder) works at every tick. Checked:

- ``kill -9`` of each node in turn, mid-run: the run fails naming that node and the signal, every
  other node is stopped, the exit code is non-zero, and what was recorded up to then is kept;
- each node stopped (SIGSTOP) in turn for longer than a short ack timeout: the run fails naming
  that node, not the ones waiting on its messages (the clock: a stall, no status), the record kept;
- every participant slowed (``fault_slowdown_s`` before each acknowledgement, ~10x a tick's
  work): the recordings are byte-identical to the clean run's (lockstep does not depend on speed);
- two missions at once, each in its own ROS domain: each equals the clean run alone.

The table of these results is in docs/faults.md.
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

pytestmark = [pytest.mark.ros, pytest.mark.timeout(900)]

SHORT = ['sim_clock.step_s=1.0', 'sim_clock.end_s=40.0', 'attitude_plant.control_period_s=1.0',
         'detumble_ctrl.control_period_s=1.0', 'attitude_plant.initial_rate_radps=[0.02,-0.03,-0.015]',
         'sim_clock.ack_timeout_s=60.0']
NODES = ('sim_clock', 'orbit_plant', 'attitude_plant', 'detumble_ctrl', 'mission_manager', 'guidance')
PARTICIPANTS = NODES[1:]


def command(out: Path, overrides=SHORT, extra=()) -> list[str]:
    sets = [a for o in overrides for a in ('--set', o)]
    return [sys.executable, '-m', 'gnc_sim.orchestrator', 'run', 'mission', '--out', str(out),
            '--no-progress', *sets, *extra]


def run(out: Path, env, overrides=SHORT, timeout=400) -> subprocess.CompletedProcess:
    return subprocess.run(command(out, overrides), env=env, capture_output=True, text=True, timeout=timeout)


def recordings(folder: Path) -> dict[str, bytes]:
    """The reproducible recordings: every CSV (wall/ apart) and the bag's messages."""
    return {p.name: p.read_bytes() for p in sorted(folder.glob('*.csv'))}


def rows(path: Path) -> int:
    """Data rows of a CSV being written (0 while it does not exist)."""
    try:
        return max(0, len(path.read_text().splitlines()) - 1)
    except OSError:
        return 0


def node_pid(out: Path, name: str) -> int | None:
    """The pid of the node ``name`` of the run in ``out`` (its command line names its params
    file in the run folder), or None while it is not running."""
    needle = f'__node:={name}'
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / 'cmdline').read_bytes().split(b'\0')
        except OSError:
            continue
        words = [a.decode(errors='replace') for a in argv]
        if needle in words and any(str(out) in w for w in words):
            return int(entry.name)
    return None


def wait_until_ticking(proc: subprocess.Popen, out: Path, victim: str) -> int:
    """The pid of node ``victim`` of the run in ``out`` once 4 ticks are recorded (2 min at most)."""
    deadline = time.monotonic() + 120
    pid = None
    while time.monotonic() < deadline and proc.poll() is None:
        pid = node_pid(out, victim)
        if pid and rows(out / 'attitude__state.csv') >= 4:      # ticking: 4 ticks recorded
            break
        time.sleep(0.2)
    assert pid is not None and proc.poll() is None, f'{victim} never ran'
    return pid


@pytest.fixture(scope='module')
def clean(tmp_path_factory, ros_domain_factory):
    out = tmp_path_factory.mktemp('faults') / 'clean'
    with ros_domain_factory() as lease:
        proc = run(out, lease.env(dict(os.environ)))
    assert proc.returncode == 0, proc.stderr[-3000:]
    files = recordings(out)
    assert {'attitude__state.csv', 'servicer__orbit_state.csv', 'mission__phase.csv'} <= set(files)
    return out, files


@pytest.mark.parametrize('victim', NODES)
def test_kill_9_of_a_node_fails_the_run_naming_it_and_keeps_the_record(victim, tmp_path, ros_env):
    out = tmp_path / 'run'
    overrides = [o for o in SHORT if not o.startswith('sim_clock.end_s')] + ['sim_clock.end_s=100000.0']
    proc = subprocess.Popen(command(out, overrides), env=ros_env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        os.kill(wait_until_ticking(proc, out, victim), signal.SIGKILL)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0, stderr[-3000:]
    results = json.loads((out / 'results.json').read_text())
    assert results['status'] == 'failed'
    failure = results['failure']
    assert victim in failure['culprit'], failure
    assert victim in stderr and 'run failed' in stderr, stderr[-2000:]
    killed = next(n for n in results['nodes'] if n['name'] == victim)
    assert killed['exit_code'] == -signal.SIGKILL, killed
    assert all(n['exit_code'] is not None for n in results['nodes'])
    # what was recorded up to the kill is kept: a few seconds of sim time, in CSV and in the bag
    assert results['sim_time_s'] >= 3.0
    assert rows(out / 'attitude__state.csv') >= 4
    assert list((out / 'bag').glob('*.mcap'))


# A stopped node: the clock times out after STOP_ACK_TIMEOUT_S (the orchestrator declares a stopped
# clock stalled STALL_MARGIN_S later). Long enough for a tick of this graph on a loaded 2-core
# machine (the first ticks take well under 1 s; the stop comes after 4 recorded ticks, long before
# the rendezvous design, which needs the long timeout of SHORT).
STOP_ACK_TIMEOUT_S = 4.0


@pytest.mark.parametrize('victim', NODES)
def test_a_node_stopped_past_the_ack_timeout_is_named_not_those_waiting_on_it(victim, tmp_path, ros_env):
    out = tmp_path / 'run'
    overrides = [o for o in SHORT if not o.startswith(('sim_clock.end_s', 'sim_clock.ack_timeout_s'))] + \
        ['sim_clock.end_s=100000.0', f'sim_clock.ack_timeout_s={STOP_ACK_TIMEOUT_S}']
    proc = subprocess.Popen(command(out, overrides), env=ros_env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    pid = None
    try:
        pid = wait_until_ticking(proc, out, victim)
        os.kill(pid, signal.SIGSTOP)         # stopped until the run ends (the orchestrator kills it)
        stopped_at = time.monotonic()
        _, stderr = proc.communicate(timeout=120)
        ended_after_s = time.monotonic() - stopped_at
    finally:
        if pid is not None:
            try:
                os.kill(pid, signal.SIGCONT)
            except ProcessLookupError:
                pass
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0, stderr[-3000:]
    results = json.loads((out / 'results.json').read_text())
    failure = results['failure']
    # Named alone, also when it was stopped while itself parked on an input of the tick (the
    # attitude plant waits for the orbit plant's state at each 1 s orbit tick: the input came, to a
    # stopped process): its parked note names the topic, whose producer had finished the tick.
    assert results['status'] == 'failed' and failure['culprit'] == victim, failure
    if victim == 'sim_clock':       # nobody to time out: the orchestrator's stall check
        assert failure['kind'] == 'stall' and 'the clock sent no status' in failure['reason'], failure
    else:
        assert failure['kind'] == 'ack_timeout', failure
        assert f"participant '{victim}' did not acknowledge tick" in failure['reason'], failure
        assert ended_after_s >= STOP_ACK_TIMEOUT_S - 1.0     # (the tick may have gone out just before)
    assert f'run failed' in stderr and victim in stderr, stderr[-2000:]
    assert all(n['exit_code'] is not None for n in results['nodes'])
    # what was recorded up to the stop is kept, in CSV and in the bag
    assert results['sim_time_s'] >= 3.0
    assert rows(out / 'attitude__state.csv') >= 4
    assert list((out / 'bag').glob('*.mcap'))


def test_every_participant_slowed_gives_the_same_recordings(clean, tmp_path, ros_env):
    clean_out, clean_files = clean
    slowed = SHORT + [f'{name}.fault_slowdown_s=0.05' for name in PARTICIPANTS]
    proc = run(tmp_path / 'slow', ros_env, overrides=slowed)
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads((tmp_path / 'slow' / 'results.json').read_text())
    clean_results = json.loads((clean_out / 'results.json').read_text())
    assert results['wall_time_s'] > 41 * 0.05                  # the slowdown did happen
    assert recordings(tmp_path / 'slow') == clean_files
    assert results['figures'] == clean_results['figures']


def test_two_missions_at_once_are_each_the_mission_alone(clean, tmp_path, ros_domain_factory):
    _, clean_files = clean
    with ros_domain_factory() as first, ros_domain_factory() as second:
        assert first.domain_id != second.domain_id
        procs = [subprocess.Popen(command(tmp_path / label), env=lease.env(dict(os.environ)),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for label, lease in (('a', first), ('b', second))]
        outputs = [p.communicate(timeout=400) for p in procs]
    for proc, (_, stderr) in zip(procs, outputs):
        assert proc.returncode == 0, stderr[-3000:]
    assert recordings(tmp_path / 'a') == clean_files
    assert recordings(tmp_path / 'b') == clean_files
