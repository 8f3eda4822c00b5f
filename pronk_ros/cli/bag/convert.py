"""Rewrite a bag into a new one (like ros2 bag convert): compression, topics, time window, split.

Every kept message keeps its bytes and its log and publish times; topics keep their schema,
offered QoS and type hash; the bag keeps its custom data (the scenario). The output bag appears
only once it is complete. --start/--end are seconds since the epoch, --start-offset/--duration
seconds of log time after the bag's first message or the start (both exact to the ns); the
window includes both ends.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from decimal import Decimal, InvalidOperation
from pathlib import Path

from pronk_ros.bag.convert import ConvertOptions, ConvertResult, convert_bag
from pronk_ros.bag.reader import BagMessage
from pronk_ros.bag.writer import COMPRESSIONS
from pronk_ros.cli.arguments import UsageError, non_negative_float, non_negative_int

PROG = "pronk bag convert"


def seconds_ns(text: str) -> int:
    """Decimal seconds as integer ns, exact (a float would round epoch times to ~200 ns)."""
    try:
        value = Decimal(text.strip())
    except InvalidOperation:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not value.is_finite() or value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return int((value * 1_000_000_000).to_integral_value())


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, nargs="?",
                        help="bag directory (with metadata.yaml) or .mcap file")
    parser.add_argument("-i", "--input", type=Path, action="append", default=[], metavar="BAG",
                        help="the bag, as ros2 spells it (once: merging bags is not supported)")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="DIR",
                        help="the new bag directory (must not exist or be empty; ros2's "
                             "output-options YAML is not read: give the options as flags)")
    parser.add_argument("--compression", choices=tuple(COMPRESSIONS), default="none",
                        help="MCAP chunk compression of the new bag (default none)")
    parser.add_argument("--topics", nargs="+", default=[], metavar="T",
                        help="keep only these topics")
    parser.add_argument("-x", "--exclude", "--exclude-regex", dest="exclude", default="",
                        metavar="REGEX", help="drop topics this regex finds in the name")
    start = parser.add_mutually_exclusive_group()
    start.add_argument("--start", type=seconds_ns, metavar="S",
                       help="keep messages logged at or after S seconds since the epoch")
    start.add_argument("--start-offset", type=seconds_ns, metavar="S",
                       help="keep messages from S seconds after the bag's first message")
    end = parser.add_mutually_exclusive_group()
    end.add_argument("--end", type=seconds_ns, metavar="S",
                     help="keep messages logged at or before S seconds since the epoch")
    end.add_argument("--duration", type=seconds_ns, metavar="S",
                     help="keep S seconds of log time from the start")
    parser.add_argument("-b", "--max-bag-size", type=non_negative_int, default=0, metavar="BYTES",
                        help="split into a new storage file before this size (0 = never)")
    parser.add_argument("-d", "--max-bag-duration", type=non_negative_float, default=0.0,
                        metavar="S", help="split after S seconds of log time (0 = never)")


def convert_options(args: argparse.Namespace) -> ConvertOptions:
    """The core's options from the parsed command line."""
    return ConvertOptions(
        compression=args.compression, topics=tuple(args.topics), exclude=args.exclude,
        start_ns=args.start, end_ns=args.end, start_offset_ns=args.start_offset,
        duration_ns=args.duration, split_size_bytes=args.max_bag_size or None,
        split_duration_s=args.max_bag_duration or None)


def _seconds(ns: int) -> str:
    seconds, nanoseconds = divmod(ns, 1_000_000_000)
    return f"{seconds}.{nanoseconds:09d}"


def result_text(result: ConvertResult) -> str:
    """One line: what the new bag holds."""
    files, topics = len(result.files), len(result.topics)
    window = ("" if result.window is None else
              f", log time {_seconds(result.window[0])} to {_seconds(result.window[1])}")
    return (f"{PROG}: wrote {result.message_count} messages on {topics} "
            f"topic{'s' if topics != 1 else ''} to {result.path} in {files} "
            f"file{'s' if files != 1 else ''} ({result.compression}{window})")


def progress_bar(messages: Iterable[BagMessage], total: int) -> Iterable[BagMessage]:
    """The messages read, counted on a progress bar on stderr when it is a terminal."""
    import sys

    from tqdm import tqdm

    return tqdm(messages, total=total, unit="msg", leave=False, desc=PROG, file=sys.stderr,
                disable=None)


def source_bag(args: argparse.Namespace) -> Path:
    """The one input bag (positional or -i); UsageError for ros2 spellings not taken here."""
    inputs = ([args.bag] if args.bag else []) + args.input
    if len(inputs) != 1:
        raise UsageError("give one bag (BAG or -i BAG)" if not inputs else
                         "merging several bags is not supported: convert them one by one",
                         prog=PROG)
    if args.output.suffix in (".yaml", ".yml") and args.output.is_file():
        raise UsageError(f"-o {args.output}: ros2's output-options YAML is not read; -o names "
                         "the new bag directory, the options are flags (--compression, "
                         "--topics, --exclude, --start/--end, --max-bag-size)", prog=PROG)
    return inputs[0]


def run(args: argparse.Namespace) -> int:
    result = convert_bag(source_bag(args), args.output, convert_options(args), progress_bar)
    print(result_text(result))
    return 0
