"""Verbs such as `topic`, `bag play` and `bag record` start ROS nodes: every test here runs
in the session's own ROS_DOMAIN_ID, loopback-only."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _in_ros_domain(ros_domain: int) -> int:
    """Reserve the run's ROS domain before any test here can create a node."""
    return ros_domain
