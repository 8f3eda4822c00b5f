"""Rebuild a bag whose writer was killed: indexes, summary, footer and metadata.yaml.

Exit 0: everything that reached the files was recovered (or the bag was intact); 3: partial (a
cut-off or corrupt chunk was discarded); 1: nothing could be recovered (the bag is unchanged).
Originals of rewritten files are kept as `<file>.orig`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pronk_ros.bag.recover import EXIT_NOTHING, recover_bag


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="bag directory or .mcap file to recover in place")


def run(args: argparse.Namespace) -> int:
    result = recover_bag(args.bag)
    stream = sys.stderr if result.exit_code == EXIT_NOTHING else sys.stdout
    print(f"pronk bag recover: {result.account()}", file=stream)
    return result.exit_code
