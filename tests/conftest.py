"""Session-wide test environment and the multi-process ROS harness fixture.

ROS is set up only where it is needed: the first test that asks for ``ros_domain`` (directly,
through the other ROS fixtures, or by the autouse fixture of tests/ros and tests/cli) reserves
the run's own ROS_DOMAIN_ID and makes DDS loopback-only, and every child process inherits both
(tests/ros/test_environment.py checks it). tests/core needs no ROS wheel, and neither it nor
tests/bag starts a ROS graph (tests/test_ros_free.py).

Property tests draw the same examples on every run (hypothesis profile ``repeatable``), so CI
judges the code, not the draw; ``pytest --hypothesis-profile explore`` draws fresh ones on every
run to hunt for new counterexamples (add any found as an ``@example``).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest
from hypothesis import settings

if TYPE_CHECKING:
    from tests.harness import ProcessHarness

settings.register_profile("repeatable", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile("repeatable")


def sigint_ignored() -> bool:
    """Whether this process ignores SIGINT (its SigIgn mask: also a handler set outside
    Python's `signal`), which every process it starts would inherit."""
    with open("/proc/self/status", encoding="ascii") as status:
        mask = next(line for line in status if line.startswith("SigIgn:"))
    return bool(int(mask.split()[1], 16) & (1 << (signal.SIGINT - 1)))


def pytest_sessionstart(session: pytest.Session) -> None:
    """Started as a background job of a shell without job control (``./scripts/test.sh &`` in
    a script, nohup), pytest inherits SIGINT ignored (POSIX), and so would every process a test
    starts: the Ctrl-C tests, which expect 130, failed 7 of 7 in such a run. A run in the
    foreground has Python's handler; so has this one."""
    if sigint_ignored():
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(autouse=True)
def _sigint_left_as_found() -> Iterator[None]:
    """A test that leaves SIGINT ignored in the pytest process fails, and the handler is put
    back: else every process started later inherits the ignored SIGINT, and Ctrl-C tests far
    away fail instead (a fresh-clone run: 7 of them ended 0 or 1 instead of 130)."""
    handler, ignored = signal.getsignal(signal.SIGINT), sigint_ignored()
    yield
    if not ignored and sigint_ignored():
        left = signal.getsignal(signal.SIGINT)
        signal.signal(signal.SIGINT, handler)
        pytest.fail(f"the test left SIGINT ignored in this process (handler {left!r}, was "
                    f"{handler!r})")


@pytest.fixture(autouse=True)
def _no_launch_left_running() -> Iterator[None]:
    """A launch a test left running (it failed before the launch's end) is stopped: else its
    nodes go on publishing on the session's domain into the tests after it."""
    yield
    if (harness := sys.modules.get("tests.harness")) is not None:
        harness.end_leftover_launches()


@pytest.fixture(scope="session")
def ros_domain() -> Iterator[int]:
    """Reserve a ROS_DOMAIN_ID for the session (locked on 127.0.0.1 and seen unused) and make
    DDS loopback-only in-process."""
    from pronk_ros.ros.environment import reserved_domain, ros_environment

    with reserved_domain() as reserved:
        os.environ.update(ros_environment(domain_id=reserved))
        yield reserved


@pytest.fixture
def ros_processes(ros_domain: int) -> Iterator[ProcessHarness]:
    """Start real processes; at teardown stop them and fail on SIGKILL or non-zero exits."""
    from tests.harness import ProcessHarness

    harness = ProcessHarness(ros_domain)
    try:
        yield harness
    finally:
        problems = harness.shutdown()
        if problems:
            pytest.fail("\n".join(problems))


@pytest.fixture
def collector_factory(ros_domain: int) -> Iterator:
    """Make TopicCollectors in the test's domain; all are closed at teardown."""
    from tests.harness import TopicCollector

    made: list[TopicCollector] = []

    def make(topics: dict[str, type], qos=None) -> TopicCollector:
        collector = TopicCollector(topics, qos)
        made.append(collector)
        return collector

    yield make
    for collector in made:
        collector.close()


RECORDED_SCENARIO = "stiffness_low_20"
SLIMPOD_STRIDES = 4


@pytest.fixture(scope="session")
def recorded_run_bag(tmp_path_factory, ros_domain: int):
    """A real recording: `pronk launch` of 15 SLIP strides of RECORDED_SCENARIO, with bag."""
    from tests.harness import launch_with_bag

    bag = tmp_path_factory.mktemp("recorded") / "run"
    launch_with_bag(bag, ros_domain, "--scenario", RECORDED_SCENARIO, "--param",
                    "pronk_sim:plant:=slip", "--strides", "15")
    return bag


@pytest.fixture(scope="session")
def slimpod_run_bag(tmp_path_factory, ros_domain: int):
    """A real recording of the default plant and its robot view: `pronk launch` of
    SLIMPOD_STRIDES Slimpod strides of RECORDED_SCENARIO, with bag (read it, never change it:
    the robot-view and the Foxglove tests share it)."""
    from tests.harness import launch_with_bag

    bag = tmp_path_factory.mktemp("slimpod") / "run"
    launch_with_bag(bag, ros_domain, "--scenario", RECORDED_SCENARIO, "--strides",
                    str(SLIMPOD_STRIDES))
    return bag


@pytest.fixture
def small_disk(tmp_path: Path):
    """A 4 MiB tmpfs, room for a few bag chunks (needs root and mount(8)); skipped otherwise."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("a full disk needs a small tmpfs: mount(8) as root is not available")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(disk)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)
