"""pronk topic list|type|info and the error paths against a simulator waiting for its start.

The simulator stays up for the whole module; nothing here subscribes to its ApexState, which
would start it. At teardown a subscriber releases it and it must end cleanly on its own.
"""

from __future__ import annotations

import contextlib
import io
import re
import time
from collections.abc import Iterator

import pytest
from pronk_msgs.msg import ApexState

from pronk_ros.bag.schema import type_hash
from pronk_ros.cli import main
from pronk_ros.ros import topics
from tests.cli.topic.topic_cli import DEADLINE, ONE_STRIDE, SIM, one_error_line, run_cli
from tests.harness import ProcessHarness, TopicCollector

pytestmark = pytest.mark.ros
#: list cannot poll for what it does not know: it watches the graph this long [s]. Discovery
#: of a new participant can take one announcement period (1 s, ros/environment.py) or more
#: under load.
LIST_TIME = "3"


@pytest.fixture(scope="module")
def waiting_sim(ros_domain: int) -> Iterator[ProcessHarness]:
    """A simulator with its publishers up, waiting; released (and checked) at teardown."""
    harness = ProcessHarness(ros_domain)
    sim = harness.start_module("sim", SIM, *ONE_STRIDE, "-p", "body_state_rate:=100.0")
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            started = main(["topic", "type", topics.APEX, "--spin-time", DEADLINE])
        assert started == 0, sim.output
        yield harness
        release = TopicCollector({topics.APEX: ApexState}, topics.GAIT_QOS)
        try:
            assert sim.wait(60) == 0, sim.output
        finally:
            release.close()
    finally:
        problems = harness.shutdown()
        if problems:
            pytest.fail("\n".join(problems))


def test_list_shows_the_sim_topics_with_types(waiting_sim, capfd) -> None:
    code, out, _ = run_cli(capfd, "list", "-t", "--spin-time", LIST_TIME)
    assert code == 0
    lines = out.splitlines()
    assert lines == sorted(lines)
    for topic, type_name in [(topics.APEX, "pronk_msgs/msg/ApexState"),
                             (topics.BODY_STATE, "pronk_msgs/msg/BodyState"),
                             (topics.CLOCK, "rosgraph_msgs/msg/Clock")]:
        assert f"{topic} [{type_name}]" in lines
    assert all(re.fullmatch(r"/\S+ \[\w+/msg/\w+\]", line) for line in lines), out
    code, out, _ = run_cli(capfd, "list", "-c", "--spin-time", LIST_TIME)
    assert code == 0 and int(out) == len(lines)


def test_list_with_its_default_watch_sees_the_sim(waiting_sim, capfd) -> None:
    """Before: list watched 3.5 s by default, peers announced themselves every 3 s; now every
    1 s (ros/environment.py) and list watches 1.5 s (ros2: 0.5 s, which missed peers here)."""
    code, out, _ = run_cli(capfd, "list")
    assert code == 0 and {topics.APEX, topics.BODY_STATE, topics.CLOCK} <= set(out.split())


def test_type_and_info(waiting_sim, capfd) -> None:
    assert run_cli(capfd, "type", topics.BODY_STATE, "--spin-time", DEADLINE) == (
        0, "pronk_msgs/msg/BodyState\n", "")
    code, out, _ = run_cli(capfd, "info", topics.APEX, "--spin-time", DEADLINE)
    assert code == 0
    assert out == "Type: pronk_msgs/msg/ApexState\nPublisher count: 1\nSubscription count: 0\n"


def test_info_counts_the_endpoints_of_every_participant(capfd) -> None:
    """Before: info looked 0.25 s after the topic appeared and counted 0-2 of 4 live
    subscriptions in 5 of 10 runs (peers are discovered one by one, each at its announcement)."""
    from std_msgs.msg import String

    from pronk_ros.ros.spin import OwnNode

    peers: list[OwnNode] = []
    try:
        for i in range(5):  # 0.3 s apart: each announces itself at another phase
            peers.append(OwnNode(f"info_peer_{i}"))
            if i == 0:
                peers[0].node.create_publisher(String, "/info_probe", 10)
            else:
                peers[i].node.create_subscription(String, "/info_probe", lambda _: None, 10)
            time.sleep(0.3)
        time.sleep(0.7)  # past the last one's initial announcements
        code, out, _ = run_cli(capfd, "info", "/info_probe", "--spin-time", DEADLINE)
        assert (code, out) == (0, "Type: std_msgs/msg/String\nPublisher count: 1\n"
                                  "Subscription count: 4\n")
    finally:
        for peer in peers:
            peer.close()


def test_info_verbose_lists_the_sim_endpoint_with_hash_and_qos(waiting_sim, capfd) -> None:
    code, out, _ = run_cli(capfd, "info", "-v", topics.APEX, "--spin-time", DEADLINE)
    assert code == 0
    expected_hash = type_hash("pronk_msgs/msg/ApexState")
    assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", expected_hash)
    assert out.startswith("Type: pronk_msgs/msg/ApexState\n\nPublisher count: 1\n\n")
    endpoint = out.split("\n\n")[2]
    for line in ["Node name: pronk_sim", "Node namespace: /",
                 "Topic type: pronk_msgs/msg/ApexState", f"Topic type hash: {expected_hash}",
                 "Endpoint type: PUBLISHER", "  Reliability: RELIABLE",
                 f"  Durability: {topics.GAIT_QOS.durability.name}",
                 "  Lifespan: Infinite", "  Deadline: Infinite",
                 "  Liveliness: AUTOMATIC"]:
        assert line in endpoint.splitlines(), endpoint
    assert re.search(r"^  History \(Depth\): \S+", endpoint, re.MULTILINE)
    assert out.endswith("Subscription count: 0\n\n")
    code, out, _ = run_cli(capfd, "info", "-v", topics.LEG_COMMAND,
                             "--spin-time", DEADLINE)
    assert code == 0 and "Publisher count: 0" in out and "Subscription count: 1" in out
    assert "Endpoint type: SUBSCRIPTION" in out and "Node name: pronk_sim" in out


def test_echo_and_hz_time_out_on_a_silent_topic(waiting_sim, capfd) -> None:
    code, out, err = run_cli(capfd, "echo", topics.BODY_STATE, "--once", "--timeout", "1",
                             "--spin-time", DEADLINE)
    assert code == 1 and out == ""
    assert one_error_line(err) == (f"pronk topic: error: no message on {topics.BODY_STATE} "
                                   "within 1 s")
    code, _, err = run_cli(capfd, "hz", topics.BODY_STATE, "--duration", "1",
                           "--spin-time", DEADLINE)
    assert code == 1
    assert "fewer than two messages on /pronk/body_state" in one_error_line(err)


@pytest.mark.parametrize("argv", [
    ["type", "/pronk/missing"],
    ["info", "/pronk/missing", "-v"],
    ["echo", "/pronk/missing", "--once"],
    ["hz", "/pronk/missing", "--duration", "5"],
])
def test_missing_topics_fail_with_one_line(argv: list[str], ros_domain, capfd) -> None:
    code, out, err = run_cli(capfd, *argv, "--spin-time", "0.5")
    assert code == 1 and out == ""
    assert one_error_line(err) == ("pronk topic: error: topic '/pronk/missing' does not exist "
                                   "(not in the graph after 0.5 s)")


def test_invalid_topic_name_fails_with_one_line(ros_domain, capfd) -> None:
    code, _, err = run_cli(capfd, "echo", "/pronk/bad name", "--once")
    assert code == 1 and "invalid topic name '/pronk/bad name'" in one_error_line(err)
