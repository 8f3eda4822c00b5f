"""`pronk bag record` over real DDS: topic selection, QoS adapted to the publishers, late and
latched topics, type hashes, sim time, splitting, and a finalised bag after SIGINT or SIGTERM.

The recorder runs as `python -m pronk_ros.cli bag record ...` in a subprocess; the publishers
live in the test process. Bags are read back with rosbags' AnyReader (type-hash check) and
rosbags' MCAP storage on each bare file.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

import pytest
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header, String

from pronk_ros.bag.metadata import parse_metadata_yaml
from pronk_ros.bag.reader import read_bag_summary
from pronk_ros.bag.schema import type_hash
from pronk_ros.cli import main as pronk
from pronk_ros.cli.bag.record import add_arguments, ros_arguments, yaml_string
from pronk_ros.ros.processes import ManagedProcess
from tests.bag.bag_samples import read_anyreader, read_rosbags_file

RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
BEST_EFFORT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)


def start_recorder(ros_processes, *args: str) -> ManagedProcess:
    recorder = ros_processes.start("record", [sys.executable, "-m", "pronk_ros.cli", "bag",
                                              "record", *args])
    assert recorder.wait_for_output("recording to", timeout=60), recorder.output
    return recorder


def wait_until(condition, timeout: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def publish(publisher, messages, period: float = 0.002) -> None:
    for message in messages:
        publisher.publish(message)
        time.sleep(period)


def stop(recorder: ManagedProcess, sig: signal.Signals) -> str:
    """Stop the recorder with one signal; it must finalise the bag and exit 0."""
    recorder.send(sig)
    assert recorder.wait(30) == 0, recorder.output
    return recorder.output


@pytest.mark.ros
def test_selection_qos_adaptation_and_latched_late_topics(tmp_path: Path, ros_processes,
                                                          collector_factory) -> None:
    bag = tmp_path / "selected"
    node = collector_factory({}).node
    latched = node.create_publisher(String, "/sel/latched", LATCHED)
    mixed = [node.create_publisher(String, "/sel/mixed", RELIABLE),
             node.create_publisher(String, "/sel/mixed", BEST_EFFORT)]
    ignored = node.create_publisher(String, "/sel/ignored", RELIABLE)
    hidden = node.create_publisher(String, "/sel/_hidden", RELIABLE)
    unrelated = node.create_publisher(String, "/unrelated", RELIABLE)
    latched.publish(String(data="before the recorder"))
    recorder = start_recorder(ros_processes, "/explicit", "--regex", "^/sel/", "--exclude",
                              "ignored", "-o", str(bag))
    assert recorder.wait_for_output("recording /sel/mixed", timeout=30), recorder.output
    assert recorder.wait_for_output("recording /sel/latched", timeout=30), recorder.output
    assert wait_until(lambda: all(p.get_subscription_count() == 1 for p in mixed))
    late = node.create_publisher(String, "/explicit", RELIABLE)
    assert wait_until(lambda: late.get_subscription_count() == 1), recorder.output
    count = 20
    for publisher in (*mixed, latched, late, ignored, hidden, unrelated):
        publish(publisher, [String(data=f"{publisher.topic_name} {i}") for i in range(count)])
    for publisher in (mixed[0], latched, late):
        assert publisher.wait_for_all_acked(Duration(seconds=10))
    time.sleep(0.5)  # the best-effort samples have no ack to wait for
    output = stop(recorder, signal.SIGINT)

    assert "recording /sel/mixed (std_msgs/msg/String; best_effort, volatile, 2 publishers)" \
        in output
    assert "recording /sel/latched (std_msgs/msg/String; reliable, transient_local" in output
    received: dict[str, list[str]] = {}
    for decoded in read_anyreader(bag):
        received.setdefault(decoded.topic, []).append(decoded.message.data)
    assert set(received) == {"/sel/latched", "/sel/mixed", "/explicit"}
    assert received["/sel/latched"] == ["before the recorder"] + [
        f"/sel/latched {i}" for i in range(count)]
    assert received["/explicit"] == [f"/explicit {i}" for i in range(count)]
    assert sorted(received["/sel/mixed"]) == sorted([f"/sel/mixed {i}" for i in range(count)] * 2)

    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    topics = {t.topic_metadata.name: t.topic_metadata for t in metadata.topics_with_message_count}
    assert sorted(p.reliability for p in topics["/sel/mixed"].offered_qos_profiles) == [
        "best_effort", "reliable"]
    assert [p.durability for p in topics["/sel/latched"].offered_qos_profiles] == [
        "transient_local"]
    assert all(t.type_description_hash == type_hash("std_msgs/msg/String")
               for t in topics.values())
    assert "/sel/mixed: 40 (std_msgs/msg/String)" in output


@pytest.mark.ros
def test_sigterm_finalises_and_sim_time_sets_log_times(tmp_path: Path, ros_processes,
                                                       collector_factory) -> None:
    bag = tmp_path / "simtime"
    node = collector_factory({}).node
    clock = node.create_publisher(Clock, "/clock", RELIABLE)
    stamped = node.create_publisher(Header, "/sim/stamped", RELIABLE)
    recorder = start_recorder(ros_processes, "/clock", "/sim/stamped", "--use-sim-time",
                              "-o", str(bag))
    assert wait_until(lambda: clock.get_subscription_count() >= 2)  # the bag and time source
    assert wait_until(lambda: stamped.get_subscription_count() == 1)
    now = Clock()
    now.clock.sec, now.clock.nanosec = 1000, 500_000_000
    publish(clock, [now] * 20, period=0.02)
    assert clock.wait_for_all_acked(Duration(seconds=10))
    time.sleep(0.3)
    publish(stamped, [Header(frame_id=str(i)) for i in range(5)])
    assert stamped.wait_for_all_acked(Duration(seconds=10))
    time.sleep(0.3)
    stop(recorder, signal.SIGTERM)

    summary = read_bag_summary(bag)  # finalised: summary, footer and metadata.yaml in place
    assert not summary.warnings
    decoded = [d for d in read_anyreader(bag) if d.topic == "/sim/stamped"]
    assert [d.message.frame_id for d in decoded] == [str(i) for i in range(5)]
    assert {d.log_time_ns for d in decoded} == {1_000_500_000_000}
    clocks = [d.log_time_ns for d in read_anyreader(bag) if d.topic == "/clock"]
    assert len(clocks) == 20 and set(clocks) <= {0, 1_000_500_000_000}


@pytest.mark.ros
@pytest.mark.parametrize(("option", "value"), [("--max-bag-size", "20000"),
                                               ("--max-bag-duration", "0.25")])
def test_split_bags_read_back_whole(option: str, value: str, tmp_path: Path, ros_processes,
                                    collector_factory) -> None:
    bag = tmp_path / "split"
    node = collector_factory({}).node
    publisher = node.create_publisher(Header, "/split", RELIABLE)
    recorder = start_recorder(ros_processes, "/split", option, value, "--compression", "lz4",
                              "-o", str(bag))
    assert wait_until(lambda: publisher.get_subscription_count() == 1), recorder.output
    count = 500
    publish(publisher, [Header(frame_id=f"sample {i:04d} " + "x" * 64) for i in range(count)],
            period=0.003)
    assert publisher.wait_for_all_acked(Duration(seconds=10))
    time.sleep(0.3)
    stop(recorder, signal.SIGINT)

    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    assert len(metadata.relative_file_paths) >= 3
    assert metadata.message_count == count
    frames = [d.message.frame_id[:11] for d in read_anyreader(bag)]
    assert frames == [f"sample {i:04d}" for i in range(count)]
    per_file = [read_rosbags_file(bag / name)[0]["/split"]
                for name in metadata.relative_file_paths]
    assert sum(per_file) == count and all(per_file)
    assert read_bag_summary(bag).compressions == ("lz4",)


@pytest.mark.parametrize(("args", "message"), [
    ([], "nothing to record"),
    (["-a", "--regex", "("], "invalid regex '('"),
    (["-a", "--flush-interval", "0"], "flush_interval"),
    (["-a", "--compression", "bz2"], None),
])
def test_invalid_settings_exit_with_one_line(args: list[str], message: str | None,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    if message is None:  # argparse rejects it: usage error
        with pytest.raises(SystemExit) as exit_info:
            pronk(["bag", "record", *args])
        assert exit_info.value.code == 2
        return
    assert pronk(["bag", "record", *args]) == 1
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_existing_bag_is_not_overwritten(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "keep.txt").write_text("mine")
    interrupt = signal.getsignal(signal.SIGINT)
    assert pronk(["bag", "record", "-a", "-o", str(tmp_path / "taken")]) == 1
    assert "already exists" in capsys.readouterr().err
    assert (tmp_path / "taken" / "keep.txt").read_text() == "mine"
    # Before: the recorder left SIGINT ignored in this process, and every process the suite
    # started afterwards inherited it (Ctrl-C tests ended 0 or 1 instead of 130).
    assert signal.getsignal(signal.SIGINT) is interrupt


def test_ros_arguments_keep_strings_strings() -> None:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["/a", "b", "--regex", "[0-9]+: it's", "-o", "true"])
    argv = ros_arguments(args)
    assert argv[0] == "--ros-args"
    values = dict(item.split(":=", 1) for item in argv[2::2])
    assert values["topics"] == "['/a', 'b']"
    assert values["regex"] == "'[0-9]+: it''s'"
    assert values["output"] == "'true'"
    assert values["all"] == "false" and "exclude" not in values
    assert yaml_string("") == "''"


@pytest.mark.ros
def test_ros2_spellings_node_name_exclude_topics_and_custom_data(tmp_path: Path, ros_processes,
                                                                 collector_factory,
                                                                 capfd) -> None:
    """Before: -b/-d/--topics/--exclude-topics/--custom-data were refused, and the recorder was
    named pronk_recorder like a launch's, whose summary then counted its sequence gaps."""
    bag = tmp_path / "spelled"
    node = collector_factory({}).node
    keep = node.create_publisher(String, "/spell/keep", RELIABLE)
    skip = node.create_publisher(String, "/spell/skip", RELIABLE)
    listed = node.create_publisher(String, "/listed", RELIABLE)
    recorder = start_recorder(ros_processes, "-e", "^/spell/", "--exclude-topics", "/spell/skip",
                              "--topics", "/listed", "--custom-data", "owner=tests", "-s", "mcap",
                              "-b", "100000000", "-d", "3600", "-o", str(bag))
    assert wait_until(lambda: keep.get_subscription_count() == 1
                      and listed.get_subscription_count() == 1), recorder.output
    for publisher in (keep, skip, listed):
        publish(publisher, [String(data=f"{publisher.topic_name} {i}") for i in range(5)])
        assert publisher.wait_for_all_acked(Duration(seconds=10))
    listed: set[str] = set()  # a new participant can miss a node's first announcement
    for _ in range(3):
        assert pronk(["node", "list", "--spin-time", "5"]) == 0
        listed |= set(capfd.readouterr().out.splitlines())
        if "/pronk_bag_recorder" in listed:
            break
    assert "/pronk_bag_recorder" in listed and "/pronk_recorder" not in listed, listed
    stop(recorder, signal.SIGINT)
    assert {d.topic for d in read_anyreader(bag)} == {"/spell/keep", "/listed"}
    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    assert metadata.custom_data["owner"] == "tests"


@pytest.mark.parametrize("flag", ["--start-paused", "--snapshot-mode",
                                  "--qos-profile-overrides-path=q.yaml", "--max-cache-size=9"])
def test_ros2_flags_without_meaning_here_are_refused_with_a_reason(
        flag: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert pronk(["bag", "record", "-a", flag]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"pronk bag record: error: {flag.split('=')[0]}: not supported: ")
    assert err.count("\n") == 1
