"""Rebuild a missing or stale metadata.yaml from the bag's .mcap files (like ros2 bag reindex).

All storage files are read, in split order, from their summaries; they are not changed. A file
whose writer was killed (no summary) is refused: run `pronk bag recover` on such a bag.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pronk_ros.bag.reindex import reindex_bag


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="bag directory holding the .mcap files")


def run(args: argparse.Namespace) -> int:
    print(f"pronk bag reindex: {reindex_bag(args.bag).account()}")
    return 0
