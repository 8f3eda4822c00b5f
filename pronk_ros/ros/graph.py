"""Waiting on the ROS graph with deadlines (rclpy 7.1 has no wait_for_publishers)."""

from __future__ import annotations

import time

from rclpy.node import Node

POLL_PERIOD = 0.02  # s


def wait_for_publishers(node: Node, topic: str, count: int = 1, timeout: float = 10.0) -> bool:
    """True once ``topic`` has at least ``count`` publishers, False at the deadline."""
    deadline = time.monotonic() + timeout
    while node.count_publishers(topic) < count:
        if time.monotonic() > deadline:
            return False
        time.sleep(POLL_PERIOD)
    return True


def wait_for_subscribers(node: Node, topic: str, count: int = 1, timeout: float = 10.0) -> bool:
    """True once ``topic`` has at least ``count`` subscribers, False at the deadline."""
    deadline = time.monotonic() + timeout
    while node.count_subscribers(topic) < count:
        if time.monotonic() > deadline:
            return False
        time.sleep(POLL_PERIOD)
    return True
