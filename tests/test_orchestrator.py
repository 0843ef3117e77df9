"""Real runs of the orchestrator: the default scenario, determinism, --in-process, failures.

Every run starts real node processes over Fast DDS in a ROS domain of its own. Scenarios other
than the default are written into tmp_path from the demo one, shortened.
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
import yaml

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parent.parent
DEMO = REPO / 'scenarios' / 'demo.yaml'
TOPICS = {'/demo/attitude_state': 'demo__attitude_state.csv',
          '/demo/dipole_command': 'demo__dipole_command.csv'}


def scenario(tmp_path: Path, end_s: float = 5.0, name: str = 'short', **sections) -> Path:
    """The demo scenario with another end time; ``sections`` are merged into ros__parameters."""
    document = yaml.safe_load(DEMO.read_text())
    document['sim_clock']['ros__parameters']['end_s'] = end_s
    for node, params in sections.items():
        document.setdefault(node, {'ros__parameters': {}})['ros__parameters'].update(params)
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def orchestrate(args: list[str], env: dict, timeout: float = 120.0):
    return subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', *args],
                          env=env, capture_output=True, text=True, timeout=timeout)


def results_of(run_dir: Path) -> dict:
    return json.loads((run_dir / 'results.json').read_text())


def assert_no_node_survives(results: dict) -> None:
    for node in results['nodes']:
        if node['pid'] is None:
            continue
        with pytest.raises(ProcessLookupError):
            os.kill(node['pid'], 0)
        assert node['exit_code'] is not None, node


def csv_rows(path: Path) -> int:
    return len(path.read_text().splitlines()) - 1


def test_the_default_scenario_is_the_mission(ros_env):
    proc = subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'check'], env=ros_env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("scenario 'mission' ") and 'is valid' in proc.stdout


def test_gnc_run_of_a_scenario_by_name(tmp_path, ros_env):
    out = tmp_path / 'run'
    proc = subprocess.run([str(REPO / 'gnc'), 'run', 'demo', '--out', str(out), '--seed', '5'],
                          env=ros_env, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip().endswith(f"results: {out / 'results.json'}")
    assert 'run ok: 601 ticks' in proc.stderr and ' ticks/s ' in proc.stderr
    results = results_of(out)
    assert results['status'] == 'ok' and results['exit_code'] == 0 and results['seed'] == 5
    assert results['scenario'] == 'demo' and results['mode'] == 'lockstep'
    assert results['ticks'] == 601 and results['sim_time_s'] == 60.0
    assert results['wall_time_s'] > 0 and results['ticks_per_s'] > 0
    assert isinstance(results['domain_id'], int) and 'failure' not in results
    assert results['figures'], 'the demo scenario computes figures'
    assert [n['name'] for n in results['nodes']] == ['sim_clock', 'plant', 'controller']
    assert results['nodes'][0]['exit_code'] == 0
    assert all(n['cpu_s'] > 0 for n in results['nodes']) and results['orchestrator_cpu_s'] > 0
    assert 'final_rate_radps = ' in proc.stderr            # the key figures follow "run ok"
    for topic, name in TOPICS.items():
        assert results['records'][topic]['csv'] == name
        assert csv_rows(out / name) == results['records'][topic]['rows'] == 601
    header = (out / TOPICS['/demo/attitude_state']).read_text().splitlines()[0].split(',')
    assert header[:3] == ['header.stamp.sec', 'header.stamp.nanosec', 'header.frame_id']
    for node in ['sim_clock', 'plant', 'controller']:
        assert (out / 'logs' / f'{node}.log').read_text().startswith('$ ')
        params = yaml.safe_load((out / 'params' / f'{node}.yaml').read_text())
        assert params[node]['ros__parameters']['use_sim_time'] is True
        # the seed goes to the nodes that declare one (the plant), not to the others
        assert params[node]['ros__parameters'].get('seed') == (5 if node == 'plant' else None)
    assert yaml.safe_load((out / 'scenario.yaml').read_text())['scenario']['seed'] == 5
    assert_no_node_survives(results)


def test_same_seed_same_numbers_and_in_process_too(tmp_path, ros_env):
    path = scenario(tmp_path, end_s=8.0)
    runs = {'first': [], 'second': [], 'in-process': ['--in-process']}
    for label, extra in runs.items():
        proc = orchestrate([str(path), '--out', str(tmp_path / label), '--seed', '3'] + extra,
                           ros_env)
        assert proc.returncode == 0, (label, proc.stderr[-3000:])
    for name in TOPICS.values():
        first = (tmp_path / 'first' / name).read_bytes()
        assert csv_rows(tmp_path / 'first' / name) == 81
        assert (tmp_path / 'second' / name).read_bytes() == first, name
        assert (tmp_path / 'in-process' / name).read_bytes() == first, name
    assert results_of(tmp_path / 'in-process')['in_process'] is True
    assert (tmp_path / 'in-process' / 'logs' / 'plant.log').exists()


def test_a_crashed_node_stops_the_run_and_keeps_the_record(tmp_path, ros_env):
    path = scenario(tmp_path, end_s=30.0, controller={'fault_crash_at_s': 2.0})
    out = tmp_path / 'run'
    proc = orchestrate([str(path), '--out', str(out)], ros_env)
    assert proc.returncode == 1
    assert "run failed: node 'controller' exited with code 7 at sim time 2." in proc.stderr
    results = results_of(out)
    failure = results['failure']
    assert results['status'] == 'failed' and failure['culprit'] == 'controller'
    assert failure['kind'] == 'node_exit' and failure['log'] == 'logs/controller.log'
    assert 2.0 <= results['sim_time_s'] < 3.0
    assert 15 <= csv_rows(out / TOPICS['/demo/attitude_state']) <= 31
    assert all(n['stopped_by_orchestrator'] for n in results['nodes'] if n['name'] != 'controller')
    assert_no_node_survives(results)


def test_a_stalled_participant_is_named_by_the_clock_timeout(tmp_path, ros_env):
    path = scenario(tmp_path, end_s=30.0, controller={'fault_stall_at_s': 1.0},
                    sim_clock={'ack_timeout_s': 1.0})
    out = tmp_path / 'run'
    proc = orchestrate([str(path), '--out', str(out)], ros_env)
    assert proc.returncode == 1, proc.stderr[-2000:]
    failure = results_of(out)['failure']
    assert failure['culprit'] == 'controller' and failure['kind'] == 'ack_timeout', failure
    assert 'controller' in failure['reason'] and 'acknowledge' in failure['reason']
    assert "run failed: participant 'controller'" in proc.stderr
    assert_no_node_survives(results_of(out))


def test_a_bad_node_parameter_is_refused_before_the_run(tmp_path, ros_env):
    """The plant's own start-up check runs before anything starts (test_scenario_check.py)."""
    path = scenario(tmp_path, plant={'inertia_kgm2': -1.0})
    out = tmp_path / 'run'
    proc = orchestrate([str(path), '--out', str(out)], ros_env)
    assert proc.returncode == 2 and not out.exists()
    assert proc.stderr == 'gnc run: error: plant.ros__parameters.inertia_kgm2: must be > 0.0, got -1.0\n'


def test_a_node_failing_at_start_up_fails_the_run_naming_the_node(tmp_path, ros_env):
    """What the check cannot know (a reference file that is not there: the guidance loads it at
    start-up) fails the run with that node as the culprit."""
    out = tmp_path / 'run'
    proc = orchestrate(['rendezvous', '--out', str(out), '--set', 'sim_clock.end_s=10.0',
                        '--set', 'guidance.reference.source=file',
                        '--set', f'guidance.reference.file={tmp_path / "no-such-reference.json"}'], ros_env)
    assert proc.returncode == 1, proc.stderr[-3000:]
    failure = results_of(out)['failure']
    assert failure['culprit'] == 'guidance' and failure['kind'] == 'node_exit'
    assert any('reference.file' in line for line in failure['log_tail']), failure['log_tail']
    assert_no_node_survives(results_of(out))


def test_sigint_stops_every_node_and_keeps_the_record(tmp_path, ros_env):
    path = scenario(tmp_path, end_s=100000.0)
    out = tmp_path / 'run'
    proc = subprocess.Popen([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', str(path),
                             '--out', str(out), '--no-progress'], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        csv = out / TOPICS['/demo/attitude_state']
        deadline = time.monotonic() + 60
        while not (csv.exists() and csv_rows(csv) > 10) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, stderr[-2000:]
    results = results_of(out)
    assert results['failure']['culprit'] == 'SIGINT' and results['status'] == 'failed'
    assert 'run failed: interrupted by SIGINT at sim time' in stderr
    assert csv_rows(csv) == results['records']['/demo/attitude_state']['rows'] > 10
    assert all(n['stopped_by_orchestrator'] for n in results['nodes'])
    assert_no_node_survives(results)


def pid_of(needle: str) -> int | None:
    """The pid of the process whose command line contains ``needle`` (None if none)."""
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                if needle in (entry / 'cmdline').read_bytes().decode(errors='replace'):
                    return int(entry.name)
            except OSError:
                continue
    return None


def run_and_sigstop(path: Path, out: Path, env, node: str) -> tuple[int, str]:
    """Run the scenario at ``path``; once 10 states are recorded, SIGSTOP ``node``'s process
    (the orchestrator's stop sends it SIGCONT). The orchestrator's exit code and stderr."""
    proc = subprocess.Popen([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', str(path),
                             '--out', str(out), '--no-progress'], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        csv = out / TOPICS['/demo/attitude_state']
        deadline = time.monotonic() + 60
        while not (csv.exists() and csv_rows(csv) > 10) and time.monotonic() < deadline:
            time.sleep(0.1)
        os.kill(pid_of(str(out / 'params' / f'{node}.yaml')), signal.SIGSTOP)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, stderr


def test_a_frozen_clock_is_caught_as_a_stall(tmp_path, ros_env):
    path = scenario(tmp_path, end_s=100000.0)
    document = yaml.safe_load(path.read_text())
    document['scenario']['stall_timeout_s'] = 1.5
    path.write_text(yaml.safe_dump(document))
    out = tmp_path / 'run'
    code, stderr = run_and_sigstop(path, out, ros_env, 'sim_clock')
    assert code == 1, stderr[-2000:]
    failure = results_of(out)['failure']
    assert failure['kind'] == 'stall' and failure['culprit'] == 'sim_clock', failure
    assert 'made no progress for 1.' in failure['reason']
    assert_no_node_survives(results_of(out))


def test_a_plant_stopped_longer_than_the_timeout_fails_the_run_naming_the_plant(tmp_path,
                                                                             ros_env):
    # The controller then waits, parked, for the plant's state: the clock must name the plant.
    path = scenario(tmp_path, end_s=100000.0, sim_clock={'ack_timeout_s': 2.0})
    out = tmp_path / 'run'
    code, stderr = run_and_sigstop(path, out, ros_env, 'plant')
    assert code == 1, stderr[-2000:]
    results = results_of(out)
    failure = results['failure']
    assert (failure['culprit'], failure['kind'], failure['log']) == \
        ('plant', 'ack_timeout', 'logs/plant.log'), failure
    assert "run failed: participant 'plant' did not acknowledge tick" in stderr
    clock_log = (out / 'logs' / 'sim_clock.log').read_text()
    assert 'Traceback' not in clock_log and 'FATAL' not in clock_log
    csv = out / TOPICS['/demo/attitude_state']
    assert csv_rows(csv) == results['records']['/demo/attitude_state']['rows'] > 10
    assert_no_node_survives(results)


def test_a_running_run_says_where_it_is_and_env_sh_puts_a_shell_on_its_domain(tmp_path, ros_env):
    out = tmp_path / 'run'
    proc = subprocess.Popen([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', 'demo', '--out', str(out),
                             '--no-progress', '--set', 'sim_clock.mode=paced', '--set', 'sim_clock.end_s=20.0'],
                            env=ros_env, stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stderr.readline()
        assert first.startswith(f'run folder {out}, ROS domain ') and f'source env.sh {out}' in first
        domain = int(first.split('ROS domain ')[1].split(' ')[0])
        shell = subprocess.run(['bash', '-c', f'source {REPO}/env.sh {out} && echo $ROS_DOMAIN_ID && '
                                              'ros2 topic echo /demo/attitude_state --once --field header.frame_id'],
                               env=ros_env, capture_output=True, text=True, timeout=120)
        assert shell.returncode == 0, shell.stderr
        assert shell.stdout.split()[:2] == [str(domain), 'body'], shell.stdout
    finally:
        proc.terminate()
        proc.wait(timeout=60)
    assert json.loads((out / 'results.json').read_text())['domain_id'] == domain
