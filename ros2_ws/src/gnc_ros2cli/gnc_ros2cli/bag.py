"""``ros2 bag info BAG`` and ``ros2 bag play BAG``, read with rosbags (0.11.9, pinned).

``info`` prints what rosbag2's (Jazzy) ``ros2 bag info`` prints, in its layout: files, bag size,
storage id, ROS distro, duration, start and end (local time and seconds since the epoch of the
bag's clock: sim time for this project's bags), messages, and per topic its type, message count
and serialization format.

``play`` republishes the bag's messages as they were recorded (the CDR bytes, not re-encoded),
each on its topic with its type and the QoS its publishers offered (reliable and
transient-local where every recorded publisher was), paced by their log times (``-r RATE``
faster or slower). A bag of this project holds ``/clock`` (the sim clock's ticks), so the
replay carries the run's sim time on ``/clock`` by itself; ``--clock [HZ]`` publishes the
player's time on ``/clock`` instead (as rosbag2 does, default 40 Hz), the recorded ``/clock``
then left out.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from gnc_ros2cli.errors import CliError
from gnc_ros2cli.graph import non_negative_float
from gnc_ros2cli.topic import positive_float

NS_PER_S = 1_000_000_000
INDENT = 19                    # rosbag2's: the longest label ('Topic information: ') + 0
CLOCK_TOPIC = '/clock'
DEFAULT_CLOCK_HZ = 40.0        # rosbag2 play --clock without a frequency
ACK_WAIT_S = 2.0               # at the end: reliable messages still unacknowledged, at most


# Arguments -----------------------------------------------------------------------------------

def add_info_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag_path', help='Bag to open (the folder with metadata.yaml)')
    parser.add_argument('-t', '--topic-name', action='store_true',
                        help='Only display topic names.')


def add_play_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag_path', help='Bag to open (the folder with metadata.yaml)')
    parser.add_argument('-r', '--rate', type=positive_float, default=1.0,
                        help='rate at which to play back messages. Valid range > 0.0.')
    parser.add_argument('--topics', nargs='+', default=[], metavar='TOPIC',
                        help='Space-delimited list of topics to play.')
    parser.add_argument('--clock', type=positive_float, nargs='?', const=DEFAULT_CLOCK_HZ,
                        default=None, metavar='HZ',
                        help='Publish to /clock at a specific frequency in Hz, to act as a ROS '
                             f'Time Source. Value must be positive. Defaults to not publishing '
                             f'(here: the recorded /clock is played); without a value: '
                             f'{DEFAULT_CLOCK_HZ:g} Hz. The recorded /clock is then left out.')
    parser.add_argument('-l', '--loop', action='store_true',
                        help='enables loop playback when playing a bagfile: it starts back at '
                             'the beginning on reaching the end and plays indefinitely.')
    parser.add_argument('-d', '--delay', type=non_negative_float, default=0.0, metavar='S',
                        help='Sleep duration before play (each loop), in seconds. Negative '
                             'durations invalid.')
    parser.add_argument('--start-offset', type=non_negative_float, default=0.0, metavar='S',
                        help='Start the playback player this many seconds into the bag file.')


# Reading -------------------------------------------------------------------------------------

def bag_folder(text: str) -> Path:
    """The bag folder named on the command line; CliError if there is no bag there."""
    path = Path(text)
    if path.is_file() and path.name == 'metadata.yaml':
        path = path.parent
    if not (path / 'metadata.yaml').is_file():
        hint = (f' (a run folder? its bag is {path / "bag"})'
                if (path / 'bag' / 'metadata.yaml').is_file() else '')
        raise CliError(f"No bag at '{text}': no metadata.yaml there{hint}")
    return path


def open_reader(path: Path):
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError
    try:
        reader = Reader(path)
        reader.open()
    except (ReaderError, OSError, ValueError) as error:
        raise CliError(f"Cannot open the bag '{path}': {error}") from None
    return reader


def metadata(path: Path) -> dict:
    """The ``rosbag2_bagfile_information`` mapping of metadata.yaml (names rosbags keeps to
    itself: the storage id and the relative file paths)."""
    import yaml
    return yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


# ros2 bag info -------------------------------------------------------------------------------

def file_size_text(size: int) -> str:
    """rosbag2's format_file_size: B without decimals, then KiB, MiB, ... with one."""
    value, index = float(size), 0
    units = ['B', 'KiB', 'MiB', 'GiB', 'TiB']
    while value >= 1024 and index < 4:
        value /= 1024
        index += 1
    return f'{value:.0f} {units[index]}' if index == 0 else f'{value:.1f} {units[index]}'


def seconds_text(t_ns: int) -> str:
    sec, nsec = divmod(t_ns, NS_PER_S)
    return f'{sec}.{nsec:09d}'


def time_point_text(t_ns: int) -> str:
    """'Jan  1 1970 00:00:02.000000000 (2.000000000)': local time, then seconds."""
    sec, nsec = divmod(t_ns, NS_PER_S)
    local = time.localtime(sec)
    return (f"{time.strftime('%b', local)} {local.tm_mday:2d} {local.tm_year} "
            f"{time.strftime('%H:%M:%S', local)}.{nsec:09d} ({seconds_text(t_ns)})")


def info_text(files: list[str], bag_size: int, storage_id: str, ros_distro: str,
              start_ns: int, duration_ns: int, messages: int,
              topics: list[tuple[str, str, int, str]]) -> str:
    """The text of ``ros2 bag info`` (topics: name, type, count, serialization format)."""
    pad = ' ' * INDENT
    lines = ['', 'Files:             ' + (f'\n{pad}'.join(files) if files else ''),
             f'Bag size:          {file_size_text(bag_size)}',
             f'Storage id:        {storage_id}',
             f'ROS Distro:        {ros_distro or "unknown"}',
             f'Duration:          {seconds_text(duration_ns)}s',
             f'Start:             {time_point_text(start_ns)}',
             f'End:               {time_point_text(start_ns + duration_ns)}',
             f'Messages:          {messages}']
    rows = [f'Topic: {name} | Type: {type_name} | Count: {count} | Serialization Format: {fmt}'
            for name, type_name, count, fmt in topics]
    lines.append('Topic information: ' + (f'\n{pad}'.join(rows) if rows else ''))
    lines += ['Service:           0', 'Service information: ']
    return '\n'.join(lines) + '\n'


def info_main(args: argparse.Namespace) -> int:
    path = bag_folder(args.bag_path)
    reader = open_reader(path)
    try:
        meta = metadata(path)
        topics = [(c.topic, c.msgtype, c.msgcount, c.ext.serialization_format)
                  for c in reader.connections]
        if args.topic_name:
            print('\n'.join(t[0] for t in topics))
            return 0
        count = reader.message_count
        start = reader.start_time if count else 0
        duration = reader.end_time - 1 - reader.start_time if count else 0   # rosbags: end + 1
        files = [str(f) for f in meta.get('relative_file_paths', [])]
        size = sum((path / Path(f).name).stat().st_size for f in files)
        sys.stdout.write(info_text(files, size, meta.get('storage_identifier', ''),
                                   reader.ros_distro or '', start, duration, count, topics))
    finally:
        reader.close()
    return 0


# ros2 bag play -------------------------------------------------------------------------------

def playback_qos(offered):
    """The QoS the player offers on a topic from what its recorded publishers offered
    (rosbags Qos): reliable / transient-local only where every one of them was."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    reliable = bool(offered) and all(q.reliability.value == 1 for q in offered)
    durable = bool(offered) and all(q.durability.value == 1 for q in offered)
    depth = max([q.depth for q in offered] + [10])
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if durable
                      else DurabilityPolicy.VOLATILE)


class Player:
    """Publishes one pass of a bag's messages, paced on the wall clock; optional /clock."""

    def __init__(self, cli, reader, connections, args: argparse.Namespace) -> None:
        from gnc_ros2cli.topic import message_class
        from rosgraph_msgs.msg import Clock
        self.cli, self.reader, self.connections, self.args = cli, reader, connections, args
        self.publishers = {}
        for connection in connections:
            if connection.topic not in self.publishers:
                self.publishers[connection.topic] = cli.node.create_publisher(
                    message_class(connection.msgtype), connection.topic,
                    playback_qos(connection.ext.offered_qos_profiles))
        self.clock_pub = None
        if args.clock is not None:
            from rclpy.qos import QoSProfile
            self.clock_pub = cli.node.create_publisher(Clock, CLOCK_TOPIC, QoSProfile(depth=100))
            self._clock = Clock()
        self.published = 0

    def play_once(self) -> None:
        """One pass: the messages from start + start_offset, each at its time / rate."""
        args = self.args
        start_ns = self.reader.start_time + round(args.start_offset * NS_PER_S)
        self._wait_until(time.monotonic() + args.delay, None)
        wall0 = time.monotonic()
        next_clock = wall0 if self.clock_pub is not None else None
        for connection, log_ns, data in self.reader.messages(connections=self.connections,
                                                              start=start_ns):
            due = wall0 + (log_ns - start_ns) / NS_PER_S / args.rate
            next_clock = self._wait_until(due, next_clock, wall0, start_ns)
            self.publishers[connection.topic].publish(bytes(data))
            self.published += 1

    def _wait_until(self, wall: float, next_clock: float | None, wall0: float = 0.0,
                    start_ns: int = 0) -> float | None:
        """Spin until ``wall`` (monotonic s), publishing the player's /clock when due."""
        while True:
            now = time.monotonic()
            if now >= wall:              # (so the player's time never passes the next message)
                return next_clock
            if next_clock is not None and now >= next_clock:
                play_ns = start_ns + round((now - wall0) * self.args.rate * NS_PER_S)
                self._clock.clock.sec, self._clock.clock.nanosec = divmod(play_ns, NS_PER_S)
                self.clock_pub.publish(self._clock)
                next_clock += 1.0 / self.args.clock
                if next_clock <= now:        # late (a loaded machine): skip, do not burst
                    next_clock = now + 1.0 / self.args.clock
            until = wall if next_clock is None else min(wall, next_clock)
            self.cli.spin_once(min(max(until - now, 0.0), 0.1))

    def finish(self) -> None:
        """Let reliable messages reach the subscribers that match before the node goes."""
        from rclpy.duration import Duration
        for publisher in self.publishers.values():
            if publisher.get_subscription_count():
                publisher.wait_for_all_acked(Duration(seconds=ACK_WAIT_S))


def play_main(args: argparse.Namespace) -> int:
    from gnc_ros2cli.graph import cli_node
    path = bag_folder(args.bag_path)
    reader = open_reader(path)
    try:
        connections = [c for c in reader.connections
                       if (not args.topics or c.topic in args.topics)
                       and not (args.clock is not None and c.topic == CLOCK_TOPIC)]
        unknown = sorted(set(args.topics) - {c.topic for c in reader.connections})
        if unknown:
            raise CliError(f"Topic(s) not in the bag: {', '.join(unknown)} (see ros2 bag info "
                           f'{args.bag_path})')
        if not connections:          # (and rosbags would read every topic for an empty list)
            raise CliError('Nothing to play: the recorded /clock is left out with --clock, and '
                           'no other topic was selected')
        count = sum(c.msgcount for c in connections)
        span_ns = reader.end_time - 1 - reader.start_time if reader.message_count else 0
        print(f'Playing {path}: {count} messages on {len(connections)} topics, '
              f'{seconds_text(span_ns)} s of bag time at rate {args.rate:g}'
              + (f', /clock at {args.clock:g} Hz' if args.clock is not None else ''),
              file=sys.stderr, flush=True)
        with cli_node('rosbag2_player') as cli:
            player = Player(cli, reader, connections, args)
            player.play_once()
            while args.loop:
                player.play_once()
            player.finish()
    finally:
        reader.close()
    return 0
