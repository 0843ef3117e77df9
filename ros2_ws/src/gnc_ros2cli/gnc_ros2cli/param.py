"""``ros2 param list | get | set | dump | describe``, through a node's parameter services.

Every verb talks to the standard services rclpy (and rclcpp) create for each node
(``<node>/list_parameters``, ``get_parameters``, ``set_parameters``, ``describe_parameters``),
so what is printed is the node's own answer: its values, its descriptors, its refusal reason.
Output as the real ros2param verbs print it.
"""

from __future__ import annotations

import argparse
import sys

import yaml

from gnc_ros2cli.errors import CliError
from gnc_ros2cli.graph import FIND_MAX_S, add_discovery_arguments, cli_node, is_hidden_node
from gnc_ros2cli.topic import positive_float

RESPONSE_MAX_S = 10.0   # a node's executor answers parameter services between its callbacks

# ParameterType value -> (name in `describe` / `list --param-type`, `get` label)
TYPE_NAMES = {1: ('boolean', 'Boolean value is:'), 2: ('integer', 'Integer value is:'),
              3: ('double', 'Double value is:'), 4: ('string', 'String value is:'),
              5: ('byte array', 'Byte values are:'), 6: ('boolean array', 'Boolean values are:'),
              7: ('integer array', 'Integer values are:'),
              8: ('double array', 'Double values are:'),
              9: ('string array', 'String values are:'), 0: ('not set', 'Parameter not set.')}


# Arguments -----------------------------------------------------------------------------------

def add_node_arguments(parser: argparse.ArgumentParser, optional: bool = False) -> None:
    add_discovery_arguments(parser)
    parser.add_argument('node_name', nargs='?' if optional else None,
                        help='Name of the ROS node')
    parser.add_argument('--include-hidden-nodes', action='store_true',
                        help='Consider hidden nodes as well')
    parser.add_argument('--timeout', metavar='S', type=positive_float, default=FIND_MAX_S,
                        help='Wait at most S seconds for the node and its parameter services '
                             '(default: %(default)s)')


def add_list_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser, optional=True)
    parser.add_argument('--param-prefixes', nargs='+', default=[],
                        help='Only list parameters with the provided prefixes')
    parser.add_argument('--param-type', action='store_true',
                        help='Print parameter types with parameter names')


def add_get_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser)
    parser.add_argument('parameter_name', help='Name of the parameter')
    parser.add_argument('--hide-type', action='store_true', help='Hide the type information')


def add_set_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser)
    parser.add_argument('parameter_name', help='Name of the parameter')
    parser.add_argument('value', help='Value of the parameter')


def add_dump_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser)
    parser.add_argument('--print', action='store_true',
                        help='Accepted for compatibility (the YAML is always printed)')


def add_describe_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser)
    parser.add_argument('parameter_names', nargs='+', help='Names of the parameters')


# Pure parts ----------------------------------------------------------------------------------

def absolute_node_name(name: str) -> str:
    return name if name.startswith('/') else '/' + name


def python_value(parameter_value):
    """A ParameterValue as a plain Python value (arrays as lists, NOT_SET as None)."""
    from rclpy.parameter import parameter_value_to_python
    return parameter_value_to_python(parameter_value)


def get_text(parameter_value, hide_type: bool) -> str:
    """What ``ros2 param get`` prints: 'Double value is: 60.0' (just '60.0' with --hide-type)."""
    label = TYPE_NAMES[parameter_value.type][1]
    value = python_value(parameter_value)
    if hide_type:
        return str(value)
    return label if value is None else f'{label} {value}'


def guessed_value(text: str):
    """The ParameterValue ``ros2 param set`` sends for VALUE (YAML guess, as ros2param)."""
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rclpy.parameter import get_parameter_value
    try:
        return get_parameter_value(string_value=text)
    except yaml.YAMLError:        # rclpy catches only ParserError: 'a: b: c' is a plain string
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=text)


def set_result_text(result) -> tuple[str, bool]:
    """('Set parameter successful' or 'Setting parameter failed: reason', success)."""
    text = 'Set parameter successful' if result.successful else 'Setting parameter failed'
    return (text + (f': {result.reason}' if result.reason else '')), result.successful


def nested(names_values: list[tuple[str, object]]) -> dict:
    """{'a.b': 1} -> {'a': {'b': 1}}, as ``ros2 param dump`` nests dotted names."""
    tree: dict = {}
    for name, value in names_values:
        *parents, leaf = name.split('.')
        branch = tree
        for part in parents:
            branch = branch.setdefault(part, {})
        branch[leaf] = value
    return tree


def dump_text(node_name: str, names_values: list[tuple[str, object]]) -> str:
    """The YAML ``ros2 param dump`` prints (PyYAML block style, keys sorted)."""
    document = {node_name: {'ros__parameters': nested(names_values)}}
    return yaml.dump(document, default_flow_style=False)


def describe_lines(descriptor) -> list[str]:
    """The lines ``ros2 param describe`` prints for one ParameterDescriptor."""
    lines = [f'Parameter name: {descriptor.name}',
             f'  Type: {TYPE_NAMES[descriptor.type][0]}']
    if descriptor.description:
        lines.append(f'  Description: {descriptor.description}')
    lines.append('  Constraints:')
    if descriptor.read_only:
        lines.append('    Read only: true')
    ranges = list(descriptor.floating_point_range) + list(descriptor.integer_range)
    if ranges:
        lines += [f'    Min value: {ranges[0].from_value}', f'    Max value: {ranges[0].to_value}']
        if ranges[0].step:
            lines.append(f'    Step: {ranges[0].step}')
    if descriptor.additional_constraints:
        lines.append(f'    Additional constraints: {descriptor.additional_constraints}')
    return lines


# Talking to a node ---------------------------------------------------------------------------

def found_node(cli, args: argparse.Namespace) -> str:
    """Absolute name of the NODE argument once it is in the graph; CliError if it is not."""
    name = absolute_node_name(args.node_name)
    if is_hidden_node(name) and not args.include_hidden_nodes:
        raise CliError(f"Node not found: '{name}' is hidden (use --include-hidden-nodes)")
    if not cli.wait_for_node(name, max(args.timeout, args.spin_time)):
        raise CliError(f"Node not found: '{name}' (see ros2 node list)")
    return name


def call_parameter_service(cli, node_name: str, service: str, request, timeout_s: float):
    """Response of ``<node_name>/<service>``; CliError if the node has no such service."""
    from rcl_interfaces import srv
    srv_type = {'list_parameters': srv.ListParameters, 'get_parameters': srv.GetParameters,
                'set_parameters': srv.SetParameters,
                'describe_parameters': srv.DescribeParameters}[service]
    name = f"{node_name.rstrip('/')}/{service}"
    if cli.wait_for_service(name, timeout_s) is None:
        raise CliError(f"Node '{node_name}' offers no parameter service '{name}' (started "
                       'without parameter services?)')
    return cli.call(srv_type, name, request, timeout_s=RESPONSE_MAX_S, ready_s=timeout_s)


def list_names(cli, node_name: str, prefixes: list[str], timeout_s: float) -> list[str]:
    from rcl_interfaces.srv import ListParameters
    request = ListParameters.Request(prefixes=prefixes)
    response = call_parameter_service(cli, node_name, 'list_parameters', request, timeout_s)
    return sorted(response.result.names)


def get_values(cli, node_name: str, names: list[str], timeout_s: float) -> list:
    from rcl_interfaces.srv import GetParameters
    response = call_parameter_service(cli, node_name, 'get_parameters',
                                      GetParameters.Request(names=names), timeout_s)
    return list(response.values)


def describe(cli, node_name: str, names: list[str], timeout_s: float) -> list:
    from rcl_interfaces.srv import DescribeParameters
    response = call_parameter_service(cli, node_name, 'describe_parameters',
                                      DescribeParameters.Request(names=names), timeout_s)
    return list(response.descriptors)


# Verbs ---------------------------------------------------------------------------------------

def list_main(args: argparse.Namespace) -> int:
    with cli_node() as cli:
        if args.node_name:
            nodes = [found_node(cli, args)]
        else:
            cli.wait_for_graph(args.spin_time)
            nodes = [n for n in sorted(cli.node_names()) if args.include_hidden_nodes
                     or not is_hidden_node(n)]
            nodes = [n for n in nodes if f'{n}/list_parameters' in cli.services()]
        for node_name in nodes:
            if not args.node_name:
                print(f'{node_name}:')
            for line in list_lines(cli, node_name, args):
                print(line)
    return 0


def list_lines(cli, node_name: str, args: argparse.Namespace) -> list[str]:
    names = list_names(cli, node_name, args.param_prefixes, args.timeout)
    if not args.param_type:
        return [f'  {name}' for name in names]
    types = {d.name: TYPE_NAMES[d.type][0] for d in describe(cli, node_name, names, args.timeout)}
    return [f'  {name} (type: {types.get(name, "not set")})' for name in names]


def get_main(args: argparse.Namespace) -> int:
    with cli_node() as cli:
        node_name = found_node(cli, args)
        found = get_values(cli, node_name, [args.parameter_name], args.timeout)
    if not found:
        raise CliError(f"Parameter not set: node '{node_name}' has no parameter "
                       f"'{args.parameter_name}' (see ros2 param list {node_name})")
    print(get_text(found[0], args.hide_type))
    return 0


def set_main(args: argparse.Namespace) -> int:
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import SetParameters
    parameter = Parameter(name=args.parameter_name, value=guessed_value(args.value))
    with cli_node() as cli:
        node_name = found_node(cli, args)
        response = call_parameter_service(cli, node_name, 'set_parameters',
                                          SetParameters.Request(parameters=[parameter]),
                                          args.timeout)
    text, ok = set_result_text(response.results[0])
    print(text, file=sys.stdout if ok else sys.stderr)
    return 0 if ok else 1


def dump_main(args: argparse.Namespace) -> int:
    with cli_node() as cli:
        node_name = found_node(cli, args)
        names = list_names(cli, node_name, [], args.timeout)
        found = get_values(cli, node_name, names, args.timeout) if names else []
    if len(found) != len(names):   # a parameter undeclared between the two calls
        raise CliError(f"Node '{node_name}' changed its parameters while they were read")
    print(dump_text(node_name, [(n, python_value(v)) for n, v in zip(names, found)]))
    return 0


def describe_main(args: argparse.Namespace) -> int:
    with cli_node() as cli:
        node_name = found_node(cli, args)
        descriptors = describe(cli, node_name, args.parameter_names, args.timeout)
    if not descriptors:  # rclpy answers nothing at all when one name is undeclared
        raise CliError(f"Parameter not set: node '{node_name}' has no parameter "
                       f"{' or '.join(repr(n) for n in args.parameter_names)}")
    for descriptor in descriptors:
        print('\n'.join(describe_lines(descriptor)))
    return 0
