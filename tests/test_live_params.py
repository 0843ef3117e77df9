"""Live parameters (issue 9 item 4): ``ros2 param set`` on a running, paused demo graph.

Real processes: ``python -m gnc_sim.orchestrator run demo --paused`` (the demo scenario cut to
2 s), stepped with ``/clock/step`` to tick K, the controller's gain set with the workspace's
``ros2 param set`` (or the real one, where installed), then resumed. The command stamped at tick
K is the first with the new gain; two live runs give the same CSVs and bag data; the rerun
with the schedule printed by ``python -m gnc_sim.live_params RUN`` gives them too. Refusals (an
invalid value: the start-up message; a structural parameter: the reason) keep the old value.
The schedule format is tested without ROS at the end.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from gnc_sim import param_schedule as ps
from gnc_sim.demo.dynamics import rate_damping_dipole
from test_ros2cli import ros2
from test_simulation_interfaces import _Lines

REPO = Path(__file__).resolve().parent.parent
STEP_NS = 100_000_000             # the demo's clock step (0.1 s)
K = 5                             # ticks 0..K-1 stepped before the change: it applies at K
OLD_GAIN, NEW_GAIN = 1.0e-4, 0.0002    # the demo's gain, the one set live
LIMIT = 0.5                             # the demo's dipole_limit_am2
END_S = 2.0


def run_args(out: Path, *extra: str, scenario: str = 'demo', end_s: float = END_S) -> list[str]:
    return [sys.executable, '-m', 'gnc_sim.orchestrator', 'run', scenario, '--out', str(out),
            '--no-progress', '--set', f'sim_clock.end_s={end_s}', *extra]


def run_plain(env, out: Path, *extra: str, **where) -> dict:
    done = subprocess.run(run_args(out, *extra, **where), env=env, cwd=REPO, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads((out / 'results.json').read_text())


def live_run(env, out: Path, refusals: bool = False, node: str = 'controller',
             sets: tuple[tuple[str, str], ...] = (('gain', str(NEW_GAIN)),), **where) -> dict:
    """A paused run: K steps, (refused sets,) ``sets`` on ``node``, resumed; the CLI's answers."""
    proc = subprocess.Popen(run_args(out, '--paused', **where), env=env, cwd=REPO,
                            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    lines = _Lines(proc.stderr)
    answers = {}
    try:
        domain = lines.wait_for('ROS domain ', 90.0).split('ROS domain ')[1].split(' ')[0]
        lines.wait_for('clock paused at t=0.000 s', 90.0)
        shell = dict(env, ROS_DOMAIN_ID=str(int(domain)))
        stepped = ros2(shell, 'service', 'call', '/clock/step', 'gnc_msgs/srv/StepClock',
                       f'{{ticks: {K}}}', timeout=60)
        assert stepped.returncode == 0 and 'success=True' in stepped.stdout, stepped.stderr
        if refusals:
            for key, args in (('negative', ('controller', 'gain', '-1.0')),
                              ('zero_limit', ('controller', 'dipole_limit_am2', '0')),
                              ('structural', ('plant', 'inertia_kgm2', '0.5')),
                              ('use_sim_time', ('controller', 'use_sim_time', 'false'))):
                answers[key] = ros2(shell, 'param', 'set', *args, timeout=60)
            answers['gain_kept'] = ros2(shell, 'param', 'get', 'controller', 'gain', timeout=60)
            answers['inertia_kept'] = ros2(shell, 'param', 'get', 'plant', 'inertia_kgm2',
                                           timeout=60)
        for name, value in sets:
            answers[f'set {name}'] = ros2(shell, 'param', 'set', node, name, value, timeout=60)
        answers['set'] = answers[f'set {sets[0][0]}']
        resumed = ros2(shell, 'service', 'call', '/clock/resume', 'std_srvs/srv/Trigger', '{}',
                       timeout=60)
        assert resumed.returncode == 0, resumed.stderr
        assert proc.wait(timeout=300) == 0, lines.lines[-20:]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return answers


def schedule_of(env, run: Path) -> list[str]:
    """The ``parameter_schedule`` entries ``python -m gnc_sim.live_params RUN`` prints, by node."""
    printed = subprocess.run([sys.executable, '-m', 'gnc_sim.live_params', str(run)], env=env,
                             capture_output=True, text=True, timeout=60)
    assert printed.returncode == 0, printed.stderr
    return yaml.safe_load(printed.stdout)


def rows(run: Path, name: str) -> list[dict[str, str]]:
    import csv
    with open(run / name, newline='') as handle:
        return list(csv.DictReader(handle))


def commands(run: Path) -> list[dict[str, str]]:
    return rows(run, 'demo__dipole_command.csv')


def stamp_ns(row: dict[str, str]) -> int:
    return int(row['header.stamp.sec']) * 1_000_000_000 + int(row['header.stamp.nanosec'])


def bag_messages(run: Path) -> dict[str, list[tuple[int, bytes]]]:
    """{topic: [(log time, CDR bytes)]} of a run's reproducible bag, read with rosbags."""
    from rosbags.rosbag2 import Reader
    found: dict[str, list[tuple[int, bytes]]] = {}
    with Reader(run / 'bag') as reader:
        for connection, log_ns, data in reader.messages():
            found.setdefault(connection.topic, []).append((log_ns, bytes(data)))
    return found


@pytest.fixture(scope='module')
def runs(ros_domain_factory, tmp_path_factory):
    """Two live runs, the rerun from the first one's recorded schedule (also --in-process), and a
    run without."""
    import os
    root = tmp_path_factory.mktemp('live')
    with ros_domain_factory() as lease:
        env = lease.env(dict(os.environ))
        first = live_run(env, root / 'live1', refusals=True)
        live_run(env, root / 'live2')
        schedule = schedule_of(env, root / 'live1')
        entries = schedule['controller']['ros__parameters'][ps.SCHEDULE_PARAMETER]
        run_plain(env, root / 'replay', '--set',
                  f'controller.{ps.SCHEDULE_PARAMETER}={json.dumps(entries)}')
        run_plain(env, root / 'replay-in-process', '--in-process', '--set',
                  f'controller.{ps.SCHEDULE_PARAMETER}={json.dumps(entries)}')
        run_plain(env, root / 'plain')
    return root, first, schedule


@pytest.mark.ros
def test_a_live_gain_applies_from_the_next_tick(runs):
    root, answers, _ = runs
    assert (answers['set'].returncode, answers['set'].stdout) == (0, 'Set parameter successful\n'), \
        answers['set'].stderr
    live, plain = commands(root / 'live1'), commands(root / 'plain')
    assert len(live) == len(plain) == round(END_S * 10) + 1
    for row_live, row_plain in zip(live, plain):
        same = row_live == row_plain
        assert same == (stamp_ns(row_live) < K * STEP_NS), (row_live, row_plain)
    # At tick K the state is the same in both runs (it follows from the commands before K); the
    # command answering it is the law's with the new gain in the live run, the old one without.
    state = next(r for r in rows(root / 'plain', 'demo__attitude_state.csv')
                 if stamp_ns(r) == K * STEP_NS)
    assert state == next(r for r in rows(root / 'live1', 'demo__attitude_state.csv')
                         if stamp_ns(r) == K * STEP_NS)
    omega = [float(state[f'angular_velocity_body_radps.{a}']) for a in 'xyz']
    field = [float(state[f'magnetic_field_body_t.{a}']) for a in 'xyz']
    at_k = next(i for i, r in enumerate(live) if stamp_ns(r) == K * STEP_NS)
    for gain, row in ((NEW_GAIN, live[at_k]), (OLD_GAIN, plain[at_k])):
        dipole, _ = rate_damping_dipole(omega, field, gain, LIMIT)
        assert [float(row[f'dipole_body_am2.{a}']) for a in 'xyz'] == list(dipole), gain
    log = (root / 'live1' / 'logs' / 'controller.log').read_text()
    assert 'accepted gain = 0.0002: applied from the tick after t=0.400000000 s' in log
    assert 'parameters changed at t=0.500000000 s (ros2 param set): gain: 0.0001 -> 0.0002' in log


@pytest.mark.ros
def test_the_change_is_in_the_bag_stamped_when_it_applies(runs):
    root, _, schedule = runs
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.serialization import deserialize_message
    recorded = bag_messages(root / 'live1')[ps.CHANGES_TOPIC]
    assert len(recorded) == 1
    log_ns, data = recorded[0]
    event = deserialize_message(data, ParameterEvent)
    assert log_ns == K * STEP_NS and (event.stamp.sec, event.stamp.nanosec) == (0, K * STEP_NS)
    assert event.node == '/controller'
    assert [(p.name, p.value.double_value) for p in event.changed_parameters] == [
        ('gain', NEW_GAIN)]
    assert schedule == {'controller': {'ros__parameters': {
        ps.SCHEDULE_PARAMETER: [f'0.5 gain {NEW_GAIN}']}}}
    assert ps.CHANGES_TOPIC not in bag_messages(root / 'plain')


@pytest.mark.ros
def test_two_live_runs_and_the_rerun_give_identical_numbers(runs):
    root = runs[0]
    reference = root / 'live1'
    for other in ('live2', 'replay'):
        for csv_file in ('demo__dipole_command.csv', 'demo__attitude_state.csv'):
            assert (reference / csv_file).read_bytes() == (root / other / csv_file).read_bytes(), \
                (other, csv_file)
        assert bag_messages(reference) == bag_messages(root / other), other
    log = (root / 'replay' / 'logs' / 'controller.log').read_text()
    assert 'parameters changed at t=0.500000000 s (parameter_schedule[0]): gain: 0.0001 -> 0.0002' in log
    # --in-process: the same numbers (its bag's bytes differ: no DDS payload padding in-process)
    for csv_file in ('demo__dipole_command.csv', 'demo__attitude_state.csv'):
        assert (reference / csv_file).read_bytes() == \
            (root / 'replay-in-process' / csv_file).read_bytes(), csv_file


@pytest.mark.ros
def test_invalid_and_structural_values_are_refused_and_the_old_value_kept(runs):
    _, answers, _ = runs
    for key, reason in (
            ('negative', "parameter 'gain': must be >= 0.0, got -1.0"),
            ('zero_limit', "parameter 'dipole_limit_am2': must be > 0.0, got 0.0"),
            ('structural', "parameter 'inertia_kgm2' is structural: set it in the scenario and "
                           'restart'),
            ('use_sim_time', "parameter 'use_sim_time' is structural: set it in the scenario "
                             'and restart')):
        result = answers[key]
        assert result.returncode == 1 and result.stdout == '', (key, result.stdout)
        assert result.stderr == f'Setting parameter failed: {reason}\n', key
    assert answers['gain_kept'].stdout == 'Double value is: 0.0001\n'
    assert answers['inertia_kept'].stdout == 'Double value is: 0.002\n'


@pytest.mark.ros
def test_a_bad_schedule_is_refused_at_start_up_naming_the_entry(tmp_path, ros_env):
    for entry, problem in (
            ('1.0 inertia_kgm2 0.5', "'inertia_kgm2' is not a parameter of this node"),
            ('1.0 gain -2.0', "parameter 'gain': must be >= 0.0, got -2.0"),
            ('soon gain 0.1', "the time 'soon' is not a number of seconds")):
        done = subprocess.run(
            [sys.executable, '-m', 'gnc_sim.demo.controller_node',
             '--ros-args', '-p', f'{ps.SCHEDULE_PARAMETER}:=["{entry}"]'],
            env=ros_env, capture_output=True, text=True, timeout=60)
        assert done.returncode == 2, (entry, done.stderr)
        assert done.stderr.startswith(f"controller: error: parameter '{ps.SCHEDULE_PARAMETER}':"), \
            done.stderr
        assert problem in done.stderr, (entry, done.stderr)


# The schedule format, without ROS -----------------------------------------------------------

@pytest.mark.parametrize('t_ns', [0, 500_000_000, 12_300_000_000, 7_403_200_000_000, 1])
def test_seconds_text_reads_back_to_the_same_nanosecond(t_ns):
    assert ps.parse_entry(f'{ps.seconds_text(t_ns)} gain 1.0', 0).at_ns == t_ns


@pytest.mark.parametrize('value', [0.0005, 1.0e-5, 2, True, 'clip', [0.33, 0.37, 0.35], -1.5e300])
def test_an_entry_reads_back_to_the_same_change(value):
    change = ps.Change(1_500_000_000, 'x', value)
    assert ps.parse_entry(change.entry(), 0) == change
    assert type(ps.parse_entry(change.entry(), 0).value) is type(value)


def test_the_schedule_is_in_time_order_keeping_the_order_of_equal_times():
    changes = ps.parse_schedule(['2.0 a 1', '1.0 b 2', '2.0 a 3'])
    assert [(c.at_ns, c.name, c.value) for c in changes] == [
        (1_000_000_000, 'b', 2), (2_000_000_000, 'a', 1), (2_000_000_000, 'a', 3)]


@pytest.mark.parametrize('entry, problem', [
    ('1.0 gain', "must be 'AT_S NAME VALUE'"), (3, "must be a string 'AT_S NAME VALUE'"),
    ('-1 gain 2', 'the time must be a finite number >= 0 s'),
    ('nan gain 2', 'the time must be a finite number >= 0 s'),
    ('x gain 2', "the time 'x' is not a number of seconds")])
def test_a_malformed_entry_is_refused_naming_it(entry, problem):
    with pytest.raises(ps.ScheduleError, match=r'^parameter_schedule\[4\]: ') as caught:
        ps.parse_entry(entry, 4)
    assert problem in str(caught.value)


# Every node with live parameters: its start-up rules refuse, its structural ones refuse ------

NODES = [  # (package, executable, node, accepted, invalid + its message, structural)
    ('detumble_ctrl', 'detumble_ctrl', 'detumble_ctrl', ('gain_scale', '0.8'),
     ('gain_scale', '0.0', "parameter 'gain_scale': must be > 0.0, got 0.0"),
     ('inertia_kgm2', '[0.3, 0.3, 0.3]')),
    ('gnc_mission', 'mission_manager', 'mission_manager', ('dwell_s', '200.0'),
     ('rate_threshold_radps', '-1.0', "parameter 'rate_threshold_radps': must be > 0.0, got -1.0"),
     ('participant_name', 'x')),
    ('nmpc_guidance', 'nmpc_guidance', 'guidance', ('ga.final.population', '50'),
     ('ga.final.population', '0', "parameter 'ga.final.population': must be >= 2, got 0"),
     ('process_model', 'first_order')),
]


@pytest.mark.ros
@pytest.mark.parametrize('package, executable, node, accepted, invalid, structural', NODES,
                         ids=[n[2] for n in NODES])
def test_each_live_node_checks_a_set_with_its_start_up_rules(
        tmp_path, ros_env, package, executable, node, accepted, invalid, structural):
    """A node on its own (no clock: nothing is applied): the CLI's answers and the values."""
    from test_ros2cli import ros2_executable, stop
    log = tmp_path / 'node.log'
    with open(log, 'w') as out:
        proc = subprocess.Popen([ros2_executable(), 'run', package, executable, '--ros-args',
                                 '-p', 'use_sim_time:=true'], env=ros_env, stdout=out,
                                stderr=subprocess.STDOUT)
    try:
        before = None
        deadline = time.monotonic() + 90
        while before is None or before.returncode != 0:
            assert time.monotonic() < deadline and proc.poll() is None, log.read_text()
            before = ros2(ros_env, 'param', 'get', node, invalid[0], '--hide-type', timeout=60)
        refused = ros2(ros_env, 'param', 'set', node, invalid[0], invalid[1], timeout=60)
        assert (refused.returncode, refused.stderr) == (
            1, f'Setting parameter failed: {invalid[2]}\n'), refused.stderr
        kept = ros2(ros_env, 'param', 'get', node, invalid[0], '--hide-type', timeout=60)
        assert kept.stdout == before.stdout
        fixed = ros2(ros_env, 'param', 'set', node, structural[0], structural[1], timeout=60)
        assert fixed.stderr == (f"Setting parameter failed: parameter '{structural[0]}' is "
                                'structural: set it in the scenario and restart\n')
        ok = ros2(ros_env, 'param', 'set', node, *accepted, timeout=60)
        assert (ok.returncode, ok.stdout) == (0, 'Set parameter successful\n'), ok.stderr
        described = ros2(ros_env, 'param', 'describe', node, accepted[0], structural[0],
                         timeout=60)
        assert described.stdout.count('Additional constraints: live: ') == 1
        assert described.stdout.count('Additional constraints: structural: ') == 1
        assert proc.poll() is None, log.read_text()
    finally:
        stop(proc)
    text = log.read_text()
    assert f'refused setting {invalid[0]} = ' in text and '[refused parameter sets: 1 so far]' in text
    assert f'accepted {accepted[0]} = {accepted[1]}: applied from the first tick' in text


@pytest.mark.ros
def test_a_live_change_of_the_detumble_controller_applies_at_the_tick_and_replays(
        tmp_path, ros_env):
    """Case B cut to 2 s (0.2 s ticks): gain_scale and max_dipole_am2 set while paused after K
    ticks; the commands change from tick K on (the B-dot memory and the plant untouched), and
    the rerun from the recorded schedule gives the same CSVs."""
    where = dict(scenario='detumble-b', end_s=2.0)
    sets = (('gain_scale', '0.5'), ('max_dipole_am2', '1.0'))
    answers = live_run(ros_env, tmp_path / 'live', node='detumble_ctrl', sets=sets, **where)
    for name, _ in sets:
        assert answers[f'set {name}'].returncode == 0, answers[f'set {name}'].stderr
    schedule = schedule_of(ros_env, tmp_path / 'live')
    entries = schedule['detumble_ctrl']['ros__parameters'][ps.SCHEDULE_PARAMETER]
    assert entries == ['1.0 gain_scale 0.5', '1.0 max_dipole_am2 1.0']
    run_plain(ros_env, tmp_path / 'replay', '--set',
              f'detumble_ctrl.{ps.SCHEDULE_PARAMETER}={json.dumps(entries)}', **where)
    run_plain(ros_env, tmp_path / 'plain', **where)
    for csv_file in ('attitude__dipole_command.csv', 'attitude__state.csv'):
        assert (tmp_path / 'live' / csv_file).read_bytes() == \
            (tmp_path / 'replay' / csv_file).read_bytes(), csv_file
    live = rows(tmp_path / 'live', 'attitude__dipole_command.csv')
    plain = rows(tmp_path / 'plain', 'attitude__dipole_command.csv')
    assert len(live) == len(plain) == 11
    for row_live, row_plain in zip(live, plain):
        assert (row_live == row_plain) == (stamp_ns(row_live) < 1_000_000_000), row_live
    assert all(abs(float(r[f'dipole_body_am2.{a}'])) <= 1.0 for r in live[K:] for a in 'xyz')
    log = (tmp_path / 'live' / 'logs' / 'detumble_ctrl.log').read_text()
    assert ('parameters changed at t=1.000000000 s (ros2 param set): gain_scale: 1.0 -> 0.5, '
            'max_dipole_am2: 2.0 -> 1.0') in log
