"""List the services in the graph (-t: with their types)."""

from __future__ import annotations

import argparse

from pronk_ros.cli.service.arguments import add_listing_arguments, watched_services
from pronk_ros.cli.topic.arguments import print_listing


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-t", "--show-types", action="store_true",
                        help="additionally show the service type")
    add_listing_arguments(parser)


def run(args: argparse.Namespace) -> int:
    return print_listing(watched_services(args, "list"), args)
