"""Multi-process ROS test harness: real nodes as separate OS processes over real DDS."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable, Sequence

from pronk_ros.ros.environment import ros_environment
from pronk_ros.ros.processes import ManagedProcess, StopReport


def start_launch(domain_id: int, *args: str, cwd: str | None = None) -> subprocess.Popen:
    """``pronk launch --no-colour --domain-id DOMAIN ARGS`` as a subprocess in the test's ROS
    domain, its stdout and stderr one text pipe (read it, or it blocks when full)."""
    return subprocess.Popen(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--no-colour", "--domain-id",
         str(domain_id), *args],
        env=ros_environment(domain_id=domain_id), stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, cwd=cwd)


class ProcessHarness:
    """Starts processes in the test's ROS domain and checks how each one ended."""

    def __init__(self, domain_id: int) -> None:
        self.domain_id = domain_id
        self.processes: list[ManagedProcess] = []
        self._may_die: set[str] = set()

    def start_module(self, name: str, module: str, *args: str,
                     env: dict[str, str] | None = None) -> ManagedProcess:
        """Run ``python -m module args...`` as process ``name``."""
        return self.start(name, [sys.executable, "-m", module, *args], env=env)

    def start(self, name: str, argv: Sequence[str],
              env: dict[str, str] | None = None) -> ManagedProcess:
        child_env = ros_environment(domain_id=self.domain_id)
        child_env.update(env or {})
        process = ManagedProcess(name, argv, child_env)
        self.processes.append(process)
        return process

    def allow_abnormal_exit(self, name: str) -> None:
        """Don't fail the test for how ``name`` ends (a test killed it on purpose)."""
        self._may_die.add(name)

    def shutdown(self) -> list[str]:
        """Stop every process (newest first); describe each one that did not end cleanly."""
        problems = []
        for process in reversed(self.processes):
            report = process.stop()
            if process.name not in self._may_die:
                problems.extend(self.check(report, process.output))
        return problems

    @staticmethod
    def check(report: StopReport, output: str) -> list[str]:
        """Problems with how a process ended: it needed SIGKILL or exited non-zero."""
        if report.clean:
            return []
        tail = "\n".join(output.splitlines()[-60:])  # room for a SIGUSR1 stack dump
        return [f"{report.describe()}\n--- last output of {report.name} ---\n{tail}"]


class TopicCollector:
    """An in-process node that records every message of some topics, spun in a thread.

    ``qos`` None subscribes each topic with the profile it is published with (transient local
    for topics of no suite node).
    """

    def __init__(self, topics: dict[str, type], qos=None) -> None:
        from pronk_ros.ros.spin import OwnNode
        from pronk_ros.ros.topics import ANSWER_QOS, TOPIC_QOS

        self.own = OwnNode("test_collector")
        self.node = self.own.node
        self.messages: dict[str, list] = {topic: [] for topic in topics}
        self.subscriptions = {
            topic: self.node.create_subscription(message_type, topic,
                                                 self.messages[topic].append,
                                                 qos or TOPIC_QOS.get(topic, ANSWER_QOS))
            for topic, message_type in topics.items()}
        self.own.spin_in_background()

    def wait_matched(self, topic: str, publishers: int, timeout: float) -> bool:
        """True once the subscription to ``topic`` is matched with ``publishers`` writers."""
        import time

        deadline = time.monotonic() + timeout
        while self.subscriptions[topic].get_publisher_count() < publishers:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def wait_for(self, topic: str, count: int, timeout: float) -> bool:
        import time

        deadline = time.monotonic() + timeout
        while len(self.messages[topic]) < count and time.monotonic() < deadline:
            time.sleep(0.02)
        return len(self.messages[topic]) >= count

    def close(self) -> None:
        self.own.close()


def answered(send: Callable[[], object], timeout: float = 30.0, attempt: float = 3.0):
    """The result of an idempotent service request, sent again while unanswered.

    Discovery can announce a service before its response writer has matched our reader; the
    RMW waits only briefly for that match, so under load the first response can be lost.
    Once one request was answered, the path is matched and later calls need no retry.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        future = send()
        until = min(deadline, time.monotonic() + attempt)
        while not future.done() and time.monotonic() < until:
            time.sleep(0.02)
        if future.done():
            return future.result()
        future.cancel()
    raise AssertionError(f"the service did not answer within {timeout} s")


def on_a_terminal(argv: Sequence[str], env: dict[str, str] | None = None,
                  timeout: float = 180.0) -> tuple[int, bytes]:
    """Exit code and output (stdout and stderr) of ``argv`` run on a terminal: a pty of 120
    columns, read as it comes (a full terminal buffer would block the child)."""
    import fcntl
    import os
    import struct
    import subprocess
    import termios

    leader, follower = os.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
    process = subprocess.Popen(list(argv), env=env, stdout=follower, stderr=follower,
                               stdin=subprocess.DEVNULL)
    os.close(follower)
    seen = b""
    try:
        while True:
            try:
                chunk = os.read(leader, 65536)
            except OSError:  # EIO: every writer has closed the terminal
                break
            if not chunk:
                break
            seen += chunk
        return process.wait(timeout=timeout), seen
    finally:
        os.close(leader)
        if process.poll() is None:
            process.kill()
            process.wait()
