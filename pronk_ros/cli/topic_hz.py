"""Measure a topic's message rate from DDS receive timestamps (like ros2 topic hz).

Intervals come from each sample's ``received_timestamp`` (the middleware's reception time), not
from when Python got to the callback, so executor latency and batching do not distort them.
Samples published before the subscription matched are left out: a reliable writer delivers
them in one burst at the match. Prints a report every second over the last --window messages;
--duration ends the run.
"""

from __future__ import annotations

import argparse
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Protocol

from pronk_ros.cli.arguments import positive_float, positive_int
from pronk_ros.cli.topic import add_spin_time_argument

REPORT_PERIOD = 1.0  # s, wall
QUEUE_DEPTH = 1000  # keep-last depth: bursts must not overwrite samples before they are taken


@dataclass(frozen=True)
class RateStatistics:
    """Rate over a window of arrivals: mean rate [Hz]; interval min, max, std dev [s]."""

    rate: float
    min_interval: float
    max_interval: float
    std_interval: float
    window: int  # messages in the window

    def describe(self) -> str:
        """The two lines of a ros2 topic hz report."""
        return (f"average rate: {self.rate:.3f}\n"
                f"\tmin: {self.min_interval:.3f}s max: {self.max_interval:.3f}s "
                f"std dev: {self.std_interval:.5f}s window: {self.window}")


def rate_statistics(stamps_ns: Sequence[int]) -> RateStatistics | None:
    """Statistics of the intervals between arrival times [ns]; None below two arrivals."""
    ordered = sorted(stamps_ns)
    if len(ordered) < 2:
        return None
    intervals = [(b - a) * 1e-9 for a, b in pairwise(ordered)]
    mean = (ordered[-1] - ordered[0]) * 1e-9 / len(intervals)
    variance = sum((x - mean) ** 2 for x in intervals) / len(intervals)
    return RateStatistics(rate=1.0 / mean if mean > 0.0 else math.inf,
                          min_interval=min(intervals), max_interval=max(intervals),
                          std_interval=math.sqrt(variance), window=len(ordered))


class Arrivals:
    """Receive times [ns] and serialized sizes [bytes] of the last ``window`` samples of a
    stream, backlog left out."""

    def __init__(self, window: int) -> None:
        self.stamps: deque[int] = deque(maxlen=window)
        self.sizes: deque[int] = deque(maxlen=window)
        self.first_received: int | None = None

    def add(self, received_ns: int, source_ns: int, size: int) -> None:
        """Record one sample from its message info (``source_ns`` 0: unknown) and length."""
        if self.first_received is None:
            self.first_received = received_ns
        # Published before the first delivery: part of the burst that completes the match.
        # Publisher and subscriber share this host's clock (the graph is loopback-only).
        if 0 < source_ns < self.first_received:
            return
        self.stamps.append(received_ns)
        self.sizes.append(size)


class Report(Protocol):
    """Statistics a stream verb prints."""

    def describe(self) -> str: ...


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_stream_arguments(parser, window=10000)


def run(args: argparse.Namespace) -> int:
    return report_stream(args, "hz", lambda arrivals: rate_statistics(arrivals.stamps))


def add_stream_arguments(parser: argparse.ArgumentParser, *, window: int) -> None:
    """The arguments of a verb that reports on a live stream (hz, bw)."""
    parser.add_argument("topic", help="topic name, e.g. /pronk/body_state")
    parser.add_argument("-w", "--window", type=positive_int, default=window, metavar="N",
                        help=f"messages the statistics cover (default {window})")
    parser.add_argument("--duration", type=positive_float, metavar="S",
                        help="stop after S seconds, print the final report (exit 1 if fewer "
                             "than two messages arrived); default: until Ctrl-C")
    add_spin_time_argument(parser)


def report_stream(args: argparse.Namespace, verb: str,
                  statistics: Callable[[Arrivals], Report | None], *,
                  announce: bool = False) -> int:
    """Subscribe raw to ``args.topic`` and print ``statistics`` of its arrivals every second.

    Ends after --duration or on Ctrl-C with a final report; GraphTimeoutError below two
    messages. ``announce`` first prints ``Subscribed to [topic]`` (as ros2 topic bw does).
    """
    from pronk_ros.cli.topic_graph import GraphTimeoutError, ToolNode

    arrivals = Arrivals(args.window)
    with ToolNode(verb) as tool:
        topic = tool.resolve(args.topic)
        message_type = tool.topic_class(topic, None, args.spin_time)
        # Volatile even for latched publishers: their history would arrive as one burst at
        # subscription and inflate the rate.
        qos = tool.adapted_qos(topic, durability="volatile", depth=QUEUE_DEPTH)

        def on_sample(data: bytes, info: dict) -> None:
            arrivals.add(info["received_timestamp"], info["source_timestamp"], len(data))

        tool.node.create_subscription(message_type, topic, on_sample, qos, raw=True)
        if announce:
            print(f"Subscribed to [{topic}]", flush=True)
        start = time.monotonic()
        end = math.inf if args.duration is None else start + args.duration
        reports = 0
        last = None
        try:
            while True:
                reports += 1
                report_at = min(start + reports * REPORT_PERIOD, end)
                tool.spin_for(max(report_at - time.monotonic(), 0.0))
                newest = arrivals.stamps[-1] if arrivals.stamps else None
                report = statistics(arrivals)
                if report_at >= end:
                    break
                print(report.describe() if newest != last and report else "no new messages",
                      flush=True)
                last = newest
        except KeyboardInterrupt:
            report = statistics(arrivals)
    if report is None:
        raise GraphTimeoutError(f"fewer than two messages on {topic} in "
                                f"{time.monotonic() - start:.1f} s")
    print(report.describe(), flush=True)
    return 0
