"""Not supported here: ros2 topic delay (header stamp to arrival); `pronk topic hz` for rates.

The suite's header stamps are simulated time (the simulator's /clock), not the sender's wall
clock, so the delay ros2 computes would compare two different clocks.
"""

from __future__ import annotations

import argparse

from pronk_ros.cli.arguments import UsageError

REASON = ("not supported: the suite's header stamps are simulated time, not the sender's wall "
          "clock (`pronk topic hz` measures rates)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("arguments", nargs=argparse.REMAINDER, help="ros2's, not read")


def run(args: argparse.Namespace) -> int:
    raise UsageError(REASON, prog="pronk topic delay")
