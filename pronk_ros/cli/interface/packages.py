"""List the packages that install interface types (-m, -s, -a: only those with that kind)."""

from __future__ import annotations

import argparse

from pronk_ros.cli.interface.index import add_kind_arguments, chosen_kinds, interfaces, packages


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_kind_arguments(parser)


def run(args: argparse.Namespace) -> int:
    kinds = chosen_kinds(args)
    for package in packages():
        if any(interfaces(package)[kind] for kind in kinds):
            print(package)
    return 0
