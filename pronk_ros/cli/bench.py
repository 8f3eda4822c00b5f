"""Run a benchmark (plants, controller, ...) and print its figures against its baseline."""

from __future__ import annotations

import argparse
import importlib

#: Benchmark name -> module under pronk_ros.bench; each has `main(argv: list[str]) -> int`.
BENCHMARKS: dict[str, str] = {
    "all": "all_benchmarks",
    "plants": "plants",
    "controller": "controller",
    "record": "record",
    "ros": "ros",
    "play": "play",
    "sweep": "sweep",
    "cli": "cli",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=sorted(BENCHMARKS), help="which benchmark to run")
    parser.add_argument("options", nargs=argparse.REMAINDER,
                        help="options passed to the benchmark (see `pronk bench NAME --help`)")


def run(args: argparse.Namespace) -> int:
    module = importlib.import_module(f"pronk_ros.bench.{BENCHMARKS[args.name]}")
    return int(module.main(list(args.options)))
