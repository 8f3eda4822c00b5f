"""The life of a suite node's process (`pronk_ros.ros.spin`), in real processes."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pronk_ros.ros.environment import ros_environment

pytestmark = pytest.mark.ros

#: A simulator that ends its own short run, then the launcher's second Ctrl-C (its ladder sends
#: one 10 s after the first) arriving while the process is still ending.
LATE_SIGINT = """
import os, signal, sys, time
from pronk_ros.ros import sim_node
code = sim_node.main(["--ros-args", "-p", "plant:=slip", "-p", "strides:=1", "-p",
                      "subscribers:=0", "-p", "command_timeout:=0.01", "-p",
                      "body_state_rate:=0.0"])
os.kill(os.getpid(), signal.SIGINT)
time.sleep(0.3)
print("exiting", code, flush=True)
sys.exit(code)
"""


def test_a_sigint_after_the_node_stopped_does_not_kill_its_process(ros_domain: int) -> None:
    """Before: the handlers were put back as the node ended; a SIGINT then killed the process
    (-2, "controller: returncode -2 (SIGINT -> SIGINT)" at a loaded teardown)."""
    result = subprocess.run([sys.executable, "-c", LATE_SIGINT], capture_output=True, text=True,
                            env=ros_environment(domain_id=ros_domain), timeout=120)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    assert "exiting 0" in output and "pronk_sim: 1 strides" in output, output
