"""Measure a topic's bandwidth from the sizes of its serialized messages (like ros2 topic bw).

Subscribes raw, as hz does, and times each sample by its DDS receive timestamp, leaving out
the backlog delivered at the match. Sizes are the serialized (CDR) lengths, encapsulation
header included. Prints a report every second over the last --window messages in ros2 topic
bw's units (B, KB or MB, decimal, chosen by the bandwidth); --duration ends the run.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass

from pronk_ros.cli.topic.arguments import add_stream_arguments

DEFAULT_WINDOW = 100  # messages, as ros2 topic bw


@dataclass(frozen=True)
class BandwidthStatistics:
    """Bandwidth over a window of arrivals [B/s]; message size mean, min, max [bytes]."""

    bytes_per_second: float
    mean_size: float
    min_size: int
    max_size: int
    window: int  # messages in the window

    def describe(self) -> str:
        """The two lines of a ros2 topic bw report, every value in the bandwidth's unit."""
        scale, unit, digits = ((1.0, "B", 0) if self.bytes_per_second < 1e3 else
                               (1e3, "KB", 2) if self.bytes_per_second < 1e6 else
                               (1e6, "MB", 2))
        bw, mean, low, high = (f"{value / scale:.{digits}f} {unit}" for value in
                               (self.bytes_per_second, self.mean_size, self.min_size,
                                self.max_size))
        return (f"{bw}/s from {self.window} messages\n"
                f"\tMessage size mean: {mean} min: {low} max: {high}")


def bandwidth_statistics(stamps_ns: Sequence[int],
                         sizes: Sequence[int]) -> BandwidthStatistics | None:
    """Statistics of samples received at ``stamps_ns`` [ns] with ``sizes`` [bytes]; None below
    two samples.

    The bandwidth is the bytes that arrived after the first sample over the time since it,
    so a steady stream of s bytes at f Hz reads s * f.
    """
    samples = sorted(zip(stamps_ns, sizes, strict=True))
    if len(samples) < 2:
        return None
    span = (samples[-1][0] - samples[0][0]) * 1e-9
    after_first = sum(size for _, size in samples[1:])
    lengths = [size for _, size in samples]
    return BandwidthStatistics(
        bytes_per_second=after_first / span if span > 0.0 else float("inf"),
        mean_size=sum(lengths) / len(lengths), min_size=min(lengths), max_size=max(lengths),
        window=len(lengths))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_stream_arguments(parser, window=DEFAULT_WINDOW)


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.topic.stream import report_stream

    return report_stream(args, "bw",
                         lambda arrivals: bandwidth_statistics(arrivals.stamps, arrivals.sizes),
                         announce=True)
