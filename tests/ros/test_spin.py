"""The life of a suite node's process (`pronk_ros.ros.spin`), in real processes."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from pronk_ros.ros.environment import ros_environment

pytestmark = pytest.mark.ros

#: A node's main, then a SIGINT (the stop ladder's second, 10 s after the first) arriving while
#: the process is still ending.
LATE_SIGINT = """
import os, signal, sys, time
from pronk_ros.ros import {module} as node
code = node.main(["--ros-args", *sys.argv[1:]])
os.kill(os.getpid(), signal.SIGINT)
time.sleep(0.3)
print("exiting", code, flush=True)
sys.exit(code)
"""


@pytest.mark.parametrize("module, args, running", [
    ("sim_node", ("-p", "plant:=slip", "-p", "strides:=1", "-p", "subscribers:=0", "-p",
                  "body_state_rate:=0.0", "-p", "command_timeout:=0.01"), None),
    ("recorder_node", ("-p", "output:={bag}", "-p", "all:=true"), "recording to"),
])
def test_a_sigint_after_the_node_stopped_does_not_kill_its_process(
        module: str, args: tuple[str, ...], running: str | None, ros_domain: int,
        tmp_path: Path) -> None:
    """Before: the handlers were put back as the node ended; a SIGINT then killed the process
    (-2, "controller: returncode -2 (SIGINT -> SIGINT)" at a loaded teardown). The simulator
    ends its one-stride run by itself, the recorder at a first SIGINT once it records."""
    argv = [a.format(bag=tmp_path / "bag") for a in args]
    process = subprocess.Popen([sys.executable, "-c", LATE_SIGINT.format(module=module), *argv],
                               env=ros_environment(domain_id=ros_domain), text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    assert process.stdout is not None
    lines = []
    for line in process.stdout if running else ():
        lines.append(line)
        if running in line:
            process.send_signal(signal.SIGINT)
            break
    rest, _ = process.communicate(timeout=120)
    output = "".join(lines) + rest
    assert process.returncode == 0, output
    assert "exiting 0" in output, output
