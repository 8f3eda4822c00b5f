"""`pronk bag play` over real DDS: a recorded run replayed into a fresh graph, rate, latched
topics before the start offset, /clock for use_sim_time nodes, pause and resume by service.

Synthetic bags are remapped onto topics of their own test, so that endpoints of other tests
(discovery forgets dead processes only after a lease) never take part.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pronk_msgs.msg import ApexState, LegCommand, StiffnessEstimate
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String
from std_srvs.srv import SetBool

from pronk_ros.bag.qos import QosProfile
from pronk_ros.bag.reader import read_messages
from pronk_ros.bag.schema import type_hash
from pronk_ros.bag.writer import BagWriter
from pronk_ros.ros import topics
from pronk_ros.ros.environment import ros_environment
from tests.harness import answered

pytestmark = pytest.mark.ros

T0 = 1_700_000_000_000_000_000  # bag time far from the wall clock's
MS = 1_000_000
LATCHED = QosProfile(reliability="reliable", durability="transient_local")
VOLATILE = QosProfile(reliability="reliable", durability="volatile")
#: Volatile readers match every writer (a transient-local reader refuses volatile writers).
VOLATILE_READER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
SERVICE = "/pronk_player/pause"


def write_string_bag(path: Path, streams: dict[str, tuple[QosProfile, list[int]]]) -> Path:
    """A bag of std_msgs/String topics: each message `<topic> <i>` at T0 + its time [ns]."""
    events = []
    with BagWriter(path) as writer:
        for topic, (qos, times) in streams.items():
            writer.add_topic(topic, "std_msgs/msg/String", [qos],
                             type_hash("std_msgs/msg/String"))
            events += [(t, topic, f"{topic} {i}") for i, t in enumerate(times)]
        for t, topic, text in sorted(events):
            writer.write(topic, serialize_message(String(data=text)), T0 + t, T0 + t)
    return path


def play(ros_processes, name: str, bag: Path, *args: str):
    return ros_processes.start_module(name, "pronk_ros.cli", "bag", "play", str(bag), *args)


def call(client, data: bool, timeout: float = 20.0):
    """Call the pause service once; its response."""
    future = client.call_async(SetBool.Request(data=data))
    deadline = time.monotonic() + timeout
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert future.done(), "the pause service did not answer"
    return future.result()


def connect_paused(client, player) -> None:
    """Wait until the service of a player started paused answers (asking it to pause again)."""
    assert client.wait_for_service(timeout_sec=30), player.output
    assert answered(lambda: client.call_async(SetBool.Request(data=True))).message == \
        "already paused"


def resume_once_discovered(collector, player, names: list[str]) -> None:
    """Resume a player started paused once the collector sees its publishers of `names`.

    The player exits when done, and a reader discovered only after that gets nothing.
    """
    client = collector.node.create_client(SetBool, SERVICE)
    connect_paused(client, player)
    deadline = time.monotonic() + 30
    while any(collector.node.count_publishers(n) < 1 for n in names):
        assert time.monotonic() < deadline, player.output
        time.sleep(0.05)
    assert call(client, False).message == "playing"


def played_wall_time(output: str) -> float:
    match = re.search(r"played \d+ messages.* in ([\d.]+) s", output)
    assert match, output
    return float(match[1])


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory: pytest.TempPathFactory, ros_domain: int) -> Path:
    bag = tmp_path_factory.mktemp("played") / "run"
    result = subprocess.run(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--param", "pronk_sim:plant:=slip",
         "--strides", "20", "--no-colour", "--domain-id", str(ros_domain), "--bag", str(bag)],
        env=ros_environment(domain_id=ros_domain), capture_output=True, text=True,
        timeout=240)
    assert result.returncode == 0, result.stdout + result.stderr
    return bag


def test_recorded_run_is_reproduced_in_a_fresh_graph(recorded_run: Path, ros_processes,
                                                     collector_factory) -> None:
    gait = {topics.APEX: ApexState, topics.LEG_COMMAND: LegCommand,
            topics.STIFFNESS: StiffnessEstimate}
    expected = {topic: [deserialize_message(m.data, kind)
                        for m in read_messages(recorded_run, [topic])]
                for topic, kind in gait.items()}
    # Whatever the recording holds (its completeness is the recorder's tests' business).
    assert expected[topics.APEX], "the recorded run holds no ApexState"
    collector = collector_factory(gait)  # transient-local like the recorded publishers
    player = play(ros_processes, "player", recorded_run, "--rate", "2", "--start-paused",
                  "--topics", *gait)
    resume_once_discovered(collector, player, list(gait))
    assert player.wait(60) == 0, player.output
    for topic, messages in expected.items():
        assert collector.wait_for(topic, len(messages), timeout=20), player.output
        # Every message in order with equal fields (rclpy messages compare field by field).
        assert collector.messages[topic] == messages, topic
    total = sum(len(m) for m in expected.values())
    assert f"played {total} messages on 3 topics" in player.output


def test_rate_and_seek_set_live_on_a_recorded_run(recorded_run: Path, ros_processes,
                                                 collector_factory) -> None:
    """Before: the rate and the start were fixed at start (`--rate`, `--start-offset`). Seek
    while paused to just before the 12th recorded apex, set the rate to 4, resume: exactly the
    apexes from there on arrive; a rate out of range is refused with the reason."""
    from rclpy.parameter_client import AsyncParameterClient

    from pronk_ros.bag.reader import read_bag_summary

    topic = "/player_seek_test/apex"
    recorded = [(m.log_time_ns, deserialize_message(m.data, ApexState))
                for m in read_messages(recorded_run, [topics.APEX])]
    assert len(recorded) > 12
    offset = (recorded[12][0] - 1000 - read_bag_summary(recorded_run).start_ns) / 1e9
    collector = collector_factory({topic: ApexState}, VOLATILE_READER)
    player = play(ros_processes, "player", recorded_run, "--start-paused", "--topics",
                  topics.APEX, "--remap", f"{topics.APEX}:={topic}")
    parameters = AsyncParameterClient(collector.node, "pronk_player")
    assert parameters.wait_for_services(timeout_sec=60), player.output
    refused = answered(lambda: parameters.set_parameters([Parameter("rate", value=0.0)]))
    assert "rate out of range Min: 0.001, Max: 1000.0" in refused.results[0].reason
    for name, value in (("start_offset", offset), ("rate", 4.0)):
        result = answered(lambda name=name, value=value: parameters.set_parameters(
            [Parameter(name, value=value)]))
        assert result.results[0].successful, (name, result.results[0].reason)
    assert answered(lambda: parameters.get_parameters(["rate"])).values[0].double_value == 4.0
    resume_once_discovered(collector, player, [topic])
    assert player.wait(60) == 0, player.output
    expected = [apex for _, apex in recorded[12:]]
    assert collector.wait_for(topic, len(expected), timeout=20), player.output
    assert collector.messages[topic] == expected
    assert f"played {len(expected)} messages on 1 topic" in player.output


def test_rate_2_halves_the_wall_time(tmp_path: Path, ros_processes) -> None:
    bag = write_string_bag(tmp_path / "rate", {"/data": (VOLATILE, [i * 100 * MS
                                                                    for i in range(13)])})
    walls = {}
    for rate in ("1", "2"):
        player = play(ros_processes, f"player{rate}", bag, "--rate", rate,
                      "--remap", "/data:=/player_rate_test/data")
        assert player.wait(60) == 0, player.output
        walls[rate] = played_wall_time(player.output)
    ratio = walls["1"] / walls["2"]
    assert 1.5 < ratio < 2.6, walls


def test_start_offset_still_delivers_latched_topics(tmp_path: Path, ros_processes,
                                                    collector_factory) -> None:
    bag = write_string_bag(tmp_path / "offset", {
        "/map": (LATCHED, [0]), "/data": (VOLATILE, [i * 100 * MS for i in range(10)])})
    latched = collector_factory({"/player_offset_test/map": String})
    data = collector_factory({"/player_offset_test/data": String}, VOLATILE_READER)
    player = play(ros_processes, "player", bag, "--start-offset", "0.5", "--start-paused",
                  "--remap", "/map:=/player_offset_test/map", "/data:=/player_offset_test/data")
    resume_once_discovered(latched, player, ["/player_offset_test/map"])
    assert player.wait(60) == 0, player.output
    assert latched.wait_for("/player_offset_test/map", 1, timeout=20), player.output
    assert latched.messages["/player_offset_test/map"] == [String(data="/map 0")]
    assert "(1 latched from before the start)" in player.output
    # Volatile data from before the offset is not played (what arrived is from the window).
    received = [int(m.data.split()[1]) for m in data.messages["/player_offset_test/data"]]
    assert all(i >= 5 for i in received), received


def test_clock_drives_a_use_sim_time_node(tmp_path: Path, ros_processes,
                                          collector_factory) -> None:
    duration_ns = 2000 * MS
    bag = write_string_bag(tmp_path / "clock", {"/data": (VOLATILE, list(range(
        0, duration_ns + 1, 100 * MS)))})
    probe = collector_factory({})
    probe.node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])
    clock = probe.node.get_clock()
    player = play(ros_processes, "player", bag, "--clock", "20", "--start-paused",
                  "--remap", "/data:=/player_clock_test/data")
    deadline = time.monotonic() + 30
    while clock.now().nanoseconds != T0:  # paused: the clock stands at the start
        assert time.monotonic() < deadline, f"no /clock from the player\n{player.output}"
        time.sleep(0.02)
    resume_once_discovered(probe, player, [topics.CLOCK])
    samples = []
    deadline = time.monotonic() + 60
    while player.running() and time.monotonic() < deadline:
        samples.append(clock.now().nanoseconds)
        time.sleep(0.02)
    assert player.wait(10) == 0, player.output
    seen = [s for s in samples if s]
    assert seen, f"the node never got a /clock message\n{player.output}"
    assert all(T0 <= s <= T0 + duration_ns + 100 * MS for s in seen), (seen[0], seen[-1])
    assert seen == sorted(seen)
    assert seen[-1] - seen[0] > duration_ns * 3 // 4, (seen[0], seen[-1])
    assert re.search(r"[1-9]\d* clock messages", player.output), player.output


def test_pause_and_resume_through_the_service(tmp_path: Path, ros_processes,
                                              collector_factory) -> None:
    count = 20
    topic = "/player_pause_test/latched"
    bag = write_string_bag(tmp_path / "pause", {"/latched": (LATCHED, [i * 100 * MS
                                                                       for i in range(count)])})
    collector = collector_factory({topic: String})
    client = collector.node.create_client(SetBool, SERVICE)
    player = play(ros_processes, "player", bag, "--start-paused",
                  "--remap", f"/latched:={topic}")
    connect_paused(client, player)
    deadline = time.monotonic() + 30
    while collector.node.count_publishers(topic) < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)
    # Transient local: anything published by now would have been delivered.
    assert collector.messages[topic] == [], "played while paused"
    assert call(client, False).message == "playing"
    assert collector.wait_for(topic, 5, timeout=20), player.output
    response = call(client, True)
    assert (response.success, response.message) == (True, "paused")
    assert call(client, True).message == "already paused"
    time.sleep(0.5)  # what was in flight arrives
    at_pause = len(collector.messages[topic])
    time.sleep(1.0)
    assert len(collector.messages[topic]) == at_pause < count
    assert call(client, False).message == "playing"
    assert player.wait(60) == 0, player.output
    assert collector.wait_for(topic, count, timeout=20)
    assert collector.messages[topic] == [String(data=f"/latched {i}") for i in range(count)]
    assert player.output.count("paused at bag time") == 1
    assert player.output.count("resumed at bag time") == 2
