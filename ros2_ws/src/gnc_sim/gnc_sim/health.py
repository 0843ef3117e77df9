"""Run health of a node: counts of rejections and fallbacks by kind, logged and on /diagnostics.

Every gnc node keeps one :class:`Health`. A rejection or a fallback is counted under a *kind*
(``nan``, ``stale``, ``ahead``, ``wrong_frame``, ``wrong_sender``, ...) and logged with its text:
the first ``LOG_FIRST`` of each kind (a node may choose more), then every ``LOG_EVERY``-th,
each with the running count.
A kind is a *warning* (something was wrong: bad input, a fallback) unless the node names it
*informational* (designed behaviour such as a saturating law clipping its command, or plain
activity such as commands sent); only warnings turn a run into ``ok_with_warnings``
(docs/trust.md).

The counts go out the ROS-standard way: ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics``
with one ``DiagnosticStatus`` per node: ``name`` = the node's name, ``level`` OK or WARN (any
warning count > 0), ``message`` a one-line summary, ``values`` one ``KeyValue`` per kind
(the count as text), ``<kind> from <sender>`` per sender where one is known (``wrong_sender``),
``warnings`` = the node's warning kinds with a count, comma-separated, and on the end-of-run
publish ``final`` = ``true`` (the orchestrator waits for it).

Determinism (lockstep runs are bit-identical, the bag records ``/diagnostics``): the array is
published only from the lockstep tick (``LockstepParticipant`` calls :meth:`Health.on_tick`
before the node works on a new tick), stamped with that tick's sim time, and only when a
*warning* count changed since the last publish, so a clean run publishes nothing while it
ticks; and once at the end (:meth:`Health.final`, from ``lockstep.run_node`` or the
in-process host), stamped with the last tick, with every count. QoS: reliable, transient-local,
depth 1, so a late subscriber (the orchestrator) gets each node's last counts, and the final
publish waits until its subscribers have it.

``summary_line`` and ``from_status_values`` are plain functions (no ROS) the orchestrator uses.
"""

from __future__ import annotations

from typing import Any, Iterable

DIAGNOSTICS_TOPIC = '/diagnostics'
LOG_FIRST = 5            # log each of the first LOG_FIRST rejections of a kind
LOG_EVERY = 1000         # then every LOG_EVERY-th
WARNINGS_KEY = 'warnings'
FINAL_KEY = 'final'      # KeyValue ('final', 'true') on the end-of-run publish only
SENDER_SEPARATOR = ' from '
FINAL_ACK_TIMEOUT_S = 1.0


def diagnostics_qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Health:
    """Counts by kind for one node; logs each, publishes them on /diagnostics.

    :param node: the rclpy node.
    :param informational: kinds that are not faults (never a warning).
    :param kinds: kinds listed (with 0) from the start, so the counts show what is checked.
    :param log_first: how many of each kind are logged before only every LOG_EVERY-th is.
    """

    def __init__(self, node, informational: Iterable[str] = (),
                 kinds: Iterable[str] = (), log_first: int = LOG_FIRST) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        self.node = node
        self.informational = frozenset(informational)
        self.log_first = log_first
        self.counts: dict[str, int] = {k: 0 for k in kinds}
        self.senders: dict[str, dict[str, int]] = {}
        self._published_warnings: dict[str, int] | None = None   # warning counts last published
        self._last_tick_ns = 0
        self._type = DiagnosticArray
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, diagnostics_qos())
        node._gnc_health = self

    # -- counting --------------------------------------------------------------------------
    def is_warning(self, kind: str) -> bool:
        return kind not in self.informational

    def count(self, kind: str, sender: str | None = None) -> int:
        """Count one of ``kind`` (quietly); returns the running count."""
        n = self.counts.get(kind, 0) + 1
        self.counts[kind] = n
        if sender is not None:
            per = self.senders.setdefault(kind, {})
            per[sender] = per.get(sender, 0) + 1
        return n

    def reject(self, kind: str, text: str, sender: str | None = None) -> None:
        """Count and log (error for a warning kind, info for an informational one)."""
        n = self.count(kind, sender)
        if n <= self.log_first or n % LOG_EVERY == 0:
            line = f'{text} [{kind}: {n} so far]'
            if self.is_warning(kind):
                self.node.get_logger().error(line)
            else:
                self.node.get_logger().info(line)

    def warnings(self) -> dict[str, int]:
        return {k: n for k, n in sorted(self.counts.items()) if n and self.is_warning(k)}

    # -- publishing ------------------------------------------------------------------------
    def on_tick(self, t_ns: int) -> None:
        """Called at each new tick: publish if a warning count changed since the last publish."""
        self._last_tick_ns = t_ns
        warnings = self.warnings()
        if warnings != (self._published_warnings or {}):
            self._publish(t_ns)

    def final(self) -> None:
        """The last counts, stamped with the last tick; waits (1 s at most) for delivery, then
        logs them (the node's end-of-run line)."""
        try:
            self._publish(self._last_tick_ns, final=True)
            from rclpy.duration import Duration
            self._pub.wait_for_all_acked(Duration(seconds=FINAL_ACK_TIMEOUT_S))
        except Exception as exc:  # noqa: BLE001 - a shut-down context: still log the counts
            self.node.get_logger().warn(f'final health counts not published: {exc!r}')
        self.node.get_logger().info(f'health at end: {summary_line(self.counts, self.warnings())}'
                                    + _senders_text(self.senders))

    def _publish(self, t_ns: int, final: bool = False) -> None:
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
        array = self._type()
        array.header.stamp.sec, array.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
        status = DiagnosticStatus()
        warnings = self.warnings()
        status.level = DiagnosticStatus.WARN if warnings else DiagnosticStatus.OK
        status.name = self.node.get_name()
        status.message = summary_line(self.counts, warnings)
        values = [KeyValue(key=k, value=str(n)) for k, n in sorted(self.counts.items())]
        for kind, per in sorted(self.senders.items()):
            values += [KeyValue(key=f'{kind}{SENDER_SEPARATOR}{s}', value=str(n))
                       for s, n in sorted(per.items())]
        values.append(KeyValue(key=WARNINGS_KEY, value=','.join(warnings)))
        if final:
            values.append(KeyValue(key=FINAL_KEY, value='true'))
        status.values = values
        array.status = [status]
        self._pub.publish(array)
        self._published_warnings = warnings


def summary_line(counts: dict[str, int], warnings: dict[str, int]) -> str:
    """'ok (commands 300, saturated 12)' or '2 warnings: wrong_sender 2 (commands 300)'."""
    info = ', '.join(f'{k} {n}' for k, n in sorted(counts.items()) if n and k not in warnings)
    info = f' ({info})' if info else ''
    if not warnings:
        return 'ok' + info
    total = sum(warnings.values())
    listed = ', '.join(f'{k} {n}' for k, n in warnings.items())
    return f'{total} warning{"s" if total != 1 else ""}: {listed}{info}'


def _senders_text(senders: dict[str, dict[str, int]]) -> str:
    parts = [f'{kind} from {s}: {n}' for kind, per in sorted(senders.items())
             for s, n in sorted(per.items())]
    return f'; {"; ".join(parts)}' if parts else ''


def is_final(values: list[tuple[str, str]]) -> bool:
    return (FINAL_KEY, 'true') in values


def from_status_values(level: int, values: list[tuple[str, str]]) -> dict[str, Any]:
    """A node's DiagnosticStatus (level, [(key, value)]) -> results.json's health entry:
    ``{level: ok|warn, counts: {kind: n}, warnings: {kind: n}, senders: {kind: {sender: n}}}``."""
    counts: dict[str, int] = {}
    senders: dict[str, dict[str, int]] = {}
    warning_kinds: list[str] = []
    for key, value in values:
        if key == WARNINGS_KEY:
            warning_kinds = [k for k in value.split(',') if k]
            continue
        if key == FINAL_KEY:
            continue
        try:
            n = int(value)
        except ValueError:
            continue
        kind, sep, sender = key.partition(SENDER_SEPARATOR)
        if sep:
            senders.setdefault(kind, {})[sender] = n
        else:
            counts[kind] = n
    warnings = {k: counts.get(k, 0) for k in warning_kinds if counts.get(k, 0)}
    return {'level': 'warn' if warnings or level >= 1 else 'ok', 'counts': counts,
            'warnings': warnings, 'senders': senders}


def log_configuration(node) -> None:
    """One readable block: every parameter of ``node`` with its effective value, sorted."""
    try:
        params = sorted(node._parameters.items())
    except AttributeError:
        return
    lines = [f'  {name} = {param.value!r}' for name, param in params]
    node.get_logger().info(f'configuration of {node.get_name()} ({len(lines)} parameters):\n'
                           + '\n'.join(lines))
