"""The CLI's own ROS node and its view of the graph (the thin rclpy shell of the subset).

There is no ros2 daemon here, so every command starts a hidden node (``_ros2cli_<pid>``, in
the domain of ``ROS_DOMAIN_ID`` with the discovery range of ``ROS_AUTOMATIC_DISCOVERY_RANGE``,
like any node) and waits for discovery itself. Measured here, a new participant usually
discovers the existing ones within about 0.15 s of rclpy.init, but when Fast DDS misses the
first exchange with one of them it learns about it only at that one's next periodic
announcement (every 3 s by default, hence the bound ``DISCOVERY_MAX_S`` of the waits below;
every 0.5 s for the processes started through env.sh, which sets a Fast DDS profile,
``tools/fastdds-discovery.xml``: without it ``ros2 node list`` missed a node in 1 of 3 calls
under load, with it none of 9).

A graph that has been quiet for a moment is not yet complete: a node is seen first (its
participant's ``ros_discovery_info``), its writers and its readers after it, each kind in a
burst of its own, and under load the gap exceeded the quiet time (``ros2 topic info`` answered
2, 0 and 2 subscribers in three calls against one graph). So the waits also go on until every
visible node has both bursts in (``CliNode.complete``): a publisher (every rclpy node has
``/rosout`` and ``/parameter_events``) and a service (its parameter services: a reader each).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import time
from typing import Callable, Hashable, Iterator

from gnc_ros2cli.errors import CliError, Stopped

HIDDEN_NODE_PREFIX = '_ros2cli_'
DEFAULT_SPIN_TIME_S = 0.5   # minimum discovery wait, as ros2cli's direct node
# The graph must have been unchanged this long: longer than the announcement period of the
# participants started through env.sh (0.5 s, tools/fastdds-discovery.xml), so that every live
# participant has announced itself at least once within it, even one whose first exchange with
# this CLI was lost.
SETTLE_S = 0.6
DISCOVERY_MAX_S = 3.5       # > the Fast DDS announcement period (3 s)
# Waits that end in "not found" (a node, a service): two announcement periods plus a margin,
# since on a loaded machine a missed first exchange plus a late announcement exceeds 3.5 s
# (seen here at load 10). Waiting longer only costs time when the thing really is absent.
FIND_MAX_S = 7.0
POLL_S = 0.05
MAX_DOMAIN_ID = 232         # Fast DDS: larger ids give port numbers above 65535


def add_discovery_arguments(parser: argparse.ArgumentParser) -> None:
    """``--spin-time`` (and ``--no-daemon``, accepted for compatibility: there is no daemon)."""
    parser.add_argument(
        '--spin-time', type=non_negative_float, default=DEFAULT_SPIN_TIME_S, metavar='S',
        help='Minimum time to wait for discovery, in seconds (default: %(default)s; the wait '
             f'goes on until the graph has been quiet for {SETTLE_S} s, at most '
             f'{DISCOVERY_MAX_S} s or the spin time)')
    parser.add_argument('--no-daemon', action='store_true',
                        help='Accepted for compatibility (this subset never uses a daemon)')


def non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value >= 0.0:
        raise argparse.ArgumentTypeError(f"'{text}' is not a non-negative number of seconds")
    return value


class StopSignals:
    """SIGINT and SIGTERM recorded instead of raised, and turned into Stopped between spins.

    A KeyboardInterrupt raised wherever Python happens to be (for instance inside rclpy's
    conversion of a message it just took) surfaces as an unrelated RuntimeError, so the CLI
    installs no rclpy signal handlers and checks this flag after every spin (<= 0.1 s).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.received: int | None = None
        self._previous = {sig: signal.signal(sig, self._record) for sig in self.SIGNALS}

    def _record(self, signum: int, _frame) -> None:
        self.received = signum

    def check(self) -> None:
        if self.received is not None:
            raise Stopped(self.received)

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


class CliNode:
    """A hidden node plus a single-threaded executor to spin it."""

    def __init__(self, name: str | None = None) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        check_domain_id(os.environ.get('ROS_DOMAIN_ID', ''))
        self.stop_signals = StopSignals()
        try:
            rclpy.init(args=['ros2'], signal_handler_options=SignalHandlerOptions.NO)
            self.node = rclpy.create_node(name or f'{HIDDEN_NODE_PREFIX}{os.getpid()}',
                                          start_parameter_services=False, enable_rosout=False)
        except Exception as error:  # rclpy raises RCLError for a bad ROS_DOMAIN_ID and the like
            rclpy.try_shutdown()
            self.stop_signals.restore()
            raise CliError(f'cannot start the ROS node of the CLI (ROS_DOMAIN_ID='
                           f"{os.environ.get('ROS_DOMAIN_ID', '')!r}): {error}") from None
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self.node)

    def spin_once(self, timeout_s: float = POLL_S) -> None:
        """Run at most one callback; raises Stopped once SIGINT or SIGTERM arrived."""
        self.stop_signals.check()
        self._executor.spin_once(timeout_sec=timeout_s)
        self.stop_signals.check()

    def close(self) -> None:
        import rclpy
        self._executor.shutdown(timeout_sec=0.0)
        self.node.destroy_node()
        rclpy.try_shutdown()
        self.stop_signals.restore()

    # Graph queries -----------------------------------------------------------------------

    def topics(self) -> dict[str, list[str]]:
        """Topic name -> type names, as the graph has them now."""
        return dict(self.node.get_topic_names_and_types())

    def node_names(self) -> list[str]:
        """Fully qualified names of the nodes in the graph (this one included)."""
        return [join_name(ns, name) for name, ns in self.node.get_node_names_and_namespaces()]

    def services(self) -> dict[str, list[str]]:
        """Service name -> type names, as the graph has them now."""
        return dict(self.node.get_service_names_and_types())

    def has_other_nodes(self) -> bool:
        return len(self.node.get_node_names_and_namespaces()) > 1

    def incomplete_nodes(self) -> list[str]:
        """Visible nodes whose writers or readers have not been discovered yet: no publisher
        known, or no service (rclpy's parameter services, whose requests a reader takes)."""
        missing = []
        for name, namespace in self.node.get_node_names_and_namespaces():
            full = join_name(namespace, name)
            if is_hidden_node(full):
                continue
            try:
                has_writers = bool(self.node.get_publisher_names_and_types_by_node(name,
                                                                                   namespace))
                has_readers = bool(self.node.get_service_names_and_types_by_node(name,
                                                                                 namespace))
            except Exception:  # noqa: BLE001  (rclpy: the node left the graph meanwhile)
                continue
            if not (has_writers and has_readers):
                missing.append(full)
        return missing

    def complete(self) -> bool:
        """True once no visible node is missing its writers or readers (module docstring)."""
        return not self.incomplete_nodes()

    def expand(self, topic: str) -> str:
        """Fully qualified topic name (relative names resolve against '/'), validated."""
        from rclpy.exceptions import InvalidTopicNameException
        from rclpy.expand_topic_name import expand_topic_name
        from rclpy.validate_full_topic_name import validate_full_topic_name
        try:
            full = expand_topic_name(topic, self.node.get_name(), self.node.get_namespace())
            validate_full_topic_name(full)
        except (ValueError, InvalidTopicNameException) as error:
            raise CliError(f"invalid topic name '{topic}': {error}") from None
        return full

    # Waiting for discovery ---------------------------------------------------------------

    def settle(self, snapshot: Callable[[], Hashable], ready: Callable[[], bool],
               min_s: float, max_s: float | None = None) -> None:
        """Spin until ``ready()``, the graph ``complete()`` and ``snapshot()`` unchanged for
        SETTLE_S, after ``min_s``.

        Gives up (returns) after ``max_s`` (default: the larger of DISCOVERY_MAX_S, min_s).
        """
        max_s = max(DISCOVERY_MAX_S, min_s) if max_s is None else max_s
        start = last_change = time.monotonic()
        previous = None
        while True:
            self.spin_once()
            now = time.monotonic()
            current = snapshot()
            if current != previous:
                previous, last_change = current, now
            if now - start >= max_s:
                return
            if now - start >= min_s and now - last_change >= SETTLE_S and ready() and \
                    self.complete():
                return

    def graph_snapshot(self) -> Hashable:
        topics = tuple(sorted((name, tuple(types)) for name, types in self.topics().items()))
        return topics, tuple(sorted(self.node_names()))

    def wait_for_graph(self, min_s: float) -> None:
        """Discovery wait of the list commands: until other nodes are seen and quiet."""
        self.settle(self.graph_snapshot, self.has_other_nodes, min_s)

    def wait_for_topic(self, topic: str, timeout_s: float | None,
                       warn_after_s: float | None = None) -> list[str] | None:
        """Type names of ``topic`` once it is in the graph; None after ``timeout_s``.

        ``timeout_s`` None waits until Ctrl-C. After ``warn_after_s`` a warning goes to stderr.
        """
        start = time.monotonic()
        warned = warn_after_s is None
        while True:
            types = self.topics().get(topic)
            if types:
                return types
            elapsed = time.monotonic() - start
            if timeout_s is not None and elapsed >= timeout_s:
                return None
            if not warned and elapsed >= warn_after_s:
                print(f'WARNING: topic [{topic}] does not appear to be published yet; '
                      'waiting for it (Ctrl-C to stop)', file=sys.stderr, flush=True)
                warned = True
            self.spin_once()

    def wait_for_node(self, full_name: str, timeout_s: float) -> bool:
        """True once the node ``full_name`` is in the graph; False after ``timeout_s``."""
        return self.wait_until(lambda: full_name in self.node_names(), timeout_s)

    def wait_for_service(self, name: str, timeout_s: float) -> list[str] | None:
        """Type names of service ``name`` once it is in the graph; None after ``timeout_s``."""
        self.wait_until(lambda: name in self.services(), timeout_s)
        return self.services().get(name)

    def call(self, srv_type, name: str, request, timeout_s: float | None = None,
             ready_s: float = DISCOVERY_MAX_S):
        """The response of service ``name`` to ``request``; CliError if none comes.

        Waits up to ``ready_s`` for the server to match (a service seen in the graph may not
        be matched yet), then up to ``timeout_s`` (None: until Ctrl-C) for the answer.
        """
        client = self.node.create_client(srv_type, name)
        try:
            if not self.wait_until(client.service_is_ready, ready_s):
                raise CliError(f"Service '{name}' is not available (waited {ready_s} s)")
            future = client.call_async(request)
            if not self.wait_until(future.done, timeout_s):
                raise CliError(f"No response from service '{name}' within {timeout_s} s")
            if future.exception() is not None:
                raise CliError(f"Exception while calling service '{name}': "
                               f'{future.exception()!r}')
            return future.result()
        finally:
            self.node.destroy_client(client)

    def wait_until(self, condition: Callable[[], bool], timeout_s: float | None) -> bool:
        """Spin until ``condition()``; False after ``timeout_s`` (None: until Ctrl-C)."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while not condition():
            if deadline is not None and time.monotonic() >= deadline:
                return False
            self.spin_once()
        return True


def check_domain_id(text: str) -> None:
    """CliError for a ROS_DOMAIN_ID Fast DDS cannot map to ports (it would exit the process)."""
    if text.strip() == '':
        return
    try:
        domain_id = int(text)
    except ValueError:
        domain_id = -1
    if not 0 <= domain_id <= MAX_DOMAIN_ID:
        raise CliError(f"ROS_DOMAIN_ID='{text}' is not a domain id in 0..{MAX_DOMAIN_ID} (the "
                       'range Fast DDS maps to UDP ports)')


def join_name(namespace: str, name: str) -> str:
    return namespace + ('' if namespace.endswith('/') else '/') + name


def is_hidden_node(full_name: str) -> bool:
    return full_name.rsplit('/', 1)[-1].startswith('_')


@contextlib.contextmanager
def cli_node(name: str | None = None) -> Iterator[CliNode]:
    """A CliNode (hidden unless ``name`` is given) for one command; always shut down after."""
    node = CliNode(name)
    try:
        yield node
    finally:
        node.close()
    node.stop_signals.check()  # a Ctrl-C during the last graph queries still stops the command
