"""List the services of a given type."""

from __future__ import annotations

import argparse

from pronk_ros.cli.service.arguments import add_listing_arguments, watched_services


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("service_type", help="name of the service type, e.g. "
                                             "std_srvs/srv/SetBool")
    add_listing_arguments(parser)


def run(args: argparse.Namespace) -> int:
    found = [name for name, types in watched_services(args, "find").items()
             if args.service_type in types]
    if args.count:
        print(len(found))
    elif found:
        print(*found, sep="\n")
    return 0
