"""``ros2 service list | type | call``: output and flags as the real ros2service verbs."""

from __future__ import annotations

import argparse
import importlib
import sys
import time

from gnc_ros2cli import values
from gnc_ros2cli.errors import CliError
from gnc_ros2cli.graph import (DEFAULT_SPIN_TIME_S, FIND_MAX_S, add_discovery_arguments,
                               cli_node)
from gnc_ros2cli.topic import positive_float


def add_list_arguments(parser: argparse.ArgumentParser) -> None:
    add_discovery_arguments(parser)
    parser.add_argument('-t', '--show-types', action='store_true',
                        help='Additionally show the service type')
    parser.add_argument('-c', '--count-services', '--count', action='store_true',
                        help='Only display the number of services discovered')
    parser.add_argument('--include-hidden-services', '-a', '--all', action='store_true',
                        help='Consider hidden services as well')


def add_type_arguments(parser: argparse.ArgumentParser) -> None:
    add_discovery_arguments(parser)
    parser.add_argument('service_name',
                        help="Name of the ROS service to get type (e.g. "
                             "'/talker/list_parameters')")
    parser.add_argument('--include-hidden-services', '-a', '--all', action='store_true',
                        help='Consider hidden services as well')


def add_call_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('service_name',
                        help="Name of the ROS service to call to (e.g. '/add_two_ints')")
    parser.add_argument('service_type', help="Type of the ROS service (e.g. 'std_srvs/srv/Empty')")
    group = parser.add_mutually_exclusive_group()
    group.add_argument('values', nargs='?', default='{}',
                       help="Values to fill the service request with in YAML format (e.g. "
                            "'{a: 1, b: 2}'), otherwise the service request will be published "
                            'with default values')
    group.add_argument('--stdin', action='store_true', help='Read values from standard input')
    parser.add_argument('-r', '--rate', metavar='N', type=positive_float,
                        help='Repeat the call at a specific rate in Hz')
    parser.add_argument('--timeout', metavar='S', type=positive_float, default=FIND_MAX_S,
                        help='Wait at most S seconds for the service to appear (default: '
                             '%(default)s; the answer itself is awaited until Ctrl-C)')


# Pure parts ----------------------------------------------------------------------------------

def list_lines(services: dict[str, list[str]], show_types: bool) -> list[str]:
    """Lines of ``ros2 service list [-t]``: sorted names, optionally ' [type, ...]'."""
    return [name + (f" [{', '.join(types)}]" if show_types else '')
            for name, types in sorted(services.items())]


def full_type_name(type_name: str) -> str:
    """'std_srvs/Trigger' -> 'std_srvs/srv/Trigger' (as the graph spells types)."""
    parts = type_name.split('/')
    return '/'.join([parts[0], 'srv', parts[1]]) if len(parts) == 2 else type_name


def service_class(type_name: str):
    """Generated class of ``pkg/srv/Type``; CliError if it is not an importable service."""
    parts = full_type_name(type_name).split('/')
    if len(parts) != 3 or not all(parts):
        raise CliError(f"The passed service type is invalid: '{type_name}' (expected "
                       "'pkg/srv/Type')")
    try:
        cls = getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
    except (ImportError, AttributeError, ValueError):
        raise CliError(f"The passed service type is invalid: '{type_name}' (no such type "
                       'installed)') from None
    if not (hasattr(cls, 'Request') and hasattr(cls, 'Response')):
        raise CliError(f"The passed type is not a service: '{type_name}'")
    return cls


def request_text(request) -> str:
    return f'requester: making request: {request!r}\n'


def response_text(response) -> str:
    return f'response:\n{response!r}\n'


# Verbs ---------------------------------------------------------------------------------------

def visible_services(cli, include_hidden: bool) -> dict[str, list[str]]:
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
    return {name: types for name, types in cli.services().items()
            if include_hidden or not topic_or_service_is_hidden(name)}


def list_main(args: argparse.Namespace) -> int:
    with cli_node() as cli:
        cli.wait_for_graph(args.spin_time)
        services = visible_services(cli, args.include_hidden_services)
    if args.count_services:
        print(len(services))
    else:
        for line in list_lines(services, args.show_types):
            print(line)
    return 0


def type_main(args: argparse.Namespace) -> int:
    with cli_node() as cli:
        name = cli.expand(args.service_name)
        cli.settle(cli.graph_snapshot, lambda: name in cli.services(), args.spin_time,
                   max_s=max(FIND_MAX_S, args.spin_time))
        types = visible_services(cli, args.include_hidden_services).get(name)
    if not types:
        raise CliError(f"Unknown service '{name}'")
    print(types[0])
    return 0


def call_main(args: argparse.Namespace) -> int:
    srv = service_class(args.service_type)
    text = sys.stdin.read() if args.stdin else args.values
    with cli_node() as cli:
        request = values.filled(srv.Request, text, now=lambda: cli.node.get_clock().now().to_msg())
        name = cli.expand(args.service_name)
        check_service(cli, name, full_type_name(args.service_type), args.timeout)
        period = None if args.rate is None else 1.0 / args.rate
        while True:
            started = time.monotonic()
            print(request_text(request), flush=True)
            print(response_text(cli.call(srv, name, request)), flush=True)
            if period is None:
                return 0
            cli.wait_until(lambda: time.monotonic() >= started + period, None)


def check_service(cli, name: str, wanted: str, timeout_s: float) -> None:
    """Wait for service ``name``; CliError if it does not appear or has another type."""
    # A quiet first look (most services are discovered within it), then ros2cli's notice.
    types = cli.wait_for_service(name, min(DEFAULT_SPIN_TIME_S, timeout_s))
    if not types:
        print('waiting for service to become available...', flush=True)
        types = cli.wait_for_service(name, timeout_s)
    if not types:
        raise CliError(f"Unknown service '{name}': not in the graph after {timeout_s} s "
                       '(see ros2 service list)')
    if wanted not in types:
        raise CliError(f"Service '{name}' has type [{', '.join(types)}], not [{wanted}]")
