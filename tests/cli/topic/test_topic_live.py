"""pronk topic echo|hz|pub against real node processes over DDS.

Every simulator here ends on its own (after its strides), so each test asserts a clean exit
without signalling it.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from pronk_msgs.msg import ApexState
from rclpy.qos import QoSProfile

from pronk_ros.core.scenario import load_scenario
from pronk_ros.messages.conversions import FRAME_ID
from pronk_ros.ros import topics
from pronk_ros.ros.environment import ros_environment
from tests.cli.topic.topic_cli import DEADLINE, ONE_STRIDE, SIM, one_error_line, run_cli

pytestmark = pytest.mark.ros


def test_echo_once_prints_a_real_apex_from_the_sim(ros_processes, capfd) -> None:
    sim = ros_processes.start_module("sim", SIM, *ONE_STRIDE, "-p", "body_state_rate:=0.0")
    code, out, err = run_cli(capfd, "echo", topics.APEX, "--once", "--timeout", DEADLINE,
                             "--spin-time", DEADLINE)
    assert code == 0, err
    assert out.endswith("\n---\n") and out.count("---") == 1
    apex = yaml.safe_load(out.removesuffix("---\n"))
    initial = load_scenario("stiffness_low_20").initial
    assert apex["stride"] == 0
    assert apex["height"] == initial.height and apex["speed"] == initial.speed
    assert apex["header"]["frame_id"] == FRAME_ID
    assert set(apex) == set(ApexState.get_fields_and_field_types())
    assert sim.wait(60) == 0, sim.output


def test_hz_reads_the_body_state_rate_within_2_percent(ros_processes, collector_factory,
                                                      capfd) -> None:
    rate = 200.0
    apexes = collector_factory({topics.APEX: ApexState})
    ros_processes.start_module("controller", "pronk_ros.ros.controller_node", "--ros-args",
                               "-p", "wait_for_estimate:=false")
    sim = ros_processes.start_module(
        "sim", SIM, "--ros-args", "-p", "plant:=slip", "-p", "strides:=60", "-p",
        "subscribers:=1", "-p", "mode:=realtime", "-p", "rate_factor:=1.0", "-p",
        f"body_state_rate:={rate}")  # 60 strides: about 14 s of wall time
    # The rate is the window's messages over the span of their arrivals: a first arrival held
    # back by load shortens the span (a CI rehearsal at load 16 read 204.3 Hz over 4 s, 738
    # messages). Over 10 s, 2 % is 0.2 s of such jitter. The 10 s start once the sim runs (its
    # start-up can take seconds under load; it streams only while it has readers).
    assert apexes.wait_for(topics.APEX, 1, timeout=120), sim.output
    code, out, err = run_cli(capfd, "hz", topics.BODY_STATE, "--duration", "10",
                             "--spin-time", DEADLINE)
    assert code == 0, err
    final = out.strip().splitlines()[-2:]
    measured = float(re.fullmatch(r"average rate: (\S+)", final[0]).group(1))
    window = int(re.search(r"window: (\d+)$", final[1]).group(1))
    assert sim.wait(60) == 0, sim.output
    # The sim's summary counts clock slips (sim_overrun): each makes the true rate lower.
    summary = [line for line in sim.output.splitlines() if line.startswith("pronk_sim:")]
    print(f"configured {rate} Hz, measured {measured} Hz over {window} messages; {summary}")
    assert window >= 100, out
    assert measured == pytest.approx(rate, rel=0.02), (out, summary)


#: pub's default QoS is ros2's (reliable, volatile): a transient-local reader would not match.
VOLATILE = QoSProfile(depth=10)


def test_pub_once_delivers_an_apex_with_the_given_fields(collector_factory, capfd) -> None:
    collector = collector_factory({"/pronk/test_apex": ApexState}, VOLATILE)
    values = ("{stride: 7, height: 0.42, speed: 1.5, pitch: -0.1, "
              "header: {frame_id: world, stamp: {sec: 3, nanosec: 5}}}")
    code, out, err = run_cli(capfd, "pub", "/pronk/test_apex", "pronk_msgs/msg/ApexState",
                             values, "--once", "--max-wait-time-secs", DEADLINE)
    assert code == 0, err
    assert out.startswith("publisher: beginning loop\npublishing #1: pronk_msgs.msg.ApexState(")
    assert collector.wait_for("/pronk/test_apex", 1, timeout=10)
    [message] = collector.messages["/pronk/test_apex"]
    assert (message.stride, message.height, message.speed, message.pitch) == (7, 0.42, 1.5,
                                                                              -0.1)
    assert message.header.frame_id == "world"
    assert (message.header.stamp.sec, message.header.stamp.nanosec) == (3, 5)
    assert message.position == 0.0


def test_pub_times_publishes_n_stamped_messages(collector_factory, capfd) -> None:
    collector = collector_factory({"/pronk/test_apex": ApexState}, VOLATILE)
    code, out, err = run_cli(capfd, "pub", "/pronk/test_apex", "pronk_msgs/msg/ApexState",
                             "{stride: 2, header: auto}", "-t", "3", "-r", "20", "-p", "0",
                             "--max-wait-time-secs", DEADLINE)
    assert code == 0, err
    assert out == "publisher: beginning loop\n"
    assert collector.wait_for("/pronk/test_apex", 3, timeout=10)
    received = collector.messages["/pronk/test_apex"]
    assert len(received) == 3 and all(m.stride == 2 for m in received)
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in received]
    assert stamps[0] > 0 and stamps == sorted(set(stamps))


def test_pub_times_out_without_a_subscriber(ros_domain, capfd) -> None:
    code, out, err = run_cli(capfd, "pub", "/pronk/nobody", "pronk_msgs/msg/ApexState", "{}",
                             "--once", "--max-wait-time-secs", "0.5")
    assert code == 1 and out == ""
    assert one_error_line(err) == ("pronk topic: error: 0 of 1 matching subscription(s) on "
                                   "/pronk/nobody after 0.5 s")


def test_console_script_errors_are_one_line_without_traceback(ros_domain) -> None:
    pronk = Path(sys.executable).with_name("pronk")
    for argv in (["echo", "/pronk/missing", "--spin-time", "0.5"],
                 ["pub", "/pronk/x", "nosuch_pkg/msg/Thing", "{}"]):
        done = subprocess.run([str(pronk), "topic", *argv], capture_output=True, text=True,
                              env=ros_environment(domain_id=ros_domain), timeout=60)
        assert done.returncode == 1 and done.stdout == ""
        one_error_line(done.stderr)


def test_streams_end_cleanly_on_ctrl_c(ros_processes) -> None:
    pronk = str(Path(sys.executable).with_name("pronk"))
    pub = ros_processes.start("pub", [pronk, "topic", "pub", "/pronk/test_string",
                                      "std_msgs/msg/String", "{data: 'a, b'}", "-r", "20"])
    echo = ros_processes.start("echo", [pronk, "topic", "echo", "/pronk/test_string", "--csv",
                                        "--spin-time", DEADLINE])
    hz = ros_processes.start("hz", [pronk, "topic", "hz", "/pronk/test_string",
                                    "--spin-time", DEADLINE])
    assert echo.wait_for_output('"a, b"', timeout=30), echo.output
    assert hz.wait_for_output("average rate:", timeout=30), hz.output
    for process in (hz, echo, pub):
        report = process.stop()
        assert report.clean and report.signals == ("SIGINT",), (report.describe(),
                                                                process.output)
    assert hz.output.splitlines()[-2].startswith("average rate: ")  # the final report
    assert "publishing #1: std_msgs.msg.String(data='a, b')" in pub.output
