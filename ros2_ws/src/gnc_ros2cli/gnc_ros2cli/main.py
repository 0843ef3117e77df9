"""``ros2``: the subset of the ros2 command line this workspace provides where ros2cli is absent.

Same syntax and output as the real commands for ``run``, ``topic list|echo|hz|info|pub``,
``node list``, ``service list|type|call``, ``param list|get|set|dump|describe``,
``interface list|show`` and ``bag info|play``; any other real command or verb exits 2 with a hint to install ros2cli.
"""

from __future__ import annotations

import argparse
import os
import sys
import textwrap

from gnc_ros2cli import bag, interface, node, param, pub, run, service, topic
from gnc_ros2cli.errors import (EXIT_INTERRUPTED, EXIT_USAGE, INSTALL_HINT, CliError, Stopped,
                                not_available)

# The commands and verbs of the real ros2cli (ros-jazzy-ros-base and its usual extensions).
REAL_COMMANDS = ['action', 'bag', 'component', 'control', 'daemon', 'doctor', 'extension_points',
                 'extensions', 'interface', 'launch', 'lifecycle', 'multicast', 'node', 'param',
                 'pkg', 'run', 'security', 'service', 'topic', 'wtf']
REAL_VERBS = {'topic': ['bw', 'delay', 'echo', 'find', 'hz', 'info', 'list', 'pub', 'type'],
              'node': ['info', 'list'],
              'service': ['call', 'echo', 'find', 'info', 'list', 'type'],
              'param': ['delete', 'describe', 'dump', 'get', 'list', 'load', 'set'],
              'interface': ['list', 'package', 'packages', 'proto', 'show'],
              'bag': ['convert', 'info', 'list', 'play', 'record', 'reindex']}

# command -> (help, {verb: (help, add_arguments, main)}) ; 'run' has no verbs.
VERBS = {
    'bag': ('Various rosbag related sub-commands', {
        'info': ('Print information about a bag to the screen', bag.add_info_arguments,
                 bag.info_main),
        'play': ('Play back ROS data from a bag', bag.add_play_arguments, bag.play_main),
    }),
    'topic': ('Various topic related sub-commands', {
        'echo': ('Output messages from a topic', topic.add_echo_arguments, topic.echo_main),
        'hz': ('Print the average receiving rate to screen', topic.add_hz_arguments,
               topic.hz_main),
        'info': ('Print information about a topic', topic.add_info_arguments, topic.info_main),
        'list': ('Output a list of available topics', topic.add_list_arguments,
                 topic.list_main),
        'pub': ('Publish a message to a topic', pub.add_pub_arguments, pub.pub_main),
    }),
    'node': ('Various node related sub-commands', {
        'list': ('Output a list of available nodes', node.add_list_arguments, node.list_main),
    }),
    'service': ('Various service related sub-commands', {
        'call': ('Call a service', service.add_call_arguments, service.call_main),
        'list': ('Output a list of available services', service.add_list_arguments,
                 service.list_main),
        'type': ("Output a service's type", service.add_type_arguments, service.type_main),
    }),
    'param': ('Various param related sub-commands', {
        'describe': ('Show descriptive information about declared parameters',
                     param.add_describe_arguments, param.describe_main),
        'dump': ('Show all of the parameters of a node in a YAML file format',
                 param.add_dump_arguments, param.dump_main),
        'get': ('Get parameter', param.add_get_arguments, param.get_main),
        'list': ('Output a list of available parameters', param.add_list_arguments,
                 param.list_main),
        'set': ('Set parameter', param.add_set_arguments, param.set_main),
    }),
    'interface': ('Show information about ROS interfaces', {
        'list': ('List all interface types available', interface.add_list_arguments,
                 interface.list_main),
        'show': ('Output the interface definition', interface.add_show_arguments,
                 interface.show_main),
    }),
}
RUN_HELP = 'Run a package specific executable'

UNSUPPORTED = ', '.join(c for c in REAL_COMMANDS if c not in VERBS and c != 'run')


def listing(entries: dict[str, str]) -> str:
    """'Commands:' block of a help text, as ros2cli prints it."""
    width = max(len(name) for name in entries)
    return 'Commands:\n' + ''.join(f'  {name:<{width}}  {text}\n'
                                   for name, text in sorted(entries.items()))


def top_epilog() -> str:
    commands = {'run': RUN_HELP, **{name: text for name, (text, _) in VERBS.items()}}
    note = ("This is the workspace's ros2 subset (package gnc_ros2cli) for machines without "
            f'ros2cli. Other commands ({UNSUPPORTED}) and verbs (node info, param load, ...): '
            f'{INSTALL_HINT}.')
    return (listing(commands) + '\n' + textwrap.fill(note, 79)
            + '\n\nCall `ros2 <command> -h` for more detailed usage.')


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='ros2', usage='ros2 [-h] [--use-python-default-buffering] <command> ...',
        description='ros2 is an extensible command-line tool for ROS 2.',
        epilog=top_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--use-python-default-buffering', action='store_true',
                        help='Accepted for compatibility (this subset writes each message to '
                             'stdout and flushes it at once anyway)')
    commands = parser.add_subparsers(dest='command', metavar='<command>', help=argparse.SUPPRESS)
    run_parser = commands.add_parser('run', prog='ros2 run', help=RUN_HELP, description=RUN_HELP)
    run.add_arguments(run_parser)
    run_parser.set_defaults(main=run.main)
    for command, (command_help, verbs) in sorted(VERBS.items()):
        command_parser = commands.add_parser(
            command, prog=f'ros2 {command}', help=command_help, description=command_help,
            usage=f'ros2 {command} [-h] <verb> ...',
            epilog=listing({verb: text for verb, (text, _, _) in verbs.items()})
            + f'\nOther {command} verbs: {INSTALL_HINT}.\n\n'
              f'Call `ros2 {command} <verb> -h` for more detailed usage.',
            formatter_class=argparse.RawDescriptionHelpFormatter)
        command_parser.set_defaults(main=None, parser=command_parser)
        verb_parsers = command_parser.add_subparsers(dest='verb', metavar='<verb>',
                                                     help=argparse.SUPPRESS)
        for verb, (verb_help, add_arguments, main_fn) in sorted(verbs.items()):
            verb_parser = verb_parsers.add_parser(
                verb, prog=f'ros2 {command} {verb}', help=verb_help, description=verb_help,
                formatter_class=argparse.RawDescriptionHelpFormatter)
            add_arguments(verb_parser)
            verb_parser.set_defaults(main=main_fn)
    return parser


def first_word(argv: list[str]) -> tuple[int, str | None]:
    """Index and value of the first argument that is not an option (-h, --flag)."""
    for index, word in enumerate(argv):
        if not word.startswith('-'):
            return index, word
    return len(argv), None


def check_supported(argv: list[str]) -> None:
    """CliError (exit 2) for a command or verb outside the subset, before argparse sees it."""
    index, command = first_word(argv)
    if command is None or command == 'run':
        return
    if command not in VERBS:
        if command in REAL_COMMANDS:
            raise not_available(command)
        raise CliError(f"ros2: unknown command '{command}'; this subset has: "
                       f"{', '.join(sorted([*VERBS, 'run']))} (see ros2 --help)", EXIT_USAGE)
    _, verb = first_word(argv[index + 1:])
    if verb is None or verb in VERBS[command][1]:
        return
    if verb in REAL_VERBS[command]:
        raise not_available(f'{command} {verb}')
    raise CliError(f"ros2 {command}: unknown verb '{verb}'; this subset has: "
                   f"{', '.join(sorted(VERBS[command][1]))} (see ros2 {command} --help)",
                   EXIT_USAGE)


def dispatch(argv: list[str]) -> int:
    check_supported(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    if args.main is None:          # `ros2 topic` without a verb: its help, as the real one
        args.parser.print_help()
        return 0
    return args.main(args)


def quiet_stdout() -> None:
    """After the reader of stdout went away: send further output (and the exit flush) nowhere."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        code = dispatch(argv)
        sys.stdout.flush()         # here, so that a closed pipe is handled below, not at exit
        return code
    except CliError as error:
        print(error, file=sys.stderr)
        return error.code
    except Stopped as stopped:     # SIGINT / SIGTERM while a ROS node was up
        return 128 + stopped.signum
    except KeyboardInterrupt:      # Ctrl-C before (or after) that
        return EXIT_INTERRUPTED
    except BrokenPipeError:        # e.g. `ros2 topic echo ... | head -3`: a normal end
        quiet_stdout()
        return 0

if __name__ == '__main__':
    sys.exit(main())
