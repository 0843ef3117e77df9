"""The recorder: a participant in the orchestrator's process that writes the bags and the CSVs.

``CsvSink`` is the ROS-free part (rows -> file); ``bag.Bag`` writes the rosbag2 bags. ``Recorder``
is the thin ROS shell: a node named ``recorder`` that takes every recorded or bagged topic as
serialized CDR bytes (raw subscriptions), writes those bytes unchanged into its bag and, for a topic
in ``scenario.record``, deserializes them once for the CSV row. It also subscribes to
``/clock/status`` and takes part in lockstep (so the clock cannot outrun it) or, in paced and fast
mode, just counts ticks. With a live view (``--foxglove``, live.LiveView) each message's bytes are
also forwarded to it, and each tick; without one the callbacks are the same as ever.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from gnc_sim import msgconv

from . import bag as bag_mod
from .scenario import WALL_DIR, RecordSpec

# Reader history per recorded topic. Lockstep keeps the recorder within a tick or two of the
# clock, so this depth is never reached; it only absorbs bursts in paced and fast mode.
RECORD_DEPTH = 1000
MAIN_BAG, WALL_BAG = 'bag', 'wall'     # the reproducible bag (<run>/bag), the wall one (<run>/wall/bag)
CLOCK_TOPIC = '/clock'
# Topics several nodes publish on at the same sim time (each node's /diagnostics counts at the last
# tick, parameter changes of several nodes at one tick): their arrival order is the machine's, so
# the reproducible bag and the CSV write the messages of one log time in the order of their CDR
# bytes (each names its node). They are held until a later log time arrives or the recording
# closes; a periodic flush leaves them held, so a recorder killed outright loses at most that one
# tick of them.
SEVERAL_PUBLISHERS = frozenset({'/diagnostics', '/parameter_changes'})
# Topics of the graph whose messages depend on wall timing, so they go to the wall bag: the
# clock's periodic status, the acknowledgements (repeated when a tick is resent) and parked
# notes (sent when an input comes after its tick), the nodes' log (wall-clock text and timing)
# and parameter events (sent at start-up, before or after the recorder joined).
WALL_TOPICS = frozenset({'/clock/status', '/clock/ack', '/clock/parked', '/rosout',
                         '/parameter_events'})


class CsvSink:
    """One CSV file; the first row fixes the columns (``msgconv.flatten`` keys, field order)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.rows = 0                # rows written (kept on disk only: memory stays flat in a long run)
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
        self.rows += 1

    def read_back(self, msg_type) -> list[dict[str, Any]]:
        """Every row written, read from the file with each column's type (msgconv.row_reader)."""
        self.flush()
        parse = msgconv.row_reader(msg_type)
        return [parse(row) for row in read_csv(self.path)] if self.rows else []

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


@dataclass
class Route:
    """Where the messages of one subscribed topic go: a CSV (a ``scenario.record`` topic) and/or
    a bag channel. ``stamped``: the log time is the message's leading stamp (bag.stamped)."""

    topic: str
    type_name: str
    msg_type: Any
    sink: CsvSink | None
    bag: str | None
    channel: bag_mod.Channel | None
    stamped: bool
    late: bool = False
    last_ns: int | None = None
    # SEVERAL_PUBLISHERS topics: the messages of log time held_ns, not yet in the bag or the CSV
    held: list[bytes] = field(default_factory=list)
    held_ns: int | None = None
    # write(log ns, bytes): to the bag channel and the CSV (set by Recorder._on_message)
    write: Callable[[int, bytes], None] | None = None


class Recorder:
    """ROS side of the recording; owns its node. Call ``subscribe`` once topic types are known."""

    def __init__(self, context, params_file: Path, run_dir: Path, lockstep: bool,
                 live=None) -> None:
        from rclpy.node import Node
        self.node = Node('recorder', context=context,
                         cli_args=['--ros-args', '--params-file', str(params_file)])
        self.run_dir = run_dir
        self.sinks: dict[str, CsvSink] = {}
        self.routes: dict[str, Route] = {}
        self.bags: dict[str, bag_mod.Bag] = {}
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
        self.live = live
        self._subscriptions = []
        self.health: dict[str, dict[str, Any]] = {}   # node -> its last counts (gnc_sim.health)
        self.health_received: dict[str, int] = {}     # node -> /diagnostics messages received
        self.health_final: set[str] = set()           # nodes whose end-of-run counts arrived
        self._status_subscription()
        self._health_subscription()
        self.participant = self._tick_source(lockstep)
        from gnc_sim.lockstep import refuse_undeclared
        refuse_undeclared(self.node, "the orchestrator's recorder")   # a typo in its section

    def _tick_source(self, lockstep: bool):
        on_tick = self._on_tick if self.live is None else self._on_tick_live
        if lockstep:
            from gnc_sim.lockstep import LockstepParticipant
            return LockstepParticipant(self.node, on_tick, follow=True)   # no reason for a tick of its own
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        qos = QoSProfile(depth=RECORD_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self._subscriptions.append(self.node.create_subscription(
            Clock, '/clock', lambda msg: on_tick(msgconv.stamp_ns(msg.clock)), qos))
        return None

    def _on_tick_live(self, t_ns: int) -> bool:
        """``_on_tick`` (the acknowledgement first: the clock waits for it), then the live view."""
        acknowledged = self._on_tick(t_ns)
        self.live.tick(t_ns)
        return acknowledged

    def _status_subscription(self) -> None:
        from gnc_msgs.msg import ClockStatus
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._subscriptions.append(self.node.create_subscription(
            ClockStatus, '/clock/status', self._on_status, qos))

    def _health_subscription(self) -> None:
        """Every node's run health on /diagnostics (reliable, transient-local: the last counts of
        each node, even those published before this subscription matched)."""
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from gnc_sim.health import DIAGNOSTICS_TOPIC
        qos = QoSProfile(depth=RECORD_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._subscriptions.append(self.node.create_subscription(
            DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics, qos))

    def _on_diagnostics(self, msg) -> None:
        from gnc_sim.health import from_status_values, is_final
        for status in msg.status:
            level = status.level if isinstance(status.level, int) else ord(status.level)
            values = [(kv.key, kv.value) for kv in status.values]
            entry = from_status_values(level, values)
            if is_final(values):
                self.health_final.add(status.name)
            # one writer per node, reliable: its messages arrive in order, the last is the newest
            self.health[status.name] = entry
            self.health_received[status.name] = self.health_received.get(status.name, 0) + 1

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

    def connection_graph(self) -> dict[str, tuple[list[str], list[str]]]:
        """topic -> (publishing nodes, subscribing nodes), full node names, of every topic the
        recorder takes (the live view's Topic Graph)."""
        def names(infos) -> list[str]:
            return sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos})
        return {topic: (names(self.node.get_publishers_info_by_topic(topic)),
                        names(self.node.get_subscriptions_info_by_topic(topic)))
                for topic in self.routes}

    def graph_topics(self) -> list[tuple[str, str]]:
        """(topic, type) of every topic with publishers and one type, sorted by name (hidden
        topics, as ``ros2 bag record -a`` leaves them out, are left out)."""
        found = []
        for topic, _types in sorted(self.node.get_topic_names_and_types()):
            if any(part.startswith('_') for part in topic.split('/')):
                continue
            types = {p.topic_type for p in self.node.get_publishers_info_by_topic(topic)}
            if len(types) == 1:
                found.append((topic, types.pop()))
        return found

    def subscribe(self, topic: str, type_name: str, durable: bool,
                  record: RecordSpec | None = None, bag: str | None = None,
                  late: bool = False) -> None:
        """Take ``topic`` (message type ``type_name``) as CDR bytes: into its CSV when ``record``
        is given, into bag ``bag`` (MAIN_BAG, WALL_BAG) unless None.

        Reliable and deep (best effort when a publisher offers only that, so it still connects);
        ``durable`` (transient-local, to be chosen when every publisher offers it) delivers what
        was published before the two ends had matched.
        """
        from rclpy.event_handler import SubscriptionEventCallbacks
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        msg_type = msgconv.import_message_type(type_name)
        offered = [p.qos_profile for p in self.node.get_publishers_info_by_topic(topic)]
        sink = self._sink(record) if record is not None else None
        channel = self._channel(bag, topic, type_name, offered) if bag else None
        route = Route(topic, type_name, msg_type, sink, bag, channel,
                      bag_mod.stamped(type_name), late)
        forward = self.live.forwarder(topic, type_name) if self.live is not None else None
        self.routes[topic] = route
        self.types[topic] = type_name
        self.durability[topic] = 'transient_local' if durable else 'volatile'
        self.matched[topic] = 0
        best_effort = any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered)
        qos = QoSProfile(depth=RECORD_DEPTH,
                         reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                         else ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if durable
                         else DurabilityPolicy.VOLATILE)
        events = SubscriptionEventCallbacks(matched=self._on_matched(topic),
                                            incompatible_qos=self._on_incompatible(topic))
        self._subscriptions.append(self.node.create_subscription(
            msg_type, topic, self._on_message(route, forward), qos, event_callbacks=events,
            raw=True))

    def _sink(self, spec: RecordSpec) -> CsvSink:
        path = self.run_dir / spec.csv_name
        path.parent.mkdir(exist_ok=True)
        sink = CsvSink(path)
        self.sinks[spec.topic] = sink
        return sink

    def _bag(self, name: str) -> bag_mod.Bag:
        """The bag ``name``, created on first use (<run>/bag, <run>/wall/bag)."""
        if name not in self.bags:
            folder = self.run_dir / 'bag' if name == MAIN_BAG else self.run_dir / WALL_DIR / 'bag'
            self.bags[name] = bag_mod.Bag(folder)
        return self.bags[name]

    def _channel(self, name: str, topic: str, type_name: str, offered) -> bag_mod.Channel:
        # One entry per distinct offered profile (rosbag2 lists one per publisher): how many of a
        # topic's publishers (each node's /diagnostics, say) the recorder has discovered when it
        # subscribes is a race, and the reproducible bag's metadata must not depend on it.
        # Several distinct ones are listed in a fixed order, not in the order of discovery.
        distinct = {json.dumps(profile, sort_keys=True): profile for profile in map(bag_mod.qos_dict, offered)}
        return self._bag(name).add_topic(topic, type_name, [distinct[key] for key in sorted(distinct)])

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
        notes += [f"bagged topic '{r.topic}' appeared after the clock had started: recorded from "
                  f'then on, in {WALL_DIR}/bag' for r in self.routes.values() if r.late]
        return notes

    def _on_message(self, route: Route, forward: Callable[[int, bytes], None] | None) -> Callable:
        """The callback of one raw subscription: bytes -> bag (unchanged) and CSV row, then, with
        a live view, ``forward`` (log time, bytes). Without one the recording callback is used
        as it is, so the live view costs nothing when it is off."""
        from rclpy.serialization import deserialize_message
        flatten = msgconv.flattener(route.msg_type) if route.sink is not None else None

        def write(log_ns: int, data: bytes) -> None:
            if route.channel is not None:
                self._to_bag(route, log_ns, data)
            if route.sink is not None:
                route.sink.write(flatten(deserialize_message(data, route.msg_type)))
        route.write = write

        def record(data: bytes) -> int:
            log_ns = bag_mod.stamp_ns(data) if route.stamped else None
            if log_ns is None:          # no leading stamp: the sim time at reception
                log_ns = self.last_tick_ns or 0
            if route.topic in SEVERAL_PUBLISHERS:
                self._hold(route, log_ns, data)
            else:
                write(log_ns, data)
            self.last_message_monotonic = time.monotonic()
            return log_ns

        if forward is None:
            return record

        def record_and_forward(data: bytes) -> None:
            forward(record(data), data)
        return record_and_forward

    def _to_bag(self, route: Route, log_ns: int, data: bytes) -> None:
        """A repeat of a tick already written (the clock resends a tick whose acknowledgements
        are late: wall timing) goes to the wall bag, so that the reproducible bag holds each tick
        once."""
        if route.topic == CLOCK_TOPIC and route.bag == MAIN_BAG and route.last_ns is not None \
                and log_ns <= route.last_ns:
            wall = self._bag(WALL_BAG)
            channel = wall.channels.get(CLOCK_TOPIC) or wall.add_topic(
                CLOCK_TOPIC, route.type_name, [])
            wall.write(channel, log_ns, data)
            return
        route.last_ns = log_ns
        self.bags[route.bag].write(route.channel, log_ns, data)

    def _hold(self, route: Route, log_ns: int, data: bytes) -> None:
        """A message of a SEVERAL_PUBLISHERS topic: held with the others of its log time, which
        are written once a later log time arrives."""
        if route.held_ns is not None and log_ns != route.held_ns:
            self._release(route)
        route.held_ns = log_ns
        route.held.append(data)

    def _release(self, route: Route) -> None:
        """Write the held messages of one log time in the order of their bytes (SEVERAL_PUBLISHERS)."""
        for data in sorted(route.held):
            route.write(route.held_ns, data)
        route.held.clear()
        route.held_ns = None

    def records(self) -> dict[str, list[dict[str, Any]]]:
        """{topic: rows} of everything recorded (the ``records`` argument of figures), read back
        from the CSVs with their field types: the recorder keeps no rows in memory."""
        return {topic: sink.read_back(self.routes[topic].msg_type) if sink.rows else []
                for topic, sink in self.sinks.items()}

    def bag_summaries(self) -> dict[str, dict[str, Any]]:
        """results.json's ``bags``: {'bag': {...}, 'wall': {...}} (bag.Bag.summary)."""
        return {name: {**b.summary(self.run_dir), 'reproducible': name == MAIN_BAG}
                for name, b in sorted(self.bags.items())}

    def flush(self) -> None:
        for sink in self.sinks.values():
            sink.flush()
        for bag in self.bags.values():
            bag.flush()

    def release_held(self) -> None:
        """The nodes have stopped: write the held messages of SEVERAL_PUBLISHERS topics."""
        for route in self.routes.values():
            if route.held:
                self._release(route)

    def close(self) -> None:
        self.release_held()
        for sink in self.sinks.values():
            sink.close()
        for bag in self.bags.values():
            bag.close()
        self.node.destroy_node()
