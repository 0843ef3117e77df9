"""The workspace's ``ros2`` subset (gnc_ros2cli), run as a real process against a live talker.

The talker (tests/support/talker.py) publishes gnc_msgs/AttitudeState at 20 Hz with values the
tests can predict (message k: angular_velocity_body_radps = (0.1, -0.2, k), stamp = k * 50 ms).
Pure parts (rate statistics, formatting, command checks) are tested without ROS at the end.
"""

from __future__ import annotations

import os
import queue
import re
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml
from ament_index_python.packages import get_package_prefix

from gnc_ros2cli import main as cli_main
from gnc_ros2cli import rate, run, topic
from gnc_ros2cli.errors import CliError
from gnc_sim.domain import acquire_domain

TALKER = Path(__file__).resolve().parent / 'support' / 'talker.py'
TOPIC = '/talker/attitude_state'
TYPE = 'gnc_msgs/msg/AttitudeState'
TEST_PACKAGE = 'gnc_cli_test_pkg'
NO_ROS2CLI = "is not available in this workspace's ros2 subset; install ros2cli " \
             '(apt install ros-jazzy-ros2cli) for the full command'


def ros2_executable() -> str:
    """The subset's own ``ros2`` (not whatever is on PATH: a real ros2cli may be installed)."""
    return os.path.join(get_package_prefix('gnc_ros2cli'), 'lib', 'gnc_ros2cli', 'ros2')


def ros2(env: dict[str, str], *args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    return subprocess.run([ros2_executable(), *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def popen_ros2(env: dict[str, str], *args: str) -> subprocess.Popen:
    return subprocess.Popen([ros2_executable(), *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def stop(process: subprocess.Popen) -> None:
    """Stop a process started by a test (SIGINT, then SIGKILL) if it still runs."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


class LineReader:
    """Lines of a process's stdout through a thread, so that a test can wait with a deadline."""

    def __init__(self, stream) -> None:
        self._lines: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._pump, args=(stream,), daemon=True)
        self._thread.start()

    def _pump(self, stream) -> None:
        for line in stream:
            self._lines.put(line)
        self._lines.put(None)

    def next_line(self, timeout_s: float) -> str:
        line = self._lines.get(timeout=timeout_s)
        if line is None:
            raise EOFError('the process closed its stdout')
        return line

    def documents(self, count: int, timeout_s: float) -> list[str]:
        """The next ``count`` YAML documents (text up to each '---' line)."""
        deadline = time.monotonic() + timeout_s
        docs, current = [], []
        while len(docs) < count:
            line = self.next_line(max(0.0, deadline - time.monotonic()))
            if line == '---\n':
                docs.append(''.join(current))
                current = []
            else:
                current.append(line)
        return docs


def start_node(command: list[str], env: dict[str, str]) -> subprocess.Popen:
    """Start a talker-like process and wait for its 'ready' line."""
    process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    try:
        line = LineReader(process.stdout).next_line(timeout_s=20.0)
    except (queue.Empty, EOFError):
        stop(process)
        pytest.fail(f'{command} did not start: {process.stderr.read()}')
    assert line == 'ready\n'
    return process


@pytest.fixture
def talker(ros_env):
    process = start_node([sys.executable, str(TALKER)], ros_env)
    try:
        yield process
    finally:
        stop(process)


@pytest.fixture
def test_package(tmp_path, ros_env):
    """An ament install prefix holding package TEST_PACKAGE with the talker as an executable."""
    prefix = tmp_path / 'install' / TEST_PACKAGE
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True)
    (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / TEST_PACKAGE).touch()
    lib = prefix / 'lib' / TEST_PACKAGE
    lib.mkdir(parents=True)
    (lib / 'talker').write_text(f'#!/bin/sh\nexec "{sys.executable}" "{TALKER}" "$@"\n')
    (lib / 'talker').chmod(0o755)
    (lib / 'notes.txt').write_text('not an executable\n')
    env = dict(ros_env)
    env['AMENT_PREFIX_PATH'] = f"{prefix}{os.pathsep}{ros_env['AMENT_PREFIX_PATH']}"
    return env


def parse_yaml_once(stdout: str) -> dict:
    docs = stdout.split('---\n')
    assert len(docs) == 2 and docs[1] == '', f'expected one YAML document, got: {stdout!r}'
    return yaml.safe_load(docs[0])


def assert_talker_values(msg: dict) -> None:
    """The values tests/support/talker.py publishes in its message k."""
    k = msg['angular_velocity_body_radps']['z']
    assert k == int(k) and k >= 0
    assert msg['angular_velocity_body_radps']['x'] == 0.1
    assert msg['angular_velocity_body_radps']['y'] == -0.2
    assert msg['header']['frame_id'] == 'body'
    assert msg['header']['stamp'] == {'sec': int(k) * 50 // 1000,
                                      'nanosec': int(k) * 50 % 1000 * 1_000_000}
    assert msg['magnetic_field_body_t'] == {'x': 2e-05, 'y': 0.0, 'z': -4e-05}
    assert msg['q_orbit_to_body'] == {'x': 0.0, 'y': 0.0, 'z': 0.0, 'w': 1.0}


# Against a live talker ----------------------------------------------------------------------

@pytest.mark.ros
def test_topic_list_shows_the_talker_topic_with_its_type(talker, ros_env):
    result = ros2(ros_env, 'topic', 'list', '-t')
    assert result.returncode == 0, result.stderr
    assert f'{TOPIC} [{TYPE}]' in result.stdout.splitlines()


@pytest.mark.ros
def test_node_list_shows_the_talker_but_not_the_hidden_cli_node(talker, ros_env):
    result = ros2(ros_env, 'node', 'list')
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert '/talker' in lines
    assert not [line for line in lines if line.startswith('/_')]


@pytest.mark.ros
def test_echo_once_prints_yaml_with_the_published_values(talker, ros_env):
    result = ros2(ros_env, 'topic', 'echo', TOPIC, '--once')
    assert result.returncode == 0, result.stderr
    assert_talker_values(parse_yaml_once(result.stdout))
    typed = ros2(ros_env, 'topic', 'echo', TOPIC.lstrip('/'), TYPE, '--once')  # relative name
    assert typed.returncode == 0, typed.stderr
    assert_talker_values(parse_yaml_once(typed.stdout))


@pytest.mark.ros
def test_echo_field_selects_a_sub_message_or_a_value(talker, ros_env):
    vector = ros2(ros_env, 'topic', 'echo', TOPIC, '--once', '--field',
                  'angular_velocity_body_radps')
    assert vector.returncode == 0, vector.stderr
    rate_vector = parse_yaml_once(vector.stdout)
    assert (rate_vector['x'], rate_vector['y']) == (0.1, -0.2) and set(rate_vector) == set('xyz')
    frame = ros2(ros_env, 'topic', 'echo', TOPIC, TYPE, '--once', '--field', 'header.frame_id')
    assert frame.returncode == 0, frame.stderr
    assert frame.stdout == 'body\n---\n'
    bad = ros2(ros_env, 'topic', 'echo', TOPIC, TYPE, '--once', '--field', 'header.nope')
    assert bad.returncode == 1 and bad.stdout == ''
    assert "Invalid field 'header.nope'" in bad.stderr and 'Traceback' not in bad.stderr


def read_documents(stream, count: int, timeout_s: float) -> list[str]:
    """The first ``count`` YAML documents on a pipe, read without a helper thread."""
    fd, data, deadline = stream.fileno(), b'', time.monotonic() + timeout_s
    while data.count(b'---\n') < count:
        ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        chunk = os.read(fd, 65536) if ready else b''
        if not chunk:
            pytest.fail(f'{count} messages not received within {timeout_s} s: {data!r}')
        data += chunk
    return data.decode().split('---\n')[:count]


@pytest.mark.ros
def test_echo_streams_messages_to_a_pipe_and_ends_cleanly_when_it_closes(talker, ros_env):
    echo = subprocess.Popen([ros2_executable(), 'topic', 'echo', TOPIC, '--field',
                             'angular_velocity_body_radps.z'], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        docs = read_documents(echo.stdout, 3, timeout_s=20.0)  # flushed message by message
        values = [yaml.safe_load(doc) for doc in docs]
        assert all(b > a for a, b in zip(values, values[1:])), values
        echo.stdout.close()                     # as `| head -3` does
        assert echo.wait(timeout=10) == 0
        assert b'Traceback' not in echo.stderr.read()
    finally:
        stop(echo)


@pytest.mark.ros
def test_hz_reports_the_talker_rate_and_stops_cleanly_on_ctrl_c(talker, ros_env):
    hz = popen_ros2(ros_env, 'topic', 'hz', TOPIC, '--window', '20')
    try:
        lines = LineReader(hz.stdout)
        first = lines.next_line(timeout_s=20.0)
        second = lines.next_line(timeout_s=5.0)
        match = re.fullmatch(r'average rate: (\d+\.\d{3})\n', first)
        assert match, first
        assert 16.0 <= float(match.group(1)) <= 24.0  # the talker publishes at 20 Hz
        assert re.fullmatch(r'\tmin: \d+\.\d{3}s max: \d+\.\d{3}s std dev: \d+\.\d{5}s '
                            r'window: \d+\n', second), second
        hz.send_signal(signal.SIGINT)
        assert hz.wait(timeout=10) == 130
        assert 'Traceback' not in hz.stderr.read()
    finally:
        stop(hz)


@pytest.mark.ros
def test_topic_info_counts_publishers_and_subscriptions(talker, ros_env):
    result = ros2(ros_env, 'topic', 'info', TOPIC)
    assert result.returncode == 0, result.stderr
    assert result.stdout == f'Type: {TYPE}\nPublisher count: 1\nSubscription count: 0\n'
    echo = popen_ros2(ros_env, 'topic', 'echo', TOPIC)
    try:
        LineReader(echo.stdout).documents(1, timeout_s=20.0)  # subscribed and receiving
        # Two other participants now: the CLI may discover one of them only at its next
        # periodic announcement (Fast DDS: every 3 s), so ask for a full discovery wait.
        verbose = ros2(ros_env, 'topic', 'info', TOPIC, '-v', '--spin-time', '3.5')
    finally:
        stop(echo)
    assert verbose.returncode == 0, verbose.stderr
    assert 'Publisher count: 1\n\n' in verbose.stdout
    assert 'Subscription count: 1\n\n' in verbose.stdout
    for line in ('Node name: talker', 'Endpoint type: PUBLISHER', 'Endpoint type: SUBSCRIPTION'):
        assert line + '\n' in verbose.stdout


@pytest.mark.ros
def test_topic_info_of_an_unknown_topic_fails_naming_it(ros_env):
    result = ros2(ros_env, 'topic', 'info', '/no/such/topic')
    assert result.returncode == 1
    assert result.stderr == "Unknown topic '/no/such/topic'\n"


@pytest.mark.ros
def test_the_cli_only_sees_its_own_ros_domain(talker, ros_env):
    with acquire_domain() as other:
        result = ros2(other.env(ros_env), 'topic', 'list')
    assert result.returncode == 0, result.stderr
    assert TOPIC not in result.stdout.splitlines()


@pytest.mark.ros
def test_run_execs_the_executable_with_its_ros_args_and_signals_reach_it(test_package):
    node = start_node([ros2_executable(), 'run', TEST_PACKAGE, 'talker', '--ros-args',
                       '-r', '__node:=renamed_talker', '-p', 'topic:=/renamed/state'],
                      test_package)
    try:
        cmdline = Path(f'/proc/{node.pid}/cmdline').read_bytes().split(b'\0')
        assert str(TALKER).encode() in cmdline  # the ros2 process became the node (exec)
        nodes = ros2(test_package, 'node', 'list')
        assert '/renamed_talker' in nodes.stdout.splitlines(), nodes
        node.send_signal(signal.SIGINT)
        assert node.wait(timeout=10) == 0       # the talker's own clean Ctrl-C exit
    finally:
        stop(node)


@pytest.mark.ros
def test_run_of_the_sim_clock_with_a_bad_parameter_exits_non_zero_naming_it(ros_env):
    result = ros2(ros_env, 'run', 'gnc_sim', 'sim_clock', '--ros-args', '-p', 'end_s:=-1.0',
                  '-p', "participants:=['plant']")
    assert result.returncode != 0
    assert 'end_s' in result.stderr and 'Traceback' not in result.stderr


def test_run_of_an_unknown_package_fails_clearly(ros_env):
    result = ros2(ros_env, 'run', 'no_such_package', 'talker')
    assert result.returncode == 1
    assert result.stderr.startswith("Package 'no_such_package' not found")


def test_run_of_an_unknown_executable_lists_the_package_executables(test_package):
    result = ros2(test_package, 'run', TEST_PACKAGE, 'talkr')
    assert result.returncode == 1
    assert f"No executable 'talkr' found in package '{TEST_PACKAGE}'" in result.stderr
    assert "did you mean 'talker'" in result.stderr
    assert 'its executables: talker ' in result.stderr and 'notes.txt' not in result.stderr


# Commands outside the subset, help ----------------------------------------------------------

@pytest.mark.parametrize('argv, name', [
    (['bag', 'record', '-a'], 'ros2 bag record'),
    (['param', 'load', '/plant', 'params.yaml'], 'ros2 param load'),
    (['service', 'find', 'std_srvs/srv/Trigger'], 'ros2 service find'),
    (['interface', 'proto', 'std_msgs/msg/String'], 'ros2 interface proto'),
    (['action', 'list'], 'ros2 action'),
    (['node', 'info', '/talker'], 'ros2 node info'),
])
def test_commands_outside_the_subset_exit_2_with_a_hint(argv, name):
    result = ros2(dict(os.environ), *argv)
    assert result.returncode == 2 and result.stdout == ''
    assert result.stderr == f"'{name}' {NO_ROS2CLI}\n"


def test_help_lists_the_subset():
    top = ros2(dict(os.environ), '--help')
    assert top.returncode == 0
    for command in ('bag', 'interface', 'node', 'param', 'run', 'service', 'topic'):
        assert re.search(rf'^  {command} ', top.stdout, re.MULTILINE), top.stdout
    echo = ros2(dict(os.environ), 'topic', 'echo', '--help')
    assert echo.returncode == 0
    for flag in ('--once', '--field', '--qos-reliability', '--timeout'):
        assert flag in echo.stdout
    nonsense = ros2(dict(os.environ), 'frobnicate')
    assert nonsense.returncode == 2 and "unknown command 'frobnicate'" in nonsense.stderr


# Pure parts ---------------------------------------------------------------------------------

def test_rate_window_reports_once_a_second_of_messages_like_ros2_topic_hz():
    window = rate.RateWindow(window_size=3)
    times = [0, 100, 200, 300, 400, 500, 600, 700, 800, 900, 1000, 1100, 1250]
    reports = []
    for t_ms in times:
        window.add(t_ms * 1_000_000)
        reports.append(window.report())
    due = [(t, r) for t, r in zip(times, reports) if r is not None]
    assert [t for t, _ in due] == [1100]   # first chance only arms the timer, as the real hz
    report = due[0][1]
    assert report.window == 3 and report.rate_hz == pytest.approx(10.0)
    assert report.text() == ('average rate: 10.000\n\tmin: 0.100s max: 0.100s '
                             'std dev: 0.00000s window: 3')
    window.add(1250 * 1_000_000)
    window.add(1000 * 1_000_000)           # time went backwards: statistics restart
    assert window.report() is None


def test_echo_text_matches_the_real_layout():
    from gnc_msgs.msg import DipoleCommand
    msg = DipoleCommand()
    msg.header.frame_id = 'body'
    msg.dipole_body_am2.x = 1e-05
    msg.saturated = [False, True, False]
    text = topic.echo_text(msg, None, csv=False)
    assert text.endswith('---\n') and '  x: 1.0e-05\n' in text
    assert yaml.safe_load(text[:-4])['dipole_body_am2']['x'] == 1e-05
    assert topic.echo_text(msg, 'saturated', csv=False) == '- false\n- true\n- false\n---\n'
    assert topic.echo_text(msg, 'header.frame_id', csv=False) == 'body\n---\n'
    assert topic.echo_text(msg, 'dipole_body_am2', csv=True) == '1e-05,0.0,0.0\n'
    assert topic.list_lines({'/b': ['x/msg/B'], '/a': ['x/msg/A']}, show_types=True) == [
        '/a [x/msg/A]', '/b [x/msg/B]']
    with pytest.raises(CliError):
        topic.field_path('..')


def test_supported_commands_are_checked_before_parsing():
    for argv in (['topic', 'echo', '/x'], ['run', 'pkg', 'exe', 'bag'], ['node', 'list'], []):
        cli_main.check_supported(argv)
    with pytest.raises(CliError) as error:
        cli_main.check_supported(['topic', 'type', '/x'])
    assert error.value.code == 2 and "'ros2 topic type'" in str(error.value)
    assert run.exec_command('/p/exe', ['--ros-args', '-r', 'a:=b'], "gdb -ex run --args") == [
        'gdb', '-ex', 'run', '--args', '/p/exe', '--ros-args', '-r', 'a:=b']
