"""``ros2 bag info`` and ``ros2 bag play`` of the workspace's subset, on a recorded demo run.

The run's bag is read independently with the ``mcap`` library (its summary and messages); info
must print those numbers in rosbag2's layout; play must republish every message byte for byte
on its topic (a subscriber in this process, in a leased domain), /clock advancing through the
recorded ticks, and with ``--clock`` the player's own clock instead.
"""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest

from gnc_ros2cli import bag as bag_cli
from test_ros2cli import ros2, ros2_executable
from _test_node import TestProcessNode

END_S = 2.0
TICKS = 21
TOPICS = {'/clock': 'rosgraph_msgs/msg/Clock',
          '/demo/attitude_state': 'gnc_msgs/msg/AttitudeState',
          '/demo/dipole_command': 'gnc_msgs/msg/DipoleCommand',
          '/parameter_changes': 'rcl_interfaces/msg/ParameterEvent',
          '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}   # each node's final health counts


def read_mcap(bag: Path) -> tuple[dict[str, int], list[tuple[str, int, bytes]]]:
    """mcap: ({topic: message count of the summary}, [(topic, log ns, data)] in log order)."""
    from mcap.reader import make_reader
    (mcap_file,) = bag.glob('*.mcap')
    with open(mcap_file, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        counts = {c.topic: summary.statistics.channel_message_counts.get(cid, 0)
                  for cid, c in summary.channels.items()}
        messages = [(c.topic, m.log_time, m.data)
                    for _, c, m in reader.iter_messages(log_time_order=True)]
    return counts, messages


@pytest.fixture(scope='module')
def recorded(tmp_path_factory) -> Path:
    from gnc_sim.orchestrator import load_scenario, run_scenario
    out = tmp_path_factory.mktemp('bagcli') / 'run'
    spec = load_scenario('demo', overrides=[f'sim_clock.end_s={END_S}'])
    # Multi-process: the recorder gets each message over Fast DDS as another process would (a
    # payload padded to a multiple of 4 bytes; in-process the same message arrives unpadded).
    result = run_scenario(spec, out=out, progress=False)
    assert result.ok, result.results.get('failure')
    return out / 'bag'


def test_info_prints_the_bag_in_rosbag2_layout(recorded):
    result = ros2({**__import__('os').environ}, 'bag', 'info', str(recorded))
    assert result.returncode == 0, result.stderr
    counts, messages = read_mcap(recorded)
    assert set(counts) == set(TOPICS)
    end_ns = max(m[1] for m in messages)
    size = (recorded / 'bag_0.mcap').stat().st_size
    lines = result.stdout.split('\n')
    assert lines[:6] == ['', 'Files:             bag_0.mcap',
                         f'Bag size:          {size / 1024:.1f} KiB', 'Storage id:        mcap',
                         'ROS Distro:        jazzy', 'Duration:          2.000000000s']
    assert end_ns == round(END_S * 1e9) and min(m[1] for m in messages) == 0
    assert lines[6].startswith('Start:             ') and lines[6].endswith(' (0.000000000)')
    assert lines[7].startswith('End:               ') and lines[7].endswith(' (2.000000000)')
    assert lines[8] == f'Messages:          {len(messages)}'
    topic_lines = [line[19:] for line in lines[9:9 + len(TOPICS)]]
    assert lines[9].startswith('Topic information: ')
    assert all(line.startswith(' ' * 19) for line in lines[10:9 + len(TOPICS)])
    assert topic_lines == [f'Topic: {t} | Type: {TOPICS[t]} | Count: {counts[t]} | '
                           'Serialization Format: cdr' for t in sorted(TOPICS)]
    assert lines[9 + len(TOPICS):] == ['Service:           0', 'Service information: ', '']
    names = ros2({**__import__('os').environ}, 'bag', 'info', '-t', str(recorded))
    assert names.stdout.split() == sorted(TOPICS)


def test_info_of_a_folder_without_a_bag_names_it(recorded):
    result = ros2({**__import__('os').environ}, 'bag', 'info', str(recorded.parent))
    assert result.returncode == 1 and result.stdout == ''
    assert result.stderr == (f"No bag at '{recorded.parent}': no metadata.yaml there (a run "
                             f'folder? its bag is {recorded}){chr(10)}')


class Listener(TestProcessNode):
    """Raw subscriptions (reliable, transient-local, deep) to the played topics."""

    def __init__(self, domain_id: int, topics: dict[str, str]) -> None:
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from gnc_ros2cli.topic import message_class
        super().__init__(domain_id, 'bag_listener')
        self.received: dict[str, list[bytes]] = {t: [] for t in topics}
        for topic, type_name in topics.items():
            durable = topic != '/clock'
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if durable
                             else DurabilityPolicy.VOLATILE)
            self.node.create_subscription(message_class(type_name), topic,
                                          lambda data, t=topic: self.received[t].append(data),
                                          qos, raw=True)


def play(env, listener: Listener, *args: str) -> subprocess.CompletedProcess:
    """``ros2 bag play ARGS`` while the listener spins; its result once it ended."""
    proc = subprocess.Popen([ros2_executable(), 'bag', 'play', *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        listener.spin_until(lambda: proc.poll() is not None, 120.0, 'the end of ros2 bag play')
        listener.spin_for(1.0)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.ros
def test_play_republishes_every_message_as_recorded_with_the_sim_time_on_clock(
        recorded, ros_domain, ros_env):
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    _, messages = read_mcap(recorded)
    listener = Listener(ros_domain.domain_id, {t: TOPICS[t] for t in
                                               ('/clock', '/demo/dipole_command')})
    try:
        started = time.monotonic()
        result = play(ros_env, listener, str(recorded), '-r', '4', '-d', '3')
        wall = time.monotonic() - started
    finally:
        listener.close()
    assert result.returncode == 0, result.stderr
    assert result.stderr.startswith(f'Playing {recorded}: {len(messages)} messages on {len(TOPICS)} topics')
    for topic in ('/clock', '/demo/dipole_command'):
        assert listener.received[topic] == [m[2] for m in messages if m[0] == topic], topic
    ticks = [deserialize_message(d, Clock).clock for d in listener.received['/clock']]
    assert [t.sec * 10**9 + t.nanosec for t in ticks] == [k * 100_000_000 for k in range(TICKS)]
    assert wall >= 3.0 + END_S / 4          # the delay, then 2 s of bag time at rate 4


@pytest.mark.ros
def test_play_with_clock_publishes_the_player_time_and_only_the_topics_asked(
        recorded, ros_domain, ros_env):
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    _, messages = read_mcap(recorded)
    listener = Listener(ros_domain.domain_id, {t: TOPICS[t] for t in
                                               ('/clock', '/demo/dipole_command',
                                                '/demo/attitude_state')})
    try:
        result = play(ros_env, listener, str(recorded), '--clock', '20', '--topics',
                      '/demo/attitude_state', '-d', '3')
    finally:
        listener.close()
    assert result.returncode == 0, result.stderr
    assert listener.received['/demo/dipole_command'] == []
    assert listener.received['/demo/attitude_state'] == [
        m[2] for m in messages if m[0] == '/demo/attitude_state']
    stamps = [(lambda c: c.sec * 10**9 + c.nanosec)(deserialize_message(d, Clock).clock)
              for d in listener.received['/clock']]
    # 2 s of bag time at 20 Hz: about 40 ticks of the player's clock, increasing, within the bag
    assert 20 <= len(stamps) <= 60 and stamps == sorted(set(stamps)), stamps
    assert 0 <= stamps[0] < 500_000_000 and 1_500_000_000 < stamps[-1] <= 2_000_000_000


def test_play_refuses_a_topic_not_in_the_bag(recorded):
    result = ros2({**__import__('os').environ}, 'bag', 'play', str(recorded), '--topics', '/x')
    assert result.returncode == 1
    assert result.stderr == f'Topic(s) not in the bag: /x (see ros2 bag info {recorded})\n'


@pytest.mark.parametrize('size, text', [(0, '0 B'), (1023, '1023 B'), (1024, '1.0 KiB'),
                                        (28_877, '28.2 KiB'), (5 * 1024**3, '5.0 GiB')])
def test_file_sizes_read_as_rosbag2_prints_them(size, text):
    assert bag_cli.file_size_text(size) == text
