"""Process supervision: signal escalation is applied, reported, and fails the harness check."""

from __future__ import annotations

import signal
import sys
import time

from pronk_ros.ros.environment import ros_environment
from pronk_ros.ros.processes import ManagedProcess
from tests.harness import ProcessHarness

IGNORES_SIGINT = (
    "import signal, time\n"
    "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
    "print('ready', flush=True)\n"
    "while True: time.sleep(0.1)\n"
)
IGNORES_EVERYTHING_BUT_KILL = IGNORES_SIGINT.replace(
    "print(", "signal.signal(signal.SIGTERM, signal.SIG_IGN)\nprint(")
SHORT_LADDER = ((signal.SIGINT, 0.5), (signal.SIGINT, 0.5), (signal.SIGTERM, 0.5),
                (signal.SIGKILL, 5.0))


def start(code: str) -> ManagedProcess:
    process = ManagedProcess("stubborn", [sys.executable, "-c", code], ros_environment())
    assert process.wait_for_output("ready", timeout=30)
    return process


def test_sigint_ignoring_process_is_escalated_to_sigterm() -> None:
    report = start(IGNORES_SIGINT).stop(SHORT_LADDER)
    assert report.signals == ("SIGINT", "SIGINT", "SIGTERM")
    assert report.returncode == -signal.SIGTERM
    problems = ProcessHarness.check(report, "")
    assert problems and "SIGINT -> SIGINT -> SIGTERM" in problems[0]


def test_process_ignoring_sigterm_is_killed_and_reported() -> None:
    report = start(IGNORES_EVERYTHING_BUT_KILL).stop(SHORT_LADDER)
    assert report.killed
    assert report.returncode == -signal.SIGKILL
    assert "SIGKILL" in ProcessHarness.check(report, "ready")[0]


def test_well_behaved_process_stops_at_first_sigint() -> None:
    code = ("import time\nprint('ready', flush=True)\n"
            "try:\n    time.sleep(60)\nexcept KeyboardInterrupt:\n    pass\n")
    report = start(code).stop(SHORT_LADDER)
    assert report.signals == ("SIGINT",)
    assert report.clean
    assert ProcessHarness.check(report, "") == []


def test_nonzero_exit_is_a_problem() -> None:
    process = ManagedProcess("fails", [sys.executable, "-c", "raise SystemExit(3)"],
                             ros_environment())
    process.wait(30)
    report = process.stop()
    assert report.signals == () and report.returncode == 3
    assert "returncode 3" in ProcessHarness.check(report, "")[0]


def alive(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_stopping_reaches_grandchildren() -> None:
    code = ("import subprocess, sys, time\n"
            "child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])\n"
            "print('ready', child.pid, flush=True)\n"
            "time.sleep(60)\n")
    process = start(code)
    grandchild = int(process.output.split()[1])
    assert alive(grandchild)
    process.stop(SHORT_LADDER)
    deadline = time.monotonic() + 5
    while alive(grandchild) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive(grandchild), "grandchild survived its parent's stop"


def test_children_die_when_their_supervisor_is_killed() -> None:
    code = ("import sys, time\n"
            "from pronk_ros.ros.environment import ros_environment\n"
            "from pronk_ros.ros.processes import ManagedProcess\n"
            "child = ManagedProcess('c', [sys.executable, '-c', 'import time; time.sleep(60)'],"
            " ros_environment())\n"
            "print('ready', child.pid, flush=True)\n"
            "time.sleep(60)\n")
    supervisor = start(code)
    child = int(supervisor.output.split()[1])
    assert alive(child)
    supervisor.send(signal.SIGKILL)
    supervisor.wait(10)
    deadline = time.monotonic() + 10
    while alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive(child), "a supervised child outlived its SIGKILLed supervisor"


def test_a_child_stops_at_sigint_even_when_the_supervisor_ignores_it() -> None:
    # A supervisor started by `cmd &` in a non-interactive shell inherits SIGINT ignored.
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        process = start("import time\nprint('ready', flush=True)\ntime.sleep(60)\n")
    finally:
        signal.signal(signal.SIGINT, previous)
    report = process.stop(SHORT_LADDER)
    assert report.signals == ("SIGINT",)
    assert report.returncode == -signal.SIGINT
