"""``ros2 topic pub``: publish a message given as YAML, once, N times or at a rate until Ctrl-C.

Options, defaults and output as the real ros2topic verb (Jazzy): 'Waiting for at least N
matching subscription(s)...', 'publisher: beginning loop', 'publishing #k: <message repr>'.
One difference, on purpose: the wait for matching subscriptions (default: 1 with ``--once`` or
``--times``) is bounded by ``--max-wait-time-secs`` (default MATCH_WAIT_S here, unbounded in
ros2cli); after it the message is published anyway, with a warning on stderr.
"""

from __future__ import annotations

import argparse
import sys
import time

from gnc_ros2cli import qos, values
from gnc_ros2cli.errors import EXIT_USAGE, CliError
from gnc_ros2cli.graph import FIND_MAX_S, cli_node
from gnc_ros2cli.topic import message_class, positive_float

# Matching needs participant discovery (usually ~0.15 s, 3 s when Fast DDS misses the first
# announcement) and then endpoint discovery: FIND_MAX_S covers both with a margin.
MATCH_WAIT_S = FIND_MAX_S
ACK_WAIT_S = 2.0       # a reliable last message: wait this long for the readers' acks


def non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError('value must be a non-negative integer')
    return value


def non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value >= 0.0:
        raise argparse.ArgumentTypeError('value must be a non-negative number')
    return value


def add_pub_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('topic_name', help="Name of the ROS topic to publish to (e.g. '/chatter')")
    parser.add_argument('message_type', help="Type of the ROS message (e.g. 'std_msgs/String')")
    group = parser.add_mutually_exclusive_group()
    group.add_argument('values', nargs='?', default='{}',
                       help='Values to fill the message with in YAML format (e.g. "data: Hello '
                            'World"), otherwise the message will be published with default '
                            'values')
    group.add_argument('--stdin', action='store_true', help='Read values from standard input')
    parser.add_argument('-r', '--rate', metavar='N', type=positive_float, default=1.0,
                        help='Publishing rate in Hz (default: 1)')
    parser.add_argument('-p', '--print', metavar='N', type=int, default=1,
                        help='Only print every N-th published message (default: 1)')
    once = parser.add_mutually_exclusive_group()
    once.add_argument('-1', '--once', action='store_true', help='Publish one message and exit')
    once.add_argument('-t', '--times', type=non_negative_int, default=0,
                      help='Publish this number of times and then exit')
    parser.add_argument('-w', '--wait-matching-subscriptions', type=non_negative_int,
                        default=None,
                        help='Wait until finding the specified number of matching '
                             'subscriptions. Defaults to 1 when using "-1"/"--once"/"--times", '
                             'otherwise defaults to 0.')
    parser.add_argument('--max-wait-time-secs', type=positive_float, default=MATCH_WAIT_S,
                        help='Maximum time in seconds to wait for matching subscriptions '
                             '(default: %(default)s; then the message is published anyway)')
    parser.add_argument('--keep-alive', metavar='N', type=non_negative_float, default=0.1,
                        help='Keep publishing node alive for N seconds after the last msg '
                             '(default: 0.1)')
    parser.add_argument('-n', '--node-name', help='Name of the created publishing node')
    qos.add_qos_arguments(parser, action='publish', default_profile='system_default')


def publishing_text(count: int, msg) -> str:
    return f'publishing #{count}: {msg!r}\n'


def incompatible_qos_callbacks():
    """Publisher event callbacks that report an incompatible QoS as ros2topic does."""
    from rclpy.event_handler import PublisherEventCallbacks
    from rclpy.qos import qos_policy_name_from_kind

    def report(event) -> None:
        print(f'Incompatible QoS Policy detected: '
              f'{qos_policy_name_from_kind(event.last_policy_kind)}', file=sys.stderr, flush=True)
    return PublisherEventCallbacks(incompatible_qos=report)


def wait_for_subscriptions(cli, publisher, topic: str, wanted: int, max_s: float) -> None:
    """Spin until ``wanted`` subscriptions match the publisher, at most ``max_s``."""
    if wanted <= 0:
        return
    print(f'Waiting for at least {wanted} matching subscription(s)...', flush=True)
    if not cli.wait_until(lambda: publisher.get_subscription_count() >= wanted, max_s):
        print(f'WARNING: {publisher.get_subscription_count()} matching subscription(s) on '
              f"'{topic}' after {max_s} s; publishing anyway", file=sys.stderr, flush=True)


class Loop:
    """The timer callback: fills the message (a 'now' stamp is taken at each publish),
    publishes it and prints every ``print_nth``-th one."""

    def __init__(self, publisher, make_message, print_nth: int) -> None:
        self.publisher, self.make_message, self.print_nth = publisher, make_message, print_nth
        self.count = 0

    def __call__(self) -> None:
        msg = self.make_message()
        self.count += 1
        if self.print_nth > 0 and self.count % self.print_nth == 0:
            print(publishing_text(self.count, msg), flush=True)
        self.publisher.publish(msg)


def wanted_subscriptions(args: argparse.Namespace, times: int) -> int:
    """``-w N``; by default 1 when a fixed number of messages is sent (as ros2cli), else 0."""
    if args.wait_matching_subscriptions is not None:
        return args.wait_matching_subscriptions
    return 1 if times else 0


def pub_main(args: argparse.Namespace) -> int:
    from builtin_interfaces.msg import Time
    if args.once and args.times:
        raise CliError('Cannot pass both -1 and -t <times>', EXIT_USAGE)
    times = 1 if args.once else args.times
    cls = message_class(args.message_type)
    text = sys.stdin.read() if args.stdin else args.values
    values.filled(cls, text, now=Time)   # bad YAML or fields fail before any ROS node starts
    with cli_node(args.node_name) as cli:
        topic = cli.expand(args.topic_name)
        publisher = cli.node.create_publisher(cls, topic, qos.profile_from_args(args),
                                              event_callbacks=incompatible_qos_callbacks())
        now = lambda: cli.node.get_clock().now().to_msg()  # noqa: E731
        wait_for_subscriptions(cli, publisher, topic, wanted_subscriptions(args, times),
                               args.max_wait_time_secs)
        print('publisher: beginning loop', flush=True)
        loop = Loop(publisher, lambda: values.filled(cls, text, now), args.print)
        loop()                      # the first one at once, not one period later
        timer = cli.node.create_timer(1.0 / args.rate, loop)
        cli.wait_until(lambda: times and loop.count >= times, None)
        timer.cancel()                           # no more messages while the last one drains
        finish(cli, publisher, args.keep_alive)
    return 0


def finish(cli, publisher, keep_alive_s: float) -> None:
    """Let the last message reach its readers before the node goes away."""
    from rclpy.duration import Duration
    if publisher.get_subscription_count():   # (with no reader it would wait the full time)
        publisher.wait_for_all_acked(Duration(seconds=ACK_WAIT_S))   # at once if best effort
    end = time.monotonic() + keep_alive_s
    cli.wait_until(lambda: time.monotonic() >= end, None)
