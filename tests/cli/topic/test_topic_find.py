"""pronk topic find against `pronk topic pub` processes, and its one-line errors."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from tests.cli.topic.topic_cli import one_error_line, run_cli

pytestmark = pytest.mark.ros
PRONK = str(Path(sys.executable).with_name("pronk"))
#: find cannot poll for what it does not know: it watches the graph this long [s].
WATCH = "5"


def test_find_lists_the_topics_of_a_type_and_nothing_for_an_unused_one(ros_processes,
                                                                      capfd) -> None:
    for topic, type_name in [("/pronk/test_find_a", "std_msgs/msg/String"),
                             ("/pronk/test_find_b", "std_msgs/msg/String"),
                             ("/pronk/_test_find_hidden", "std_msgs/msg/String"),
                             ("/pronk/test_find_int", "std_msgs/msg/Int32")]:
        pub = ros_processes.start(topic, [PRONK, "topic", "pub", topic, type_name, "{}",
                                          "-r", "2", "-p", "0"])
        assert pub.wait_for_output("beginning loop", timeout=30), pub.output
    both = "/pronk/test_find_a\n/pronk/test_find_b\n"
    for spelling in ("std_msgs/msg/String", "std_msgs/String"):
        assert run_cli(capfd, "find", spelling, "--spin-time", WATCH) == (0, both, "")
    assert run_cli(capfd, "find", "std_msgs/msg/String", "--include-hidden-topics",
                   "--spin-time", WATCH) == (0, "/pronk/_test_find_hidden\n" + both, "")
    assert run_cli(capfd, "find", "std_msgs/Int32", "-c", "--spin-time", WATCH) == (
        0, "1\n", "")
    # Installed, but no topic has it.
    assert run_cli(capfd, "find", "std_msgs/msg/Float64", "--spin-time", "1") == (0, "", "")
    assert run_cli(capfd, "find", "std_msgs/Float64", "-c", "--spin-time", "1") == (
        0, "0\n", "")


@pytest.mark.parametrize(("name", "says"), [
    ("pronk_msgs/srv/ApexState", "invalid message type 'pronk_msgs/srv/ApexState': "
                                 "expected pkg/msg/Type"),
    ("ApexState", "invalid message type 'ApexState': expected pkg/msg/Type"),
    ("nosuch_pkg/Thing", "unknown message type 'nosuch_pkg/Thing': no message package "
                         "'nosuch_pkg' is installed"),
    ("pronk_msgs/msg/ApexStat", "unknown message type 'pronk_msgs/msg/ApexStat': package "
                                "'pronk_msgs' has no message 'ApexStat' (did you mean "
                                "pronk_msgs/msg/ApexState?)"),
])
def test_find_of_an_unknown_type_fails_with_one_line(name: str, says: str, ros_domain,
                                                     capfd) -> None:
    code, out, err = run_cli(capfd, "find", name, "--spin-time", "0.5")
    assert code == 1 and out == ""
    assert one_error_line(err) == f"pronk topic: error: {says}"
