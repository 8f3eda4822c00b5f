"""Print the type of a service."""

from __future__ import annotations

import argparse

from pronk_ros.cli.topic.arguments import add_spin_time_argument


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("service_name", help="name of the service, e.g. /pronk_player/pause")
    add_spin_time_argument(parser, what="longest wait for the service to appear")


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.service.graph import wait_for_service
    from pronk_ros.cli.topic.graph import ToolNode

    with ToolNode("service_type") as tool:
        print(*wait_for_service(tool, args.service_name, args.spin_time), sep="\n")
    return 0
