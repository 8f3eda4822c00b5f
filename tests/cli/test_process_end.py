"""A graph verb's own process ends at once once its node has left the graph (process_end): its
output and exit code whole, its participant gone from the graph, no exit handler run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from pronk_ros.ros.spin import OwnNode

pytestmark = pytest.mark.ros
#: `pronk ARGV` as the console script runs it (main() without argv), with an exit handler that
#: says whether the exit ran it.
PRONK = ("import atexit, sys; atexit.register(print, 'exit handlers ran'); "
         "from pronk_ros.cli import main; sys.argv[1:] = {argv!r}; sys.exit(main())")


def pronk(*argv: str, **popen: object) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", PRONK.format(argv=list(argv))],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **popen)  # type: ignore[call-overload]


def test_a_listing_prints_everything_and_skips_the_exit_handlers() -> None:
    out, err = pronk("topic", "list", "--include-hidden-topics", "--spin-time", "0.1",
                     "-c").communicate(timeout=120)
    assert out.splitlines()[0].isdigit() and int(out) >= 1, (out, err)  # its /parameter_events
    assert "exit handlers ran" not in out and err == ""


def test_an_error_keeps_its_exit_code_and_line() -> None:
    verb = pronk("topic", "type", "/pronk/nothing_here", "--spin-time", "0.1")
    out, err = verb.communicate(timeout=120)
    assert verb.returncode == 1 and out == ""
    assert err == ("pronk topic: error: topic '/pronk/nothing_here' does not exist (not in the "
                   "graph after 0.1 s)\n")


def test_a_closed_stdout_ends_quietly_with_0() -> None:
    """Output buffered as in a shell (no PYTHONUNBUFFERED): the listing is written at the end.
    Before: Python's own flush at exit failed, 'Exception ignored ... BrokenPipeError', 120."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    verb = pronk("topic", "list", "--include-hidden-topics", "--spin-time", "0.1", env=env)
    assert verb.stdout is not None
    verb.stdout.close()  # the reader has left before anything is written
    assert verb.wait(timeout=120) == 0
    assert verb.stderr is not None and verb.stderr.read() == ""


def test_the_node_has_left_the_graph_when_the_process_ends() -> None:
    """Seen gone within 10 s: a participant that vanished without saying so stays in the
    graph until its lease ends (Fast DDS: 20 s)."""
    with OwnNode("process_end_watch") as watch:
        verb = pronk("topic", "echo", "/pronk/nothing_here", "pronk_msgs/msg/ApexState")
        name, topic = f"_pronk_topic_echo_{verb.pid}", "/pronk/nothing_here"
        try:
            assert watch.spin_until(lambda: name in watch.node.get_node_names()
                                    and watch.node.count_subscribers(topic) == 1, 60)
        finally:
            verb.send_signal(signal.SIGINT)
            out, err = verb.communicate(timeout=60)
        # Ctrl-C while echo waits ends it with 0, in the instant before its wait with 130
        assert verb.returncode in (0, 130) and "exit handlers ran" not in out and err == ""
        assert watch.spin_until(lambda: name not in watch.node.get_node_names(), 10)
