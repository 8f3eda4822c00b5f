"""Print the definition of an interface type, as its `.msg`/`.srv`/`.action` file has it."""

from __future__ import annotations

import argparse

from pronk_ros.cli.interface.index import definition_path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("type", help="interface type, e.g. pronk_msgs/msg/ApexState")


def run(args: argparse.Namespace) -> int:
    print(definition_path(args.type).read_text(), end="")
    return 0
