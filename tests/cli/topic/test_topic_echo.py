"""pronk topic echo --field (several; index and slice paths) against a live `pronk topic pub`."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

from tests.cli.topic.topic_cli import DEADLINE, one_error_line, run_cli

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


# -- index paths: elements and slices of arrays and sequences ---------------------------------
BODY_TOPIC = "/pronk/test_echo_body"
BODY = ("{stride: 4, leg_length: [0.5, 0.25, 0.125], hip_torque: [1.0, -2.0, 3.5], "
        "leg_in_contact: [true, false, true], header: {frame_id: world}}")


def echo_topic_once(capfd, topic: str, *flags: str) -> str:
    code, out, err = run_cli(capfd, "echo", topic, "--once", "--timeout", DEADLINE,
                             "--spin-time", DEADLINE, *flags)
    assert code == 0 and err == "", err
    return out


def test_echo_indexes_and_slices_the_per_leg_arrays_of_a_body_state(ros_processes,
                                                                    capfd) -> None:
    pub = ros_processes.start("pub", [PRONK, "topic", "pub", BODY_TOPIC,
                                      "pronk_msgs/msg/BodyState", BODY, "-r", "5", "-p", "0"])
    assert pub.wait_for_output("beginning loop", timeout=30), pub.output

    def echo(*flags: str) -> str:
        return echo_topic_once(capfd, BODY_TOPIC, *flags)

    assert echo("--field", "leg_length[0]") == "0.5\n---\n"
    assert echo("--field", "leg_length[-1]", "--field", "hip_torque[1]", "--field",
                "leg_in_contact[-2]") == ("leg_length[-1]: 0.125\nhip_torque[1]: -2.0\n"
                                          "leg_in_contact[-2]: false\n---\n")
    assert echo("--field", "leg_length[0:2]", "--field", "hip_torque[::-1]") == (
        "leg_length[0:2]:\n- 0.5\n- 0.25\nhip_torque[::-1]:\n- 3.5\n- -2.0\n- 1.0\n---\n")
    # CSV: a slice is as many columns as it has elements.
    assert echo("--csv", "--field", "stride", "--field", "leg_length[1:]", "--field",
                "leg_in_contact[0]", "--field", "hip_torque[-1]") == "4,0.25,0.125,True,3.5\n"
    # --no-arr: a slice is still an array, an element is not.
    assert echo("--no-arr", "--field", "leg_length[0:2]", "--field", "leg_length[1]",
                "--field", "hip_torque") == (
        "leg_length[0:2]: '<sequence type: double, length: 2>'\nleg_length[1]: 0.25\n"
        "hip_torque: '<sequence type: double, length: 3>'\n---\n")
    assert echo("--no-arr", "--csv", "--field", "leg_length[-1]", "--field",
                "leg_in_contact[0:3]") == '0.125,"<sequence type: boolean, length: 3>"\n'
    # Paths the type rules out: one line, exit 1, nothing printed.
    for path, says in [
            ("z[0]", "'z' is double, not an array or sequence, so it cannot be indexed"),
            ("leg_length[0].x", "'leg_length[0]' is double, which has no fields"),
            ("leg_length[0:2][0]", "a slice ends the path ('leg_length[0:2]' selects several "
                                   "values)"),
            ("leg_length[", "expected .name, [index] or [start:stop] at character 11 ('[')")]:
        code, out, err = run_cli(capfd, "echo", BODY_TOPIC, "--once", "--field", "stride",
                                 "--field", path, "--spin-time", DEADLINE)
        assert code == 1 and out == ""
        assert one_error_line(err) == f"pronk topic: error: field {path!r}: {says}"


def test_echo_indexes_fixed_arrays_and_sequences_of_messages(ros_processes, capfd) -> None:
    covariance = ", ".join(str(0.25 * i) for i in range(36))
    pose = ros_processes.start("pose", [
        PRONK, "topic", "pub", "/pronk/test_echo_pose",
        "geometry_msgs/msg/PoseWithCovarianceStamped",
        f"{{pose: {{covariance: [{covariance}]}}}}", "-r", "5", "-p", "0"])
    legs = ros_processes.start("legs", [
        PRONK, "topic", "pub", "/pronk/test_echo_legs", "std_msgs/msg/Float64MultiArray",
        "{layout: {dim: [{label: legs, size: 3, stride: 6}, {label: axes, size: 2, stride: 2}]},"
        " data: [0.5, 1.5, 2.5, 3.5, 4.5, 5.5]}", "-r", "5", "-p", "0"])
    for pub in (pose, legs):
        assert pub.wait_for_output("beginning loop", timeout=30), pub.output
    # double[36], a numpy array in rclpy.
    assert echo_topic_once(capfd, "/pronk/test_echo_pose", "--field", "pose.covariance[35]",
                           "--field", "pose.covariance[-36]", "--field",
                           "pose.covariance[1:3]") == (
        "pose.covariance[35]: 8.75\npose.covariance[-36]: 0.0\npose.covariance[1:3]:\n"
        "- 0.25\n- 0.5\n---\n")
    assert echo_topic_once(capfd, "/pronk/test_echo_pose", "--no-arr", "--csv", "--field",
                           "pose.covariance[7]", "--field", "pose.covariance[0:4]", "--field",
                           "pose.covariance") == (
        '1.75,"<sequence type: double, length: 4>",<array type: double[36]>\n')
    code, out, err = run_cli(capfd, "echo", "/pronk/test_echo_pose", "--once", "--field",
                             "pose.covariance[36]", "--spin-time", DEADLINE)
    assert code == 1 and out == ""
    assert one_error_line(err) == (
        "pronk topic: error: field 'pose.covariance[36]': index 36 is out of range: "
        "'pose.covariance' is double[36] (indices -36 to 35)")
    # A field of one element of a sequence of messages; an array.array of doubles.
    assert echo_topic_once(capfd, "/pronk/test_echo_legs", "--field", "layout.dim[1].label",
                           "--field", "layout.dim[-1].size", "--field", "data[-1]",
                           "--field", "data[1:3]") == (
        "layout.dim[1].label: axes\nlayout.dim[-1].size: 2\ndata[-1]: 5.5\ndata[1:3]:\n"
        "- 1.5\n- 2.5\n---\n")
    assert echo_topic_once(capfd, "/pronk/test_echo_legs", "--field", "layout.dim[0]") == (
        "label: legs\nsize: 3\nstride: 6\n---\n")
    assert echo_topic_once(capfd, "/pronk/test_echo_legs", "--csv", "--field",
                           "layout.dim[0]", "--field", "data[0]") == "legs,3,6,0.5\n"


def test_echo_reports_each_message_too_short_for_an_index(ros_processes) -> None:
    """A message whose sequence is too short is not printed; stderr says so once for it."""
    body = ["pronk_msgs/msg/BodyState", "--timeout", "15"]
    csv_echo = ros_processes.start("csv_echo", [
        PRONK, "topic", "echo", BODY_TOPIC, *body, "--csv", "--field", "stride", "--field",
        "leg_length[2]", "--field", "hip_torque[-1]"])
    yaml_echo = ros_processes.start("yaml_echo", [
        PRONK, "topic", "echo", BODY_TOPIC, *body, "--field", "stride", "--field",
        "hip_torque[3]"])
    ros_processes.allow_abnormal_exit("yaml_echo")  # it exits 1: nothing printed

    def publish(name: str, values: str, times: int) -> None:  # to both echoes, acked
        pub = ros_processes.start(name, [
            PRONK, "topic", "pub", BODY_TOPIC, "pronk_msgs/msg/BodyState", values, "-t",
            str(times), "-r", "20", "-w", "2", "--max-wait-time-secs", "60", "-p", "0"])
        assert pub.wait(120) == 0, pub.output

    publish("one_leg", "{stride: 2, leg_length: [0.5]}", 2)  # a SLIP body: too short
    publish("three_legs", BODY.replace("stride: 4", "stride: 3"), 1)
    assert csv_echo.wait(60) == 0 and yaml_echo.wait(60) == 1
    short = ("pronk topic echo: warning: message not printed: field 'leg_length[2]': index 2 "
             "is out of range: 'leg_length' has 1 value; field 'hip_torque[-1]': index -1 is "
             "out of range: 'hip_torque' has 0 values")
    assert csv_echo.output.splitlines() == [short, short, "3,0.125,3.5"]
    warning = ("pronk topic echo: warning: message not printed: field 'hip_torque[3]': index 3 "
               "is out of range: 'hip_torque' has {} values")
    assert yaml_echo.output.splitlines() == [
        warning.format(0), warning.format(0), warning.format(3),
        f"pronk topic: error: no message on {BODY_TOPIC} had every field asked for "
        "(3 not printed)"]


def test_echo_checks_paths_before_subscribing(ros_domain, capfd) -> None:
    # With a type, echo would subscribe at once and wait for --timeout: it fails first.
    code, out, err = run_cli(capfd, "echo", "/pronk/nobody", "pronk_msgs/msg/BodyState",
                             "--field", "leg_length[1]", "--field", "phase[0]", "--timeout",
                             DEADLINE)
    assert code == 1 and out == ""
    assert one_error_line(err) == ("pronk topic: error: field 'phase[0]': 'phase' is uint8, "
                                   "not an array or sequence, so it cannot be indexed")
    # A malformed path fails before echo waits for the topic to appear.
    code, out, err = run_cli(capfd, "echo", "/pronk/nobody", "--field", "leg_length[-1:]x",
                             "--spin-time", DEADLINE)
    assert code == 1 and out == ""
    assert one_error_line(err) == ("pronk topic: error: field 'leg_length[-1:]x': expected "
                                   ".name, [index] or [start:stop] at character 16 ('x')")


def test_echo_takes_ros2s_filter_truncation_message_info_and_qos_preset(ros_processes,
                                                                         capfd) -> None:
    """Before: --filter, --truncate-length, --include-message-info and --qos-profile were
    refused. The publisher is `pronk topic pub` with its defaults: reliable, volatile."""
    pub = ros_processes.start("pub", [
        PRONK, "topic", "pub", "/pronk/test_echo_string", "std_msgs/msg/String",
        "{data: abcdefghij}", "-r", "20", "-p", "0"])
    assert pub.wait_for_output("beginning loop", timeout=30), pub.output

    def once(*flags: str) -> str:
        code, out, err = run_cli(capfd, "echo", "/pronk/test_echo_string", "--once",
                                 "--timeout", DEADLINE, "--spin-time", DEADLINE, *flags)
        assert code == 0 and err == "", err
        return out

    assert once("-l", "4") == "data: abcd...\n---\n"
    assert once("--truncate-length", "4", "--full-length") == "data: abcdefghij\n---\n"
    assert once("--filter", "m.data.startswith('abc')") == "data: abcdefghij\n---\n"
    code, out, err = run_cli(capfd, "echo", "/pronk/test_echo_string", "--filter",
                             "m.data == 'never'", "--timeout", "1", "--spin-time", DEADLINE)
    assert code == 1 and out == "" and "no message" in one_error_line(err)
    info = once("-i").split("\n")
    assert info[:3] == ["data: abcdefghij", "---", "Got new message, message info:"]
    assert info[3].startswith("  source_timestamp: ") and info[5].startswith(
        "  publication_sequence_number: ")
    # A best-effort preset reads a reliable publisher; a transient-local one matches none.
    assert once("--qos-profile", "sensor_data") == "data: abcdefghij\n---\n"
    code, out, err = run_cli(capfd, "echo", "/pronk/test_echo_string", "--once",
                             "--qos-profile", "system_default", "--qos-durability",
                             "transient_local", "--timeout", "2", "--spin-time", DEADLINE)
    assert code == 1 and out == ""
    code, out, err = run_cli(capfd, "echo", "/x", "--filter", "m.(")
    assert code == 2 and "--filter 'm.(': invalid syntax" in err
