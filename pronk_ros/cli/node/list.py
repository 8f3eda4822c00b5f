"""List the nodes in the graph."""

from __future__ import annotations

import argparse

from pronk_ros.cli.topic.arguments import LIST_SPIN_TIME, add_spin_time_argument


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-a", "--all", action="store_true",
                        help="display all nodes even hidden ones")
    parser.add_argument("-c", "--count-nodes", action="store_true",
                        help="only display the number of nodes discovered")
    add_spin_time_argument(parser, LIST_SPIN_TIME, "time to watch the graph for discovery")


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.node_names import node_names
    from pronk_ros.cli.topic.graph import ToolNode

    with ToolNode("node_list") as tool:
        tool.spin_for(args.spin_time)
        names = node_names(tool, include_hidden=args.all)
    if args.count_nodes:
        print(len(names))
    else:
        print(*names, sep="\n")
    return 0
