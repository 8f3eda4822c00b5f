"""Print the type of a topic."""

from __future__ import annotations

import argparse

from pronk_ros.cli.topic.arguments import add_spin_time_argument


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topic", help="topic name, e.g. /pronk/apex")
    add_spin_time_argument(parser)


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.topic.graph import ToolNode

    with ToolNode("type") as tool:
        for name in tool.wait_for_topic(tool.resolve(args.topic), args.spin_time):
            print(name)
    return 0
