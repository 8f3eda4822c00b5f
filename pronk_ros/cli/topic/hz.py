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
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

from pronk_ros.cli.topic.arguments import add_stream_arguments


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


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_stream_arguments(parser, window=10000)


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.topic.stream import report_stream

    return report_stream(args, "hz", lambda arrivals: rate_statistics(arrivals.stamps))
