"""A live stream's arrivals and its report every second (the engine of hz and bw)."""

from __future__ import annotations

import argparse
import math
import time
from collections import deque
from collections.abc import Callable
from typing import Protocol

REPORT_PERIOD = 1.0  # s, wall
QUEUE_DEPTH = 1000  # keep-last depth: bursts must not overwrite samples before they are taken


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


def report_stream(args: argparse.Namespace, verb: str,
                  statistics: Callable[[Arrivals], Report | None], *,
                  announce: bool = False) -> int:
    """Subscribe raw to ``args.topic`` and print ``statistics`` of its arrivals every second.

    Ends after --duration or on Ctrl-C with a final report; GraphTimeoutError below two
    messages. ``announce`` first prints ``Subscribed to [topic]`` (as ros2 topic bw does).
    """
    from pronk_ros.cli.topic.graph import GraphTimeoutError, ToolNode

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
