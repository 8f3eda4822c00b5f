"""Print a bag's files, size, duration, start/end, topics with counts, QoS and compression."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pronk_ros.bag.info import format_bag_info
from pronk_ros.bag.reader import read_bag_summary


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="bag directory (with metadata.yaml) or .mcap file")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="show every offered QoS profile and the type hashes")
    parser.add_argument("-t", "--topic-name", action="store_true",
                        help="only print the topic names, one a line")


def run(args: argparse.Namespace) -> int:
    summary = read_bag_summary(args.bag)
    for warning in summary.warnings:
        print(f"pronk bag info: warning: {warning}", file=sys.stderr)
    if args.topic_name:
        sys.stdout.write("".join(f"{t.metadata.name}\n" for t in summary.topics))
    else:
        sys.stdout.write(format_bag_info(summary, verbose=args.verbose))
    return 0
