"""The recorder: a participant in the orchestrator's process that writes one CSV per topic.

``CsvSink`` is the ROS-free part (rows -> file). ``Recorder`` is the thin ROS shell: a node named
``recorder`` that subscribes reliably to every recorded topic and to ``/clock/status``, and takes
part in lockstep (so the clock cannot outrun it) or, in paced and fast mode, just counts ticks.
"""

from __future__ import annotations

import csv
import time
from pathlib import Path
from typing import Any, Callable

from gnc_sim import msgconv

from .scenario import RecordSpec

# Reader history per recorded topic. Lockstep keeps the recorder within a tick or two of the
# clock, so this depth is never reached; it only absorbs bursts in paced and fast mode.
RECORD_DEPTH = 1000


class CsvSink:
    """One CSV file; the first row fixes the columns (``msgconv.flatten`` keys, field order)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.rows: list[dict[str, Any]] = []
        self.dropped_columns: set[str] = set()
        self._handle = open(path, 'w', newline='')
        self._writer: csv.DictWriter | None = None
        self._columns: set[str] = set()

    def write(self, row: dict[str, Any]) -> None:
        """Append a row; keys missing from the header are dropped (and remembered)."""
        if self._writer is None:
            self._writer = csv.DictWriter(self._handle, fieldnames=list(row), restval='',
                                          extrasaction='ignore', lineterminator='\n')
            self._writer.writeheader()
            self._columns = set(row)
        if row.keys() != self._columns:           # the usual row has exactly the header's keys
            self.dropped_columns |= row.keys() - self._columns
        self._writer.writerow(row)
        self.rows.append(row)

    def flush(self) -> None:
        if not self._handle.closed:
            self._handle.flush()

    def close(self) -> None:
        if not self._handle.closed:
            self._handle.close()


def read_csv(path: Path) -> list[dict[str, str]]:
    """Rows of a recorded CSV as strings (for tests and figures that read files)."""
    with open(path, newline='') as handle:
        return list(csv.DictReader(handle))


class Recorder:
    """ROS side of the recording; owns its node. Call ``subscribe`` once topic types are known."""

    def __init__(self, context, params_file: Path, run_dir: Path, lockstep: bool) -> None:
        from rclpy.node import Node
        self.node = Node('recorder', context=context,
                         cli_args=['--ros-args', '--params-file', str(params_file)])
        self.run_dir = run_dir
        self.sinks: dict[str, CsvSink] = {}
        self.types: dict[str, str] = {}
        self.durability: dict[str, str] = {}
        self.incompatible: set[str] = set()
        self.matched: dict[str, int] = {}
        self.ticks_seen = 0
        self.last_tick_ns: int | None = None
        self.first_tick_monotonic: float | None = None
        self.last_tick_monotonic: float | None = None
        self.last_message_monotonic = time.monotonic()
        self.status: dict[str, Any] | None = None
        self.status_monotonic: float | None = None
        self.backwards: list[tuple[int, int]] = []
        self._subscriptions = []
        self._status_subscription()
        self.participant = self._tick_source(lockstep)

    def _tick_source(self, lockstep: bool):
        if lockstep:
            from gnc_sim.lockstep import LockstepParticipant
            return LockstepParticipant(self.node, self._on_tick)
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        qos = QoSProfile(depth=RECORD_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self._subscriptions.append(self.node.create_subscription(
            Clock, '/clock', lambda msg: self._on_tick(msgconv.stamp_ns(msg.clock)), qos))
        return None

    def _status_subscription(self) -> None:
        from gnc_msgs.msg import ClockStatus
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._subscriptions.append(self.node.create_subscription(
            ClockStatus, '/clock/status', self._on_status, qos))

    def _on_status(self, msg) -> None:
        self.status = msgconv.to_plain(msg)
        self.status_monotonic = time.monotonic()

    def _on_tick(self, t_ns: int) -> bool:
        """Lockstep ``on_tick``: count the tick and acknowledge it at once."""
        now = time.monotonic()
        if self.last_tick_ns is not None and t_ns < self.last_tick_ns:
            self.backwards.append((self.last_tick_ns, t_ns))
        elif t_ns != self.last_tick_ns:
            self.ticks_seen += 1
        self.last_tick_ns = t_ns
        self.first_tick_monotonic = self.first_tick_monotonic or now
        self.last_tick_monotonic = now
        return True

    def publishers(self, topic: str) -> list[tuple[str, bool]]:
        """(message type, transient-local?) of each publisher of ``topic`` in the graph now.

        Publishers only: a topic that so far has only subscribers is not there yet.
        """
        from rclpy.qos import DurabilityPolicy
        return [(p.topic_type, p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL)
                for p in self.node.get_publishers_info_by_topic(topic)]

    def subscribe(self, spec: RecordSpec, type_name: str, durable: bool) -> None:
        """Record ``spec.topic`` (message type ``type_name``) into its CSV.

        Reliable and deep; ``durable`` (transient-local, to be chosen when every publisher
        offers it) delivers what was published before the two ends had matched.
        """
        from rclpy.event_handler import SubscriptionEventCallbacks
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        msg_type = msgconv.import_message_type(type_name)
        path = self.run_dir / spec.csv_name
        path.parent.mkdir(exist_ok=True)
        sink = CsvSink(path)
        self.sinks[spec.topic] = sink
        self.types[spec.topic] = type_name
        self.durability[spec.topic] = 'transient_local' if durable else 'volatile'
        self.matched[spec.topic] = 0
        qos = QoSProfile(depth=RECORD_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if durable
                         else DurabilityPolicy.VOLATILE)
        events = SubscriptionEventCallbacks(matched=self._on_matched(spec.topic),
                                            incompatible_qos=self._on_incompatible(spec.topic))
        self._subscriptions.append(self.node.create_subscription(
            msg_type, spec.topic, self._on_message(sink, msgconv.flattener(msg_type)), qos,
            event_callbacks=events))

    def _on_matched(self, topic: str) -> Callable:
        def callback(status) -> None:
            self.matched[topic] = status.current_count
        return callback

    def _on_incompatible(self, topic: str) -> Callable:
        def callback(_status) -> None:
            self.incompatible.add(topic)
        return callback

    def warnings(self) -> list[str]:
        """What went wrong in the recording without failing the run."""
        notes = [f"recorded topic '{t}': a publisher's QoS is incompatible with the recorder's "
                 f'(reliable, {self.durability[t]}); its messages were not recorded'
                 for t in sorted(self.incompatible)]
        notes += [f"recorded topic '{t}': no message received" for t, s in self.sinks.items()
                  if not s.rows]
        notes += [f"recorded topic '{t}': columns {sorted(s.dropped_columns)} appeared after the "
                  'first row and are not in the CSV' for t, s in self.sinks.items()
                  if s.dropped_columns]
        return notes

    def _on_message(self, sink: CsvSink, flatten: Callable) -> Callable:
        """The topic's callback: the row by ``flatten`` (``msgconv.flattener`` of its type)."""
        def callback(msg) -> None:
            sink.write(flatten(msg))
            self.last_message_monotonic = time.monotonic()
        return callback

    def records(self) -> dict[str, list[dict[str, Any]]]:
        """{topic: rows} of everything recorded (the ``records`` argument of figures)."""
        return {topic: sink.rows for topic, sink in self.sinks.items()}

    def flush(self) -> None:
        for sink in self.sinks.values():
            sink.flush()

    def close(self) -> None:
        for sink in self.sinks.values():
            sink.close()
        self.node.destroy_node()
