"""List the parameters of a node, or of every node with parameter services."""

from __future__ import annotations

import argparse
import re
import time

from pronk_ros.cli.arguments import UsageError
from pronk_ros.cli.param.arguments import add_node_arguments
from pronk_ros.cli.topic.arguments import LIST_SPIN_TIME, add_spin_time_argument


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser, optional=True)
    parser.add_argument("--param-prefixes", nargs="+", default=[], metavar="PREFIX",
                        help="only list parameters with the provided prefixes")
    parser.add_argument("--param-type", action="store_true",
                        help="print parameter types with parameter names")
    parser.add_argument("--filter", metavar="REGEX",
                        help="only list parameters whose names match the regular expression")
    add_spin_time_argument(parser, LIST_SPIN_TIME, "without a node name: time to watch the graph "
                                              "for nodes")


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.node_names import node_names
    from pronk_ros.cli.param.remote import RemoteParameters, remote_parameters
    from pronk_ros.cli.topic.graph import ToolNode

    try:
        pattern = re.compile(args.filter) if args.filter is not None else None
    except re.error as exc:
        raise UsageError(f"--filter: invalid regular expression {args.filter!r}: {exc}") from None
    if args.node_name is not None:
        with remote_parameters(args, "list") as remote:
            lines = listing(remote, args, pattern)
        print(*lines, sep="\n")
        return 0
    with ToolNode("param_list") as tool:
        tool.spin_for(args.spin_time)
        services = {name for name, _ in tool.node.get_service_names_and_types()}
        for name in node_names(tool, include_hidden=args.include_hidden_nodes):
            if f"{name}/list_parameters" in services:
                remote = RemoteParameters(tool, name, args.timeout,
                                          time.monotonic() + args.timeout)
                print(f"{name}:", *listing(remote, args, pattern), sep="\n")
    return 0


def listing(remote, args: argparse.Namespace, pattern: re.Pattern | None) -> list[str]:
    """ros2's lines for one node: '  name' or '  name (type: double)'."""
    from pronk_ros.cli.param.remote import TYPE_NAMES

    names = [name for name in remote.names(args.param_prefixes)
             if pattern is None or pattern.match(name)]
    if not args.param_type:
        return [f"  {name}" for name in names]
    types = {d.name: TYPE_NAMES[d.type] for d in remote.descriptors(names)} if names else {}
    return [f"  {name} (type: {types[name]})" for name in names]
