"""Network hygiene: the test session and every child process are loopback-only in own domain."""

from __future__ import annotations

import os
import sys

from pronk_ros.ros.environment import ros_environment


def test_session_environment_is_loopback_only(ros_domain: int) -> None:
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert os.environ["ROS_DOMAIN_ID"] == str(ros_domain)
    assert 1 <= ros_domain <= 101


def test_child_processes_receive_both_variables(ros_processes, ros_domain: int) -> None:
    code = ("import os; print('range=' + os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']); "
            "print('domain=' + os.environ['ROS_DOMAIN_ID'])")
    child = ros_processes.start("env-probe", [sys.executable, "-c", code])
    assert child.wait(30) == 0
    assert child.wait_for_output(f"domain={ros_domain}", timeout=5)
    assert "range=LOCALHOST" in child.output


def test_ros_environment_overrides_a_wider_discovery_range() -> None:
    env = ros_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, domain_id=42)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["ROS_DOMAIN_ID"] == "42"
