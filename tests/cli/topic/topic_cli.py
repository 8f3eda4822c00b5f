"""Shared by the live `pronk topic` tests: running the verb in-process and reading its errors."""

from __future__ import annotations

from pronk_ros.cli import main

SIM = "pronk_ros.ros.sim_node"
#: A lockstep sim that holds still until one ApexState subscriber appears, then runs one stride
#: (no controller: it applies its built-in command after 50 ms) and exits 0.
ONE_STRIDE = ("--ros-args", "-p", "plant:=slip", "-p", "strides:=1", "-p", "subscribers:=1",
              "-p", "command_timeout:=0.05", "-p", "startup_timeout:=120.0")
DEADLINE = "30"  # s: generous discovery / message deadlines on a loaded 2-core machine


def run_cli(capfd, *argv: str) -> tuple[int, str, str]:
    """Exit code, stdout and stderr (both file descriptors) of `pronk topic ARGV`."""
    code = main(["topic", *argv])
    out, err = capfd.readouterr()
    return code, out, err


def one_error_line(err: str) -> str:
    """The only line of ``err``, asserted to be the dispatcher's one-line error."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("pronk topic: error: ") and "Traceback" not in err
    return lines[0]
