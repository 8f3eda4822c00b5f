"""Waiting on the ROS graph with deadlines (rclpy 7.1 has no wait_for_publishers)."""

from __future__ import annotations

import time

from rclpy.node import Node
from rclpy.publisher import Publisher

POLL_PERIOD = 0.02  # s


def wait_for_publishers(node: Node, topic: str, count: int = 1, timeout: float = 10.0) -> bool:
    """True once ``topic`` has at least ``count`` publishers, False at the deadline."""
    deadline = time.monotonic() + timeout
    while node.count_publishers(topic) < count:
        if time.monotonic() > deadline:
            return False
        time.sleep(POLL_PERIOD)
    return True


def wait_for_matched(publisher: Publisher, count: int = 1, timeout: float = 10.0) -> bool:
    """True once ``publisher`` is matched with at least ``count`` subscriptions, False at the
    deadline. Matched, not merely listed in the graph: discovery can list a reader before the
    writer has matched it, and a volatile message published in between never reaches it."""
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() < count:
        if time.monotonic() > deadline:
            return False
        time.sleep(POLL_PERIOD)
    return True
