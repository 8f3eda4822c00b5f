"""pronk topic echo with several --field options against a live `pronk topic pub`."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

from tests.cli.topic_cli import DEADLINE, one_error_line, run_cli

pytestmark = pytest.mark.ros
PRONK = str(Path(sys.executable).with_name("pronk"))
TOPIC = "/pronk/test_echo_apex"


def echo_once(capfd, *flags: str) -> str:
    code, out, err = run_cli(capfd, "echo", TOPIC, "--once", "--timeout", DEADLINE,
                             "--spin-time", DEADLINE, *flags)
    assert code == 0 and err == "", err
    return out


def test_echo_prints_exactly_the_fields_asked_for(ros_processes, capfd) -> None:
    pub = ros_processes.start("pub", [
        PRONK, "topic", "pub", TOPIC, "pronk_msgs/msg/ApexState",
        "{stride: 7, height: 0.42, speed: 1.5, header: {frame_id: world}}", "-r", "5", "-p",
        "0"])
    assert pub.wait_for_output("beginning loop", timeout=30), pub.output
    # One field: its value alone, as before.
    assert echo_once(capfd, "--field", "height") == "0.42\n---\n"
    # Several: a mapping of the paths asked for, in the order asked, nothing else.
    out = echo_once(capfd, "--field", "speed", "--field", "height", "--field",
                    "header.frame_id")
    assert out == "speed: 1.5\nheight: 0.42\nheader.frame_id: world\n---\n"
    assert list(yaml.safe_load(out.removesuffix("---\n"))) == ["speed", "height",
                                                               "header.frame_id"]
    # A nested message as one of them; a repeated path is printed once.
    out = echo_once(capfd, "--field", "stride", "--field", "header.stamp", "--field", "stride")
    assert out == "stride: 7\nheader.stamp:\n  sec: 0\n  nanosec: 0\n---\n"
    # CSV: one column per scalar of the fields, in the order asked.
    assert echo_once(capfd, "--csv", "--field", "height", "--field", "stride", "--field",
                     "header.frame_id", "--field", "height") == "0.42,7,world\n"
    code, out, err = run_cli(capfd, "echo", TOPIC, "--once", "--field", "height", "--field",
                             "hieght", "--spin-time", DEADLINE)
    assert code == 1 and out == ""
    assert one_error_line(err).startswith("pronk topic: error: field 'hieght': "
                                          "pronk_msgs/msg/ApexState has no field 'hieght'")


def test_echo_fields_of_a_missing_topic_fail_with_one_line(ros_domain, capfd) -> None:
    code, out, err = run_cli(capfd, "echo", "/pronk/missing", "--field", "height", "--field",
                             "speed", "--spin-time", "0.5")
    assert code == 1 and out == ""
    assert one_error_line(err) == ("pronk topic: error: topic '/pronk/missing' does not exist "
                                   "(not in the graph after 0.5 s)")


def test_echo_of_an_unknown_type_fails_with_one_line(ros_domain, capfd) -> None:
    code, out, err = run_cli(capfd, "echo", "/pronk/anything", "pronk_msgs/msg/Apex",
                             "--field", "height", "--once")
    assert code == 1 and out == ""
    assert one_error_line(err).startswith("pronk topic: error: unknown message type "
                                          "'pronk_msgs/msg/Apex'")
