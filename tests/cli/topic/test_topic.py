"""pronk topic without a ROS graph: output formats, rate statistics, usage and input errors."""

from __future__ import annotations

import pytest
import yaml
from builtin_interfaces.msg import Time
from pronk_msgs.msg import BodyState

from pronk_ros.cli import build_parser, main
from pronk_ros.cli.topic.echo import renderer
from pronk_ros.cli.topic.graph import is_hidden
from pronk_ros.cli.topic.hz import rate_statistics
from pronk_ros.cli.topic.stream import Arrivals


def body_state() -> BodyState:
    message = BodyState(stride=4, z=0.375, phase=BodyState.FLIGHT, leg_length=[0.5, 0.25],
                        hip_torque=[0.0, 1.5], leg_in_contact=[False, True])
    message.header.stamp = Time(sec=12, nanosec=5)
    message.header.frame_id = "world"
    return message


def render(*flags: str) -> str:
    args = build_parser().parse_args(["topic", "echo", "/pronk/body_state", *flags])
    return renderer(BodyState, args)(body_state())


def test_echo_prints_a_yaml_document_ending_in_a_separator() -> None:
    text = render()
    assert text.startswith("header:\n  stamp:\n    sec: 12\n    nanosec: 5\n  frame_id: world\n"
                           "stride: 4\n")
    assert text.endswith("leg_in_contact:\n- false\n- true\n---")
    assert yaml.safe_load(text.removesuffix("---"))["leg_length"] == [0.5, 0.25]


def test_echo_fields_print_the_value_or_a_mapping_of_paths() -> None:
    assert render("--field", "z") == "0.375\n---"
    assert render("--field", "header.stamp") == "sec: 12\nnanosec: 5\n---"
    assert render("--field", "header.stamp.sec", "--field", "leg_length") == (
        "header.stamp.sec: 12\nleg_length:\n- 0.5\n- 0.25\n---")


def test_echo_csv_prints_one_line_per_message() -> None:
    assert render("--csv") == ("12,5,world,4,0.0,0.375,0.0,0.0,0.0,0.0,0,"
                               "0.5,0.25,0.0,1.5,False,True")
    assert render("--csv", "--field", "z", "--field", "leg_length") == "0.375,0.5,0.25"
    assert render("--csv", "--no-arr", "--field", "hip_torque") == \
        '"<sequence type: double, length: 2>"'


def test_echo_no_arr_and_no_str() -> None:
    data = yaml.safe_load(render("--no-arr", "--no-str").removesuffix("---"))
    assert data["leg_length"] == "<sequence type: double, length: 2>"
    assert data["header"]["frame_id"] == "<string length: 5>"
    assert data["z"] == 0.375


def test_echo_rejects_an_unknown_field_before_subscribing() -> None:
    from pronk_ros.messages.introspection import FieldPathError

    with pytest.raises(FieldPathError, match="has no field 'hieght'"):
        render("--field", "hieght")


def test_rate_statistics_of_a_regular_stream() -> None:
    stamps = [1_000_000_000 + 5_000_000 * k for k in range(201)]  # 200 Hz for 1 s
    stats = rate_statistics(stamps)
    assert stats is not None
    assert stats.rate == pytest.approx(200.0, rel=1e-12)
    assert stats.min_interval == pytest.approx(0.005) and stats.max_interval == \
        pytest.approx(0.005)
    assert stats.std_interval == pytest.approx(0.0, abs=1e-12) and stats.window == 201
    assert stats.describe() == ("average rate: 200.000\n\tmin: 0.005s max: 0.005s "
                                "std dev: 0.00000s window: 201")


def test_rate_statistics_of_a_bursty_stream_keep_the_mean_rate() -> None:
    # Published in pairs every 10 ms (a timer tick slower than the stream), out of order.
    stamps = [10_000_000 * (k // 2) + (k % 2) * 1000 for k in range(400)]
    stats = rate_statistics(list(reversed(stamps)))
    assert stats is not None
    assert stats.rate == pytest.approx(399 / (199 * 0.01 + 1e-6), rel=1e-12)
    assert stats.min_interval == pytest.approx(1e-6) and stats.max_interval == \
        pytest.approx(0.01 - 1e-6)
    assert stats.std_interval == pytest.approx(0.005, rel=0.01)


def test_arrivals_leave_out_the_backlog_delivered_at_the_match() -> None:
    """A 50 Hz stream whose subscription matched at 85 ms: four samples arrive in one burst."""
    ms = 1_000_000
    backlog = [(85 * ms + k * 1000, source * ms) for k, source in enumerate((14, 34, 54, 74))]
    stream = [((94 + 20 * k) * ms + 200_000, (94 + 20 * k) * ms) for k in range(50)]
    arrivals = Arrivals(window=1000)
    for received, source in backlog + stream:
        arrivals.add(received, source, 52)
    assert list(arrivals.stamps) == [received for received, _ in stream]
    assert rate_statistics(arrivals.stamps).rate == pytest.approx(50.0, rel=1e-12)
    assert rate_statistics([r for r, _ in backlog + stream]).rate > 52.0  # what it would read
    unknown_source = Arrivals(window=2)
    for received in (5, 6, 7):
        unknown_source.add(received, 0, 52)
    assert list(unknown_source.stamps) == [6, 7]  # kept, and only the last `window`


@pytest.mark.parametrize("stamps", [[], [123]])
def test_rate_statistics_need_two_arrivals(stamps: list[int]) -> None:
    assert rate_statistics(stamps) is None


@pytest.mark.parametrize(("topic", "hidden"), [("/pronk/apex", False), ("/_private", True),
                                               ("/a/_b/c", True), ("/rosout", False)])
def test_hidden_topics(topic: str, hidden: bool) -> None:
    assert is_hidden(topic) is hidden


@pytest.mark.parametrize("argv", [
    ["topic"],
    ["topic", "pub", "/x"],
    ["topic", "echo"],
    ["topic", "hz", "/x", "--window", "0"],
    ["topic", "echo", "/x", "--qos-reliability", "sometimes"],
    ["topic", "pub", "/x", "pronk_msgs/msg/ApexState", "-r", "-1"],
])
def test_usage_errors_exit_2(argv: list[str], capsys) -> None:
    with pytest.raises(SystemExit) as caught:
        main(argv)
    assert caught.value.code == 2
    assert "usage: pronk topic" in capsys.readouterr().err


@pytest.mark.parametrize("verb", [["topic", "list"], ["node", "list"], ["service", "list"]])
def test_no_daemon_is_taken_as_ros2_takes_it(verb: list[str], capfd) -> None:
    """ros2's --no-daemon asks for what pronk always does: watch the graph itself."""
    assert main([*verb, "--no-daemon", "--spin-time", "0.01"]) == 0
    assert "error" not in capfd.readouterr().err


@pytest.mark.parametrize(("argv", "says"), [
    (["nosuch_pkg/msg/Thing", "{}"], "no message package 'nosuch_pkg'"),
    (["pronk_msgs/msg/Apex", "{}"], "has no message 'Apex'"),
    (["pronk_msgs/msg/ApexState", "{stride: [1"], "invalid YAML"),
    (["pronk_msgs/msg/ApexState", "[1, 2]"], "must be a YAML mapping"),
    (["pronk_msgs/msg/ApexState", "{hieght: 0.4}"], "has no field 'hieght'"),
    (["pronk_msgs/msg/ApexState", "{stride: -1}"], "field 'stride': expected an integer"),
])
def test_pub_input_errors_are_one_line_and_exit_1(argv: list[str], says: str, capfd) -> None:
    assert main(["topic", "pub", "/pronk/test", *argv, "--once"]) == 1
    out, err = capfd.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pronk topic: error: ") and says in lines[0]


def test_topic_delay_is_refused_with_the_reason(capsys) -> None:
    assert main(["topic", "delay", "/pronk/body_state", "-w", "10"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pronk topic delay: error: not supported: the suite's header stamps "
                          "are simulated time") and err.count("\n") == 1
