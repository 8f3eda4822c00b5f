"""Inspect and repair rosbag2-convention MCAP bags (like `ros2 bag`)."""

from __future__ import annotations

import argparse
import sys

#: Sub-verb name -> module under pronk_ros.cli with `add_arguments(parser)` and `run(args)`;
#: the first line of the module's docstring is the sub-verb's help.
SUBVERBS: dict[str, str] = {
    "info": "bag_info",
    "recover": "bag_recover",
    "reindex": "bag_reindex",
    "convert": "bag_convert",
    "play": "bag_play",
    "export": "bag_export",
    "record": "bag_record",
    "analyze": "bag_analyze",
    "rerun": "bag_rerun",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from pronk_ros.cli import add_verbs

    add_verbs(parser, SUBVERBS, dest="subverb", run_key="_bag_run")


def run(args: argparse.Namespace) -> int:
    try:
        return int(args._bag_run(args) or 0)
    except OSError as exc:
        # Bag errors are PronkErrors (reported by the dispatcher); a raw OSError (permissions,
        # disk full) still gets one line, never a traceback.
        print(f"pronk bag {args.subverb}: error: {exc}", file=sys.stderr)
        return 1
