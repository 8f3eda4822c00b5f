"""pronk launch runs in ROS_DOMAIN_ID when it is set, so a second shell reaches the run."""

from __future__ import annotations

import re
import sys

import pytest

from pronk_ros.cli import main
from pronk_ros.ros.environment import ros_environment

pytestmark = pytest.mark.ros


def test_a_launch_in_the_environments_domain_is_seen_by_node_list(ros_processes, ros_domain,
                                                                  capfd) -> None:
    # The harness gives the launcher the session's ROS_DOMAIN_ID and no --domain-id.
    launcher = ros_processes.start("launch", [
        sys.executable, "-m", "pronk_ros.cli", "launch", "--param", "pronk_sim:plant:=slip",
        "--mode", "realtime", "--strides", "60", "--no-record", "--no-colour"])
    reach = f"ROS_DOMAIN_ID={ros_domain} pronk topic list"
    assert launcher.wait_for_output(f"reach the run from another shell: {reach}", 120), \
        launcher.output
    assert f"domain {ros_domain}: started" in launcher.output
    # This process, the same domain; a new participant can miss a node's first announcement.
    suite, listed = {"/pronk_sim", "/pronk_controller", "/pronk_adapter"}, set()
    for _ in range(4):
        assert main(["node", "list", "--spin-time", "5"]) == 0
        listed |= set(capfd.readouterr().out.splitlines())
        if suite <= listed:
            break
    assert suite <= listed, listed
    assert launcher.wait(240) == 0, launcher.output
    assert f"domain:           {ros_domain} ({reach})" in launcher.output
    # A realtime launch prints its progress every 5 s; the summary lines stay as they were.
    assert re.search(r"\[launch\] status: stride \d+/60, \d+ s, ", launcher.output), \
        launcher.output
    assert re.search(r"^final error: .* norm [0-9.]+%$", launcher.output, re.MULTILINE)
    assert re.search(r"^final k_hat: +[0-9.]+ N/m$", launcher.output, re.MULTILINE)


def test_an_invalid_ros_domain_id_is_a_usage_error(ros_domain) -> None:
    import subprocess

    env = ros_environment(domain_id=ros_domain)
    for value, reason in (("300", "must lie in 0..232, got 300"), ("abc", "not an integer")):
        env["ROS_DOMAIN_ID"] = value
        done = subprocess.run([sys.executable, "-m", "pronk_ros.cli", "launch", "--no-record",
                               "--strides", "1"], env=env, capture_output=True, text=True,
                              timeout=120)
        assert (done.returncode, done.stdout) == (2, "")
        assert done.stderr == (f"pronk launch: error: ROS_DOMAIN_ID={value!r}: {reason} "
                               "(unset it for a free domain)\n")
