"""The arguments the `pronk param` verbs share: the node, hidden nodes, the deadline."""

from __future__ import annotations

import argparse

from pronk_ros.cli.arguments import positive_float

#: Longest wait for the node to appear and answer [s, wall] (--timeout's default). Under load a
#: response can be lost right after discovery; requests are resent until one is answered.
TIMEOUT = 10.0


def add_node_arguments(parser: argparse.ArgumentParser, *, optional: bool = False) -> None:
    """The node name (ros2's `node_name`), --include-hidden-nodes and --timeout."""
    if optional:
        parser.add_argument("node_name", nargs="?",
                            help="name of the ROS node, e.g. /pronk_adapter (default: every "
                                 "node)")
    else:
        parser.add_argument("node_name", help="name of the ROS node, e.g. /pronk_adapter")
    parser.add_argument("--include-hidden-nodes", action="store_true",
                        help="consider hidden nodes as well")
    add_timeout_argument(parser)


def add_timeout_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--timeout", type=positive_float, default=TIMEOUT, metavar="S",
                        help="longest wait for the node to appear and answer [s] (default "
                             f"{TIMEOUT:g})")
