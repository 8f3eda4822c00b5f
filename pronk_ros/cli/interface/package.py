"""List the interface types of one package."""

from __future__ import annotations

import argparse

from pronk_ros.cli.interface.index import interfaces


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("package_name", help="name of the package, e.g. pronk_msgs")


def run(args: argparse.Namespace) -> int:
    for names in interfaces(args.package_name).values():
        for name in names:
            print(name)
    return 0
