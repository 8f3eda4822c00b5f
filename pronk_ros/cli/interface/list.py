"""List every installed interface type (-m, -s, -a: only messages, services, actions)."""

from __future__ import annotations

import argparse

from pronk_ros.cli.interface.index import add_kind_arguments, chosen_kinds, interfaces, packages

TITLES = {"msg": "Messages:", "srv": "Services:", "action": "Actions:"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_kind_arguments(parser)


def run(args: argparse.Namespace) -> int:
    found = {kind: [] for kind in chosen_kinds(args)}
    for package in packages():
        for kind, names in interfaces(package).items():
            if kind in found:
                found[kind] += names
    for kind, names in found.items():
        print(TITLES[kind], *(f"    {name}" for name in names), sep="\n")
    return 0
