"""``ros2 topic list | echo | hz | info``: output and flags as the real ros2topic verbs."""

from __future__ import annotations

import argparse
import sys
import time

from gnc_ros2cli import qos
from gnc_ros2cli.errors import EXIT_USAGE, CliError
from gnc_ros2cli.graph import DISCOVERY_MAX_S, add_discovery_arguments, cli_node
from gnc_ros2cli.rate import RateWindow

DEFAULT_WINDOW_SIZE = 10000
WARN_AFTER_S = DISCOVERY_MAX_S  # tell the user we are waiting for a topic after this long


# Argument parsers --------------------------------------------------------------------------

def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value <= 0:
        raise argparse.ArgumentTypeError('value must be a positive integer')
    return value


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value > 0.0:
        raise argparse.ArgumentTypeError('value must be a positive number')
    return value


def add_list_arguments(parser: argparse.ArgumentParser) -> None:
    add_discovery_arguments(parser)
    parser.add_argument('-t', '--show-types', action='store_true',
                        help='Additionally show the topic type')
    parser.add_argument('-c', '--count-topics', action='store_true',
                        help='Only display the number of topics discovered')
    parser.add_argument('--include-hidden-topics', '-a', '--all', action='store_true',
                        help='Consider hidden topics as well')
    parser.add_argument('-v', '--verbose', action='store_true',
                        help='List full details about each topic')


def add_echo_arguments(parser: argparse.ArgumentParser) -> None:
    add_discovery_arguments(parser)
    parser.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    parser.add_argument('message_type', nargs='?',
                        help="Type of the ROS message (e.g. 'std_msgs/msg/String'); found from "
                             'the graph when not given')
    qos.add_qos_arguments(parser)
    parser.add_argument('--csv', action='store_true',
                        help='Output all recursive fields separated by commas (e.g. for '
                             'plotting)')
    parser.add_argument('--field', type=str, default=None,
                        help="Echo a selected field of a message. Use '.' to select sub-fields "
                             "(e.g. 'header.stamp.sec')")
    parser.add_argument('--once', action='store_true',
                        help='Print the first message received and then exit.')
    parser.add_argument('--timeout', metavar='N', type=positive_float, default=None,
                        help='Set a timeout in seconds for waiting')


def add_hz_arguments(parser: argparse.ArgumentParser) -> None:
    add_discovery_arguments(parser)
    parser.description = (
        'Print the average receiving rate to screen.\n\nnote:\n  This rate reflects the '
        'receiving rate on subscription, which might be affected by platform resources and '
        "QoS configuration, and may not exactly match the publisher's rate.")
    parser.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    parser.add_argument('--window', '-w', dest='window_size', type=positive_int,
                        default=DEFAULT_WINDOW_SIZE, metavar='WINDOW',
                        help='window size, in # of messages, for calculating rate '
                             '(default: %(default)s)')
    parser.add_argument('--wall-time', dest='use_wtime', action='store_true',
                        help='calculates rate using wall time (always the case here: the CLI '
                             'node does not use sim time)')


def add_info_arguments(parser: argparse.ArgumentParser) -> None:
    add_discovery_arguments(parser)
    parser.add_argument('topic_name', help="Name of the ROS topic to get info (e.g. '/chatter')")
    parser.add_argument('--verbose', '-v', action='store_true',
                        help='Prints detailed information like the node name, node namespace, '
                             'topic type, GUID and QoS Profile of the publishers and '
                             'subscribers to this topic')


# Pure formatting -----------------------------------------------------------------------------

def list_lines(topics: dict[str, list[str]], show_types: bool) -> list[str]:
    """Lines of ``ros2 topic list [-t]``: sorted names, optionally ' [type, ...]'."""
    return [name + (f" [{', '.join(types)}]" if show_types else '')
            for name, types in sorted(topics.items())]


def verbose_list_text(rows: list[tuple[str, list[str], int, int]], publishers: bool) -> str:
    """One block of ``ros2 topic list -v`` from (name, types, n_pub, n_sub) rows."""
    kind = 'publisher' if publishers else 'subscriber'
    text = ('Published' if publishers else 'Subscribed') + ' topics:\n'
    for name, types, n_pub, n_sub in rows:
        count = n_pub if publishers else n_sub
        if count:
            text += f" * {name} [{', '.join(types)}] {count} {kind}{'s' if count > 1 else ''}\n"
    return text


def field_path(field: str | None) -> str | None:
    """``--field`` value checked for emptiness ('.' or '' select nothing)."""
    if field is None:
        return None
    if not [part for part in field.split('.') if part]:
        raise CliError(f"Invalid field value '{field}'", EXIT_USAGE)
    return field


def value_text(value) -> str:
    """YAML text of a message or of one field's value (scalars bare, arrays as '- x' lines)."""
    from gnc_sim import msgconv
    if msgconv.is_message(value):
        return msgconv.to_yaml(value)
    plain = msgconv.to_plain(value)
    wrapped = msgconv.to_yaml({'v': plain})  # reuse msgconv's scalar and list layout
    if isinstance(plain, list):
        return wrapped.split('\n', 1)[1] if plain else '[]\n'
    return wrapped[len('v: '):]


def csv_text(value) -> str:
    """One ``--csv`` line: every leaf field in order, comma separated."""
    from gnc_sim import msgconv
    if msgconv.is_message(value):
        return ','.join(str(v) for v in msgconv.flatten(value).values()) + '\n'
    plain = msgconv.to_plain(value)
    return (','.join(str(v) for v in plain) if isinstance(plain, list) else str(plain)) + '\n'


def echo_text(msg, field: str | None, csv: bool) -> str:
    """What ``ros2 topic echo`` prints for one message (YAML then '---', or a CSV line)."""
    from gnc_sim import msgconv
    value = msgconv.get_field(msg, field) if field else msg
    return csv_text(value) if csv else value_text(value) + '---\n'


def info_lines(type_names: list[str], n_pub: int, n_sub: int) -> list[str]:
    type_text = type_names[0] if len(type_names) == 1 else str(type_names)
    return [f'Type: {type_text}', f'Publisher count: {n_pub}', f'Subscription count: {n_sub}']


# Verbs ---------------------------------------------------------------------------------------

def list_main(args: argparse.Namespace) -> int:
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
    with cli_node() as cli:
        cli.wait_for_graph(args.spin_time)
        topics = {name: types for name, types in cli.topics().items()
                  if args.include_hidden_topics or not topic_or_service_is_hidden(name)}
        rows = [(name, types, cli.node.count_publishers(name), cli.node.count_subscribers(name))
                for name, types in sorted(topics.items())] if args.verbose else []
    if args.count_topics:
        print(len(topics))
    elif args.verbose:
        print(verbose_list_text(rows, publishers=True))
        print(verbose_list_text(rows, publishers=False))
    else:
        for line in list_lines(topics, args.show_types):
            print(line)
    return 0


def message_class(type_name: str):
    """Generated class of ``pkg/msg/Type``; CliError if it cannot be imported."""
    from gnc_sim import msgconv
    try:
        return msgconv.import_message_type(type_name)
    except (ImportError, ValueError) as error:
        raise CliError(f"The passed message type '{type_name}' is invalid: {error}") from None


def topic_class(cli, topic: str, type_name: str | None, timeout_s: float | None):
    """Message class for ``topic``: the given type, or the single type found in the graph.

    With a type given, waits quietly (at most DISCOVERY_MAX_S) for publishers to be discovered
    so the QoS can adapt to them; without, waits for the topic until ``timeout_s``.
    """
    if type_name is not None:
        cls = message_class(type_name)
        found = cli.wait_for_topic(topic, min(DISCOVERY_MAX_S, timeout_s or DISCOVERY_MAX_S))
        wanted = type_name if '/msg/' in type_name else type_name.replace('/', '/msg/', 1)
        if found and wanted not in found:
            print(f"WARNING: topic [{topic}] has type [{', '.join(found)}], not [{wanted}]: no "
                  'message will match', file=sys.stderr, flush=True)
        return cls
    types = cli.wait_for_topic(topic, timeout_s, warn_after_s=WARN_AFTER_S)
    if types is None:
        return None
    if len(types) > 1:
        raise CliError(f"Cannot echo topic '{topic}', as it contains more than one type: "
                       f"[{', '.join(types)}]")
    return message_class(types[0])


def check_field(cls, field: str | None) -> None:
    """Fail before subscribing when ``field`` is not a field path of ``cls``."""
    from gnc_sim import msgconv
    if field is None:
        return
    try:
        msgconv.get_field(cls(), field)
    except KeyError as error:
        raise CliError(f"Invalid field '{field}' for {cls.__module__.split('.')[0]}/msg/"
                       f'{cls.__name__}: {error.args[0]}') from None


def echo_main(args: argparse.Namespace) -> int:
    field = field_path(args.field)
    deadline = None if args.timeout is None else time.monotonic() + args.timeout
    with cli_node() as cli:
        topic = cli.expand(args.topic_name)
        cls = topic_class(cli, topic, args.message_type, args.timeout)
        if cls is None:
            return timed_out(topic, args.timeout)
        check_field(cls, field)
        printer = EchoPrinter(field, args.csv, once=args.once)
        cli.node.create_subscription(cls, topic, printer, qos.choose_qos(cli.node, topic, args))
        while not printer.done:
            if deadline is not None and time.monotonic() >= deadline:
                return 0 if printer.count else timed_out(topic, args.timeout)
            cli.spin_once(0.1)
    return 0


class EchoPrinter:
    """Subscription callback of ``echo``: writes each message and flushes it at once."""

    def __init__(self, field: str | None, csv: bool, once: bool) -> None:
        self.field, self.csv, self.once = field, csv, once
        self.count = 0

    @property
    def done(self) -> bool:
        return self.once and self.count > 0

    def __call__(self, msg) -> None:
        if self.done:
            return
        sys.stdout.write(echo_text(msg, self.field, self.csv))
        sys.stdout.flush()
        self.count += 1


def timed_out(topic: str, timeout_s: float) -> int:
    """Nothing received within --timeout: say so on stderr; exit 0 as the real echo does."""
    print(f"no message on '{topic}' within {timeout_s} s", file=sys.stderr)
    return 0


def hz_main(args: argparse.Namespace) -> int:
    with cli_node() as cli:
        topic = cli.expand(args.topic_name)
        cls = topic_class(cli, topic, None, None)
        window = RateWindow(args.window_size)
        cli.node.create_subscription(cls, topic, lambda _msg: window.add(time.monotonic_ns()),
                                     qos.choose_qos(cli.node, topic, args), raw=True)
        while True:
            cli.spin_once(0.1)
            report = window.report()
            if report is not None:
                print(report.text(), flush=True)


def info_main(args: argparse.Namespace) -> int:
    with cli_node() as cli:
        topic = cli.expand(args.topic_name)

        def snapshot():
            return (tuple(cli.topics().get(topic, ())), cli.node.count_publishers(topic),
                    cli.node.count_subscribers(topic), tuple(sorted(cli.node_names())))

        cli.settle(snapshot, lambda: topic in cli.topics(), args.spin_time)
        types = cli.topics().get(topic)
        if not types:
            raise CliError(f"Unknown topic '{topic}'")
        publishers = cli.node.get_publishers_info_by_topic(topic)
        subscriptions = cli.node.get_subscriptions_info_by_topic(topic)
    lines = info_lines(types, len(publishers), len(subscriptions))
    if not args.verbose:
        print('\n'.join(lines))
        return 0
    end = '\n\n'
    print(lines[0], end=end)
    print(lines[1], end=end)
    for info in publishers:
        print(info, end=end)
    print(lines[2], end=end)
    for info in subscriptions:
        print(info, end=end)
    return 0
