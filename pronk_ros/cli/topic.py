"""Inspect, echo, measure and publish live ROS topics (like `ros2 topic`).

Sub-verbs are modules under pronk_ros.cli with `add_arguments(parser)` and `run(args)`; the
first line of each module's docstring is its help. They import rclpy only when they run, so
other verbs start fast. Every node they create is loopback-only, in ROS_DOMAIN_ID.
"""

from __future__ import annotations

import argparse
import os
import sys

from pronk_ros.cli.arguments import positive_float, positive_int

#: Sub-verb name -> module under pronk_ros.cli.
SUBVERBS: dict[str, str] = {
    "list": "topic_list",
    "type": "topic_type",
    "find": "topic_find",
    "info": "topic_info",
    "echo": "topic_echo",
    "hz": "topic_hz",
    "bw": "topic_bw",
    "pub": "topic_pub",
}

#: Longest wait for a topic to appear in the graph [s, wall] (--spin-time's default). A new
#: participant is usually discovered within 0.2 s, but may wait for the next FastDDS
#: announcement (every 3 s).
DISCOVERY_TIMEOUT = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from pronk_ros.cli import add_verbs

    add_verbs(parser, SUBVERBS, dest="subverb", run_key="_topic_run")


def run(args: argparse.Namespace) -> int:
    try:
        return int(args._topic_run(args) or 0)
    except BrokenPipeError:
        # `pronk topic echo ... | head`: the reader left; end quietly, as a filter should.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def add_spin_time_argument(parser: argparse.ArgumentParser, default: float = DISCOVERY_TIMEOUT,
                           what: str = "longest wait for the topic to appear") -> None:
    parser.add_argument("--spin-time", type=positive_float, default=default, metavar="S",
                        help=f"{what} [s] (default {default:g})")


def add_qos_arguments(parser: argparse.ArgumentParser, *, adapted: bool) -> None:
    """The `--qos-*` flags of ros2 topic echo/pub."""
    origin = "adapted to the publishers" if adapted else "reliable, transient_local"
    parser.add_argument("--qos-reliability", choices=("reliable", "best_effort",
                                                      "system_default"),
                        help=f"reliability (default: {origin})")
    parser.add_argument("--qos-durability", choices=("volatile", "transient_local",
                                                     "system_default"),
                        help=f"durability (default: {origin})")
    parser.add_argument("--qos-history", choices=("keep_last", "keep_all", "system_default"),
                        default="keep_last", help="history (default keep_last)")
    parser.add_argument("--qos-depth", type=positive_int, default=10, metavar="N",
                        help="queue depth for keep_last (default 10)")

