"""List the topics in the graph (-t: with their types)."""

from __future__ import annotations

import argparse

from pronk_ros.cli.topic.arguments import add_listing_arguments, print_listing


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-t", "--show-types", action="store_true",
                        help="also show each topic's type")
    add_listing_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.topic.graph import watched_topics

    return print_listing(watched_topics(args, "list"), args)
