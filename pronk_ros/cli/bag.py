"""Inspect and repair rosbag2-convention MCAP bags (like `ros2 bag`)."""

from __future__ import annotations

import argparse
import importlib
import sys

#: Sub-verb name -> module under pronk_ros.cli with `add_arguments(parser)` and `run(args)`;
#: the first line of the module's docstring is the sub-verb's help.
SUBVERBS: dict[str, str] = {
    "info": "bag_info",
    "recover": "bag_recover",
    "play": "bag_play",
    "export": "bag_export",
    "record": "bag_record",
    "analyze": "bag_analyze",
    "rerun": "bag_rerun",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    subverbs = parser.add_subparsers(dest="subverb", metavar="SUBVERB", required=True)
    for name, module_name in SUBVERBS.items():
        module = importlib.import_module(f"pronk_ros.cli.{module_name}")
        doc = (module.__doc__ or "").strip().splitlines()
        sub = subverbs.add_parser(name, help=doc[0] if doc else None,
                                  description=module.__doc__)
        module.add_arguments(sub)
        sub.set_defaults(_bag_run=module.run)


def run(args: argparse.Namespace) -> int:
    try:
        return int(args._bag_run(args) or 0)
    except OSError as exc:
        # Bag errors are PronkErrors (reported by the dispatcher); a raw OSError (permissions,
        # disk full) still gets one line, never a traceback.
        print(f"pronk bag {args.subverb}: error: {exc}", file=sys.stderr)
        return 1
