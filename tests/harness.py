"""Multi-process ROS test harness: real nodes as separate OS processes over real DDS."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from pronk_ros.ros.environment import ros_environment
from pronk_ros.ros.processes import ESCALATION, ManagedProcess, StopReport

#: The stop ladder's rungs before SIGUSR1 (SIGINT, SIGINT, SIGTERM): a process still running
#: after them is stuck, and its native stacks are taken before the rest (`native_stacks`).
_POLITE = tuple(rung for rung in ESCALATION if rung[0] in (signal.SIGINT, signal.SIGTERM))
_LAST = ESCALATION[len(_POLITE):]


#: Every launch `start_launch` started; `end_leftover_launches` ends those a test left running.
_LAUNCHES: list[subprocess.Popen] = []


def start_launch(domain_id: int, *args: str, cwd: str | None = None) -> subprocess.Popen:
    """``pronk launch --no-colour --domain-id DOMAIN ARGS`` as a subprocess in the test's ROS
    domain, its stdout and stderr one text pipe (read it, or it blocks when full). Still
    running when the test ends (it failed half-way), it is stopped (tests/conftest.py)."""
    launcher = subprocess.Popen(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--no-colour", "--domain-id",
         str(domain_id), *args],
        env=ros_environment(domain_id=domain_id), stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, cwd=cwd)
    _LAUNCHES.append(launcher)
    return launcher


def end_leftover_launches() -> list[int]:
    """Stop every launch a test left running (Ctrl-C, then SIGKILL: its nodes get SIGTERM as
    their parent dies); their pids. A launch left on the session's domain fed the next tests
    its messages: one failed launch test at load 22 failed five more tests after it."""
    left = [launcher for launcher in _LAUNCHES if launcher.poll() is None]
    _LAUNCHES.clear()
    for launcher in left:
        launcher.send_signal(signal.SIGINT)
        try:
            launcher.communicate(timeout=30)  # read on: a full pipe would block its stop
        except subprocess.TimeoutExpired:
            launcher.kill()
            launcher.communicate()
    return [launcher.pid for launcher in left]


def launch_with_bag(bag: Path, domain_id: int, *args: str) -> str:
    """``pronk launch --no-colour --domain-id DOMAIN ARGS --bag BAG`` run to its end in the
    test's ROS domain; its stdout, after checking it exited 0."""
    result = subprocess.run(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--no-colour", "--domain-id",
         str(domain_id), *args, "--bag", str(bag)],
        env=ros_environment(domain_id=domain_id), capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


class ProcessHarness:
    """Starts processes in the test's ROS domain and checks how each one ended."""

    def __init__(self, domain_id: int) -> None:
        self.domain_id = domain_id
        self.processes: list[ManagedProcess] = []
        self._may_die: set[str] = set()

    def start_module(self, name: str, module: str, *args: str,
                     env: dict[str, str] | None = None,
                     defer_sigint: bool = False) -> ManagedProcess:
        """Run ``python -m module args...`` as process ``name`` (``defer_sigint``: as a launch
        starts a node, `ManagedProcess`)."""
        return self.start(name, [sys.executable, "-m", module, *args], env=env,
                          defer_sigint=defer_sigint)

    def start(self, name: str, argv: Sequence[str], env: dict[str, str] | None = None,
              defer_sigint: bool = False) -> ManagedProcess:
        child_env = ros_environment(domain_id=self.domain_id)
        child_env.update(env or {})
        process = ManagedProcess(name, argv, child_env, defer_sigint=defer_sigint)
        self.processes.append(process)
        return process

    def allow_abnormal_exit(self, name: str) -> None:
        """Don't fail the test for how ``name`` ends (a test killed it on purpose)."""
        self._may_die.add(name)

    def shutdown(self) -> list[str]:
        """Stop every process (newest first); describe each one that did not end cleanly.

        One that outlives SIGINT, SIGINT and SIGTERM is stuck: its native stacks (every
        thread's, with gdb) are taken before SIGUSR1 and SIGKILL, so the report says where.
        """
        problems = []
        for process in reversed(self.processes):
            stacks = ""
            process.stop(_POLITE)
            if process.running():
                stacks = native_stacks(process.pid)
            report = process.stop(_LAST)
            if process.name not in self._may_die:
                problems.extend(self.check(report, process.output, stacks))
        return problems

    @staticmethod
    def check(report: StopReport, output: str, stacks: str = "") -> list[str]:
        """Problems with how a process ended: it needed SIGKILL or exited non-zero."""
        if report.clean:
            return []
        tail = "\n".join(output.splitlines()[-60:])  # room for a SIGUSR1 stack dump
        native = f"\n--- its native stacks while stuck ---\n{stacks}" if stacks else ""
        return [f"{report.describe()}\n--- last output of {report.name} ---\n{tail}{native}"]


def native_stacks(pid: int, timeout: float = 30.0) -> str:
    """Every thread's native stack of process ``pid`` (gdb in batch mode), or why there is none.

    Python-level dumps (faulthandler on SIGUSR1) show only Python frames and need a handler in
    the process; a process stuck in C (DDS, the exit handlers) is seen only this way.
    """
    gdb = shutil.which("gdb")
    if gdb is None:
        return "(no gdb: no native stacks)"
    try:
        result = subprocess.run([gdb, "-batch", "-p", str(pid), "-ex", "thread apply all bt"],
                                capture_output=True, text=True, timeout=timeout,
                                stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return f"(gdb did not answer within {timeout:g} s)"
    frames = [line for line in result.stdout.splitlines()
              if line.startswith(("Thread ", "#"))]
    return "\n".join(frames) or f"(gdb found no stacks: {result.stderr.strip()[-300:]})"


class TopicCollector:
    """An in-process node that records every message of some topics, spun in a thread.

    ``qos`` None subscribes each topic with the profile it is published with (transient local
    for topics of no suite node). ``infos[topic][i]`` is the DDS message info of
    ``messages[topic][i]`` (``publication_sequence_number`` starts at 1 for each new writer).
    A test reads only what it waited for: `wait_until` a predicate over what it will read.
    """

    def __init__(self, topics: dict[str, type], qos=None) -> None:
        from pronk_ros.ros.spin import OwnNode
        from pronk_ros.ros.topics import ANSWER_QOS, TOPIC_QOS

        self.own = OwnNode("test_collector")
        self.node = self.own.node
        self.messages: dict[str, list] = {topic: [] for topic in topics}
        self.infos: dict[str, list[dict]] = {topic: [] for topic in topics}
        self.subscriptions = {
            topic: self.node.create_subscription(message_type, topic, self._keeper(topic),
                                                 qos or TOPIC_QOS.get(topic, ANSWER_QOS))
            for topic, message_type in topics.items()}
        self.own.spin_in_background()

    def _keeper(self, topic: str) -> Callable[[object, dict], None]:
        messages, infos = self.messages[topic], self.infos[topic]

        def keep(message: object, info: dict) -> None:
            infos.append(info)  # first: a reader of messages[topic][i] finds infos[topic][i]
            messages.append(message)
        return keep

    def wait_matched(self, topic: str, publishers: int, timeout: float) -> bool:
        """True once the subscription to ``topic`` is matched with ``publishers`` writers."""
        deadline = time.monotonic() + timeout
        while self.subscriptions[topic].get_publisher_count() < publishers:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def wait_for(self, topic: str, count: int, timeout: float) -> bool:
        """True once ``count`` messages of ``topic`` are in (to read only those)."""
        deadline = time.monotonic() + timeout
        while len(self.messages[topic]) < count and time.monotonic() < deadline:
            time.sleep(0.02)
        return len(self.messages[topic]) >= count

    def wait_until(self, holds: Callable[[], object], timeout: float, what: str,
                   context: Callable[[], str] = lambda: "") -> None:
        """Wait until ``holds()`` is true; else fail naming ``what`` with everything collected
        (and ``context()``, e.g. a process's output)."""
        deadline = time.monotonic() + timeout
        while not holds():
            if time.monotonic() > deadline:
                raise AssertionError(f"not within {timeout:g} s: {what}\n"
                                     f"collected: {self.describe()}\n{context()}")
            time.sleep(0.02)

    def wait_for_strides(self, strides: dict[str, Iterable[int]], timeout: float,
                         context: Callable[[], str] = lambda: "") -> None:
        """Wait until every topic has a message of each of its strides (field ``stride``)."""
        wanted = {topic: set(numbers) for topic, numbers in strides.items()}

        def missing() -> dict[str, list[int]]:
            return {topic: sorted(numbers - {m.stride for m in self.messages[topic]})
                    for topic, numbers in wanted.items()}
        self.wait_until(lambda: not any(missing().values()), timeout,
                        f"strides still missing {missing()}", context)

    def describe(self) -> str:
        """Per topic: how many messages, and the strides they carry (if they carry one)."""
        parts = []
        for topic, messages in self.messages.items():
            strides = [m.stride for m in list(messages) if hasattr(m, "stride")]
            parts.append(f"{topic}: {len(messages)}"
                         + (f" (strides {spans(strides)})" if strides else ""))
        return "; ".join(parts)

    def close(self) -> None:
        self.own.close()


def published(output: str, node: str) -> dict[str, int]:
    """{topic: messages} node ``node`` says it published as it stopped (its `published_line`),
    in its process's output or in a launch's (lines prefixed ``[node] ``); {} if none (it was
    killed, or has not stopped yet). What a collector must have once the node is gone."""
    from pronk_ros.ros.launch import published_counts

    return published_counts(output.replace(f"[{node}] ", ""), node)


def spans(numbers: Iterable[int]) -> str:
    """``0-4,6,9-10`` for 0 1 2 3 4 6 9 10 (sorted, duplicates kept once)."""
    out: list[list[int]] = []
    for n in sorted(set(numbers)):
        if out and out[-1][1] == n - 1:
            out[-1][1] = n
        else:
            out.append([n, n])
    return ",".join(f"{a}" if a == b else f"{a}-{b}" for a, b in out)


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
