"""Per-node counters published as diagnostic_msgs/DiagnosticArray at a low rate.

Every occurrence is counted; its warning is logged at most once per ``LOG_INTERVAL`` per key,
so a flood of bad messages costs a counter increment each, not a /rosout line each.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from pronk_ros.ros.topics import DIAGNOSTICS, DIAGNOSTICS_QOS

PERIOD = 1.0  # s, wall clock
LOG_INTERVAL = 1.0  # s, wall clock: at most one warning line per key in this time


class NodeDiagnostics:
    """Counts what went wrong (rejected messages, timeouts, misses) and what it cost.

    ``now`` is the wall clock of the log rate limit (monotonic seconds).
    """

    def __init__(self, node: Node, *, period: float = PERIOD,
                 now: Callable[[], float] = time.monotonic) -> None:
        self._node = node
        self._now = now
        self.counts: Counter[str] = Counter()
        self.values: dict[str, float] = {}
        self.last_problem = ""
        self._logged: dict[str, tuple[float, int]] = {}  # key: (time, count) of its last line
        self._publisher = node.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self._timer = node.create_timer(period, self.publish)

    def count(self, key: str, problem: str | None = None) -> None:
        """Count one occurrence of ``key``; warn ``problem`` if given, once per LOG_INTERVAL."""
        self.counts[key] += 1
        if problem is None:
            return
        self.last_problem = problem
        now, total = self._now(), self.counts[key]
        last = self._logged.get(key)
        if last is not None and now - last[0] < LOG_INTERVAL:
            return
        unlogged = total - (last[1] if last else 0) - 1
        suffix = f"; {unlogged} more since the last line" if unlogged else ""
        self._logged[key] = (now, total)
        self._node.get_logger().warning(f"{problem} ({key}: {total}{suffix})")

    def status(self) -> DiagnosticStatus:
        problems = sum(n for key, n in self.counts.items() if key.startswith(("rejected",
                                                                               "missed")))
        level = DiagnosticStatus.WARN if problems else DiagnosticStatus.OK
        values = [KeyValue(key=k, value=str(v)) for k, v in sorted(self.counts.items())]
        values += [KeyValue(key=k, value=f"{v:.6g}") for k, v in sorted(self.values.items())]
        return DiagnosticStatus(level=level, name=self._node.get_fully_qualified_name(),
                                message=self.last_problem or "ok",
                                hardware_id="pronk_ros", values=values)

    def publish(self) -> None:
        array = DiagnosticArray(status=[self.status()])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._publisher.publish(array)

    def summary(self) -> str:
        counts = ", ".join(f"{k}={v}" for k, v in sorted(self.counts.items())) or "no events"
        return counts
