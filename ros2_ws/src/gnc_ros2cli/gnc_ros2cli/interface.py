"""``ros2 interface list | show``: the installed interface definitions, as ros2interface does.

No ROS graph is involved: the interfaces are the ones the ament index lists under the resource
type ``rosidl_interfaces`` (every package built with rosidl registers its ``msg/X.msg``,
``srv/Y.srv`` there), and ``show`` prints the installed ``share/<pkg>/msg/X.msg`` file with
nested types expanded below their field, indented by a tab per level (their comments and blank
lines left out unless ``--all-comments``), as the real verb does. Lines are parsed with
rosidl_adapter, the parser the rosidl generators themselves use.
"""

from __future__ import annotations

import argparse
import os
import sys

from gnc_ros2cli.errors import CliError

KINDS = {'msg': 'Messages', 'srv': 'Services', 'action': 'Actions'}
SEPARATORS = ('---',)   # between request and response (and an action's feedback)


def add_list_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('-m', '--only-msgs', action='store_true',
                        help='Print out only the message types')
    parser.add_argument('-s', '--only-srvs', action='store_true',
                        help='Print out only the service types')
    parser.add_argument('-a', '--only-actions', action='store_true',
                        help='Print out only the action types')


def add_show_arguments(parser: argparse.ArgumentParser) -> None:
    comments = parser.add_mutually_exclusive_group()
    comments.add_argument('--all-comments', action='store_true',
                          help='Show all comments, including for nested interface definitions')
    comments.add_argument('--no-comments', action='store_true',
                          help='Show no comments or whitespace')
    parser.add_argument('type',
                        help="Show an interface definition (e.g. 'example_interfaces/msg/"
                             "String'). Passing '-' reads the argument from stdin (e.g. "
                             "'ros2 topic type /chatter | ros2 interface show -').")


# The ament index ---------------------------------------------------------------------------

def interfaces(kind: str) -> dict[str, list[str]]:
    """Package -> sorted interface names ('msg/OrbitState') of one kind, from the ament index."""
    from ament_index_python.resources import get_resource, get_resources
    found: dict[str, list[str]] = {}
    for package in get_resources('rosidl_interfaces'):
        content, _ = get_resource('rosidl_interfaces', package)
        names = {os.path.splitext(line.strip())[0] for line in content.splitlines()
                 if line.strip().startswith(f'{kind}/')}
        if names:
            found[package] = sorted(names)
    return found


def interface_path(identifier: str) -> str:
    """Installed definition file of 'pkg/msg/Name'; CliError naming what is missing."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    parts = identifier.split('/')
    if len(parts) != 3 or not all(parts):
        raise CliError(f"Invalid name '{identifier}'. Expected three parts separated by '/'")
    package, kind, name = parts
    if kind not in KINDS:
        raise CliError(f"Invalid name '{identifier}': the middle part must be one of "
                       f"{', '.join(KINDS)}")
    try:
        share = get_package_share_directory(package)
    except PackageNotFoundError:
        raise CliError(f"Unknown package '{package}' (not in the ament index)") from None
    path = os.path.join(share, kind, f'{name}.{kind}')
    if not os.path.isfile(path):
        raise CliError(f"Could not find the interface '{identifier}' ({path} does not exist)")
    return path


# Formatting (pure) ---------------------------------------------------------------------------

def list_text(kind: str, found: dict[str, list[str]]) -> str:
    """One block of ``ros2 interface list``: 'Messages:' then '    pkg/msg/Name' lines."""
    lines = [f'{KINDS[kind]}:'] + [f'    {package}/{name}' for package in sorted(found)
                                   for name in found[package]]
    return '\n'.join(lines) + '\n'


def parse_line(package: str, name: str, text: str):
    """The rosidl_adapter MessageSpecification of one definition line (None for '---')."""
    from rosidl_adapter.parser import parse_message_string
    if text.strip() in SEPARATORS:
        return None
    return parse_message_string(pkg_name=package, msg_name=name, message_string=text)


def nested_type(spec) -> str | None:
    """'std_msgs/msg/Header' for a field line of a message type, else None."""
    if spec is None or not spec.fields or spec.fields[0].type.is_primitive_type():
        return None
    field_type = spec.fields[0].type
    return f'{field_type.pkg_name}/msg/{field_type.type}'


def shown_text(text: str, spec, comments: bool) -> str | None:
    """A line as printed: itself, without its trailing comment, or None (left out)."""
    if comments or spec is None:
        return text
    if not text.strip() or (spec.annotations.get('comment') and not spec.fields
                            and not spec.constants):
        return None
    item = (spec.fields or spec.constants)[0]
    trailing = item.annotations.get('comment') or []
    if trailing and trailing[0] in text:
        return text[:text.rfind(trailing[0])].rstrip().rstrip('#').rstrip()
    return text


def definition_lines(identifier: str, comments: bool, nested_comments: bool,
                     level: int = 0) -> list[str]:
    """Lines ``ros2 interface show`` prints for ``identifier``, nested types expanded."""
    path = interface_path(identifier)   # checks the name before it is split
    package, _, name = identifier.split('/')
    lines: list[str] = []
    with open(path) as definition:
        for raw in definition:
            text = raw.rstrip()
            spec = parse_line(package, name, text)
            shown = shown_text(text, spec, comments)
            if shown is not None:
                lines.append('\t' * level + shown if shown else '')
            inner = nested_type(spec)
            if inner:
                lines += definition_lines(inner, nested_comments, nested_comments, level + 1)
    return lines


# Verbs ---------------------------------------------------------------------------------------

def list_main(args: argparse.Namespace) -> int:
    chosen = [kind for kind, flag in (('msg', args.only_msgs), ('srv', args.only_srvs),
                                      ('action', args.only_actions)) if flag] or list(KINDS)
    for kind in chosen:
        sys.stdout.write(list_text(kind, interfaces(kind)))
    return 0


def show_main(args: argparse.Namespace) -> int:
    identifier = args.type
    if identifier == '-':
        identifier = sys.stdin.readline().strip()
    if not identifier:
        raise CliError('the passed value is empty')
    comments = args.all_comments or not args.no_comments
    for line in definition_lines(identifier, comments, args.all_comments):
        print(line)
    return 0
