"""List the services in the graph (-t: with their types)."""

from __future__ import annotations

import argparse

from pronk_ros.cli.service.arguments import add_listing_arguments, watched_services


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-t", "--show-types", action="store_true",
                        help="additionally show the service type")
    add_listing_arguments(parser)


def run(args: argparse.Namespace) -> int:
    found = watched_services(args, "list")
    if args.count_services:
        print(len(found))
        return 0
    for name, types in found.items():
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0
