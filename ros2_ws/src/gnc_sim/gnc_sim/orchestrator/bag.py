"""rosbag2 bags in MCAP storage, written from the serialized (CDR) messages as they travelled.

No rclpy here: the recorder hands over raw bytes and this module writes them unchanged with the
``mcap`` library, in the layout of rosbag2's MCAP storage plugin (profile ``ros2``, one schema per
type in ``ros2msg`` encoding, channels with message encoding ``cdr`` and the publishers' QoS), and
writes ``metadata.yaml`` as rosbag2 (Jazzy, metadata version 8) does, so that ``ros2 bag info``,
rosbags, Foxglove and PlotJuggler open it. Layout and guarantees: docs/results.md, "Bags".
"""

from __future__ import annotations

import json
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

METADATA_VERSION = 8          # what rosbag2 in Jazzy writes (offered_qos_profiles as a string)
ROS_DISTRO = 'jazzy'
STORAGE_ID = 'mcap'
SEPARATOR = '=' * 80          # between the definitions of ros2msg (rosbag2 docs/message_definition_encoding.md)
CHUNK_SIZE = 768 * 1024       # bytes of messages per MCAP chunk before it is closed
INFINITE_NS = 2**63 - 1       # RMW_DURATION_INFINITE [ns]
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_STAMP_TYPES = {'builtin_interfaces/msg/Time', 'std_msgs/msg/Header'}
_CDR_LE = b'\x00\x01'         # encapsulation of little-endian plain CDR (what Fast DDS sends)


def full_type_name(name: str, package: str = '') -> str:
    """'pkg/Type', 'pkg/msg/Type' or 'Type' (in ``package``) -> 'pkg/msg/Type'."""
    parts = name.split('/')
    if len(parts) == 1:
        return f'{package}/msg/{parts[0]}'
    return f'{parts[0]}/msg/{parts[-1]}'


def msg_file(type_name: str, suffix: str = '.msg') -> Path:
    """The installed ``share/<pkg>/msg/<Type>.msg`` (or ``.json``) of a message type."""
    from ament_index_python.packages import get_package_share_directory
    package, _, base = type_name.split('/')
    return Path(get_package_share_directory(package)) / 'msg' / f'{base}{suffix}'


def _fields(text: str) -> list[str]:
    """The type token of each field line of a .msg text, in order (comments and constants out)."""
    tokens = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        type_token, _, rest = line.partition(' ')
        if line and '=' not in rest:      # TYPE NAME=VALUE is a constant, not a field
            tokens.append(type_token)
    return tokens


def field_types(text: str, package: str) -> list[str]:
    """Full names of the non-primitive field types of a .msg text, in order."""
    found = []
    for token in _fields(text):
        base = re.sub(r'<=\d+', '', re.sub(r'\[[^\]]*\]$', '', token))
        if base not in _PRIMITIVES:
            found.append(full_type_name('std_msgs/Header' if base == 'Header' else base, package))
    return found


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema of a type: its .msg text, then each dependency once (depth first)
    as 80 '=', 'MSG: pkg/msg/Type' and its .msg text (what rosbag2 embeds in its MCAP files)."""
    root = msg_file(type_name).read_text()
    parts = [root.rstrip('\n')]
    seen = {type_name}
    pending = field_types(root, type_name.split('/')[0])
    while pending:
        dep = pending.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        text = msg_file(dep).read_text()
        parts.append(f'{SEPARATOR}\nMSG: {dep}\n{text.rstrip(chr(10))}')
        pending = field_types(text, dep.split('/')[0]) + pending
    return '\n'.join(parts) + '\n'


def type_hash(type_name: str) -> str:
    """The type's RIHS01 hash as rosidl generated it (``share/<pkg>/msg/<Type>.json``); '' if none."""
    try:
        hashes = json.loads(msg_file(type_name, '.json').read_text())['type_hashes']
    except (OSError, KeyError, ValueError):
        return ''
    return next((h['hash_string'] for h in hashes if h['type_name'] == type_name), '')


def stamped(type_name: str) -> bool:
    """True when the type's first field is a std_msgs/Header or a builtin_interfaces/Time, so its
    CDR bytes 4..12 are the stamp's sec (int32) and nanosec (uint32)."""
    if type_name == 'builtin_interfaces/msg/Time':
        return True
    tokens = _fields(msg_file(type_name).read_text())
    if not tokens or '[' in tokens[0]:
        return False
    first = field_types(tokens[0], type_name.split('/')[0])
    return bool(first) and first[0] in _STAMP_TYPES


def stamp_ns(data: bytes) -> int | None:
    """The leading stamp of a stamped message's CDR bytes [ns]; None if not little-endian CDR."""
    if len(data) < 12 or data[:2] != _CDR_LE:
        return None
    sec, nanosec = struct.unpack_from('<iI', data, 4)
    return sec * 1_000_000_000 + nanosec


def qos_dict(profile: Any) -> dict[str, Any]:
    """An rclpy QoSProfile -> rosbag2's (metadata version 8) QoS mapping: policies as rmw enum
    integers, durations as {sec, nsec}."""
    def duration(value) -> dict[str, int]:
        ns = getattr(value, 'nanoseconds', 0)
        sec, nsec = divmod(INFINITE_NS if ns <= 0 or ns >= INFINITE_NS else ns, 1_000_000_000)
        return {'sec': sec, 'nsec': nsec}
    return {'history': int(profile.history), 'depth': int(profile.depth),
            'reliability': int(profile.reliability), 'durability': int(profile.durability),
            'deadline': duration(profile.deadline), 'lifespan': duration(profile.lifespan),
            'liveliness': int(profile.liveliness),
            'liveliness_lease_duration': duration(profile.liveliness_lease_duration),
            'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions)}


def qos_text(profiles: list[dict[str, Any]]) -> str:
    """The ``offered_qos_profiles`` string of metadata version 8 (a YAML list, block style, as
    yaml-cpp writes it); sorted, so the order in which publishers were discovered does not show."""
    blocks = []
    for p in sorted(profiles, key=lambda d: json.dumps(d, sort_keys=True)):
        lines = []
        for key, value in p.items():
            if isinstance(value, dict):
                lines.append(f'{key}:')
                lines += [f'  {k}: {v}' for k, v in value.items()]
            else:
                lines.append(f'{key}: {str(value).lower() if isinstance(value, bool) else value}')
        blocks.append('- ' + '\n  '.join(lines))
    return '\n'.join(blocks)


@dataclass
class Channel:
    """One topic of a bag: its MCAP channel id and what metadata.yaml says about it."""

    topic: str
    type: str
    qos: str
    hash: str
    id: int
    count: int = 0
    sequence: int = 0


@dataclass
class Bag:
    """One rosbag2 bag folder being written: ``<dir>/metadata.yaml`` and ``<dir>/<name>_0.mcap``.

    Times are integer nanoseconds of sim time (the sim clock's epoch, usually 0 at the start).
    """

    dir: Path
    channels: dict[str, Channel] = field(default_factory=dict)
    _schemas: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None

    def __post_init__(self) -> None:
        from mcap.writer import CompressionType, Writer
        self.dir.mkdir(parents=True, exist_ok=True)
        self.file_name = f'{self.dir.name}_0.mcap'
        self._stream = open(self.dir / self.file_name, 'wb')
        # Uncompressed chunks, as rosbag2's default MCAP preset writes them (cheap to write).
        self._writer = Writer(self._stream, chunk_size=CHUNK_SIZE,
                              compression=CompressionType.NONE)
        self._writer.start(profile='ros2', library='gnc_sim.orchestrator.bag (mcap 1.6.0)')
        self.closed = False

    def add_topic(self, topic: str, type_name: str, qos: list[dict[str, Any]]) -> Channel:
        """Register a topic (once per topic; the schema once per type)."""
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg',
                data=message_definition(type_name).encode())
        text, digest = qos_text(qos), type_hash(type_name)
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schemas[type_name],
            metadata={'offered_qos_profiles': text, 'topic_type_hash': digest})
        channel = Channel(topic, type_name, text, digest, channel_id)
        self.channels[topic] = channel
        return channel

    def write(self, channel: Channel, log_ns: int, data: bytes) -> None:
        """One message as received (CDR bytes, unchanged); log and publish time = ``log_ns``."""
        channel.count += 1
        self._writer.add_message(channel_id=channel.id, log_time=log_ns, data=data,
                                 publish_time=log_ns, sequence=channel.sequence)
        channel.sequence += 1
        self.start_ns = log_ns if self.start_ns is None else min(self.start_ns, log_ns)
        self.end_ns = log_ns if self.end_ns is None else max(self.end_ns, log_ns)

    @property
    def message_count(self) -> int:
        return sum(c.count for c in self.channels.values())

    def flush(self) -> None:
        """Close the chunk in progress and push it to the file (a failed run keeps it)."""
        if not self.closed:
            self._writer.flush()

    def close(self) -> None:
        """Write the summary, the ``rosbag2`` metadata record and metadata.yaml."""
        if self.closed:
            return
        text = self.metadata_yaml()
        self._writer.add_metadata('rosbag2', {'serialized_metadata': _inner(text),
                                              'ROS_DISTRO': ROS_DISTRO})
        self._writer.finish()
        self._stream.close()
        self.closed = True
        tmp = self.dir / 'metadata.yaml.tmp'
        tmp.write_text(text)
        tmp.replace(self.dir / 'metadata.yaml')

    def metadata_yaml(self) -> str:
        """metadata.yaml with rosbag2's field names and layout (yaml-cpp block style)."""
        start = self.start_ns or 0
        duration = 0 if self.end_ns is None else self.end_ns - start
        lines = ['rosbag2_bagfile_information:', f'  version: {METADATA_VERSION}',
                 f'  storage_identifier: {STORAGE_ID}', '  duration:',
                 f'    nanoseconds: {duration}', '  starting_time:',
                 f'    nanoseconds_since_epoch: {start}',
                 f'  message_count: {self.message_count}', '  topics_with_message_count:']
        for c in sorted(self.channels.values(), key=lambda c: c.topic):   # not discovery order: reproducible
            lines += ['    - topic_metadata:', f'        name: {c.topic}', f'        type: {c.type}',
                      '        serialization_format: cdr',
                      f'        offered_qos_profiles: {json.dumps(c.qos)}',
                      f'        type_description_hash: {c.hash or json.dumps("")}',
                      f'      message_count: {c.count}']
        if not self.channels:
            lines[-1] += ' []'
        lines += ['  compression_format: ""', '  compression_mode: ""', '  relative_file_paths:',
                  f'    - {self.file_name}', '  files:', f'    - path: {self.file_name}',
                  '      starting_time:', f'        nanoseconds_since_epoch: {start}',
                  '      duration:', f'        nanoseconds: {duration}',
                  f'      message_count: {self.message_count}', '  custom_data: ~',
                  f'  ros_distro: {ROS_DISTRO}']
        return '\n'.join(lines) + '\n'

    def summary(self, run_dir: Path) -> dict[str, Any]:
        """What results.json lists about the bag."""
        return {'path': self.dir.relative_to(run_dir).as_posix(),
                'file': (self.dir / self.file_name).relative_to(run_dir).as_posix(),
                'storage': STORAGE_ID, 'serialization': 'cdr', 'messages': self.message_count,
                'topics': {t: {'type': c.type, 'messages': c.count}
                           for t, c in self.channels.items()}}


def _inner(text: str) -> str:
    """metadata.yaml without its top key (what rosbag2 stores in the MCAP ``rosbag2`` record)."""
    return '\n'.join(line[2:] for line in text.splitlines()[1:]) + '\n'
