"""``ros2 node list``: the nodes of the graph, as the real ros2node verb prints them."""

from __future__ import annotations

import argparse

from gnc_ros2cli.graph import add_discovery_arguments, cli_node, is_hidden_node


def add_list_arguments(parser: argparse.ArgumentParser) -> None:
    add_discovery_arguments(parser)
    parser.add_argument('-a', '--all', action='store_true',
                        help='Display all nodes even hidden ones')
    parser.add_argument('-c', '--count-nodes', action='store_true',
                        help='Only display the number of nodes discovered')


def visible_nodes(full_names: list[str], include_hidden: bool) -> list[str]:
    """Sorted node names, hidden ones ('_' prefix, e.g. this CLI's own node) left out."""
    return sorted(n for n in full_names if include_hidden or not is_hidden_node(n))


def list_main(args: argparse.Namespace) -> int:
    with cli_node() as cli:
        cli.wait_for_graph(args.spin_time)
        names = visible_nodes(cli.node_names(), args.all)
    if args.count_nodes:
        print(len(names))
    else:
        for name in names:
            print(name)
    return 0
