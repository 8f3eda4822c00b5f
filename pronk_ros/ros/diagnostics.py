"""Per-node counters published as diagnostic_msgs/DiagnosticArray at a low rate."""

from __future__ import annotations

from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from pronk_ros.ros.topics import DIAGNOSTICS, DIAGNOSTICS_QOS

PERIOD = 1.0  # s, wall clock


class NodeDiagnostics:
    """Counts what went wrong (rejected messages, timeouts, misses) and what it cost."""

    def __init__(self, node: Node, *, period: float = PERIOD) -> None:
        self._node = node
        self.counts: Counter[str] = Counter()
        self.values: dict[str, float] = {}
        self.last_problem = ""
        self._publisher = node.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_QOS)
        self._timer = node.create_timer(period, self.publish)

    def count(self, key: str, problem: str | None = None) -> None:
        """Count one occurrence of ``key``; log ``problem`` as a warning when given."""
        self.counts[key] += 1
        if problem is not None:
            self.last_problem = problem
            self._node.get_logger().warning(f"{problem} ({key}: {self.counts[key]})")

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
