"""pronk_recorder over real DDS: launched runs recorded completely and correctly, zero loss at
full speed, SIGKILL then recover; plus its topic selection, QoS adaptation and type hashes.

Every bag is read back by the independent readers: rosbags' AnyReader on the directory (with
its RIHS01 type-hash check), rosbags' MCAP storage on each bare file, and the mcap library with
mcap-ros2-support's decoder. Completeness is checked against what the publishers sent: a
TopicCollector subscribed alongside, and the run's own structure (one ApexState per stride,
commands = apexes, the lockstep BodyStateBatch samples on the fixed grid k / rate, one batch
per stride, one /clock per apex but the last).
"""

from __future__ import annotations

import math
import re
import signal
import subprocess
import sys
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from pronk_msgs.msg import (
    ApexState,
    BodyStateBatch,
    GaitEventBatch,
    LegCommand,
    StiffnessEstimate,
)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from pronk_ros.analysis.recorded_run import read_recorded_run
from pronk_ros.bag.metadata import parse_metadata_yaml
from pronk_ros.bag.qos import QosProfile
from pronk_ros.bag.reader import read_bag_summary
from pronk_ros.bag.schema import type_hash
from pronk_ros.cli import main as pronk
from pronk_ros.core.closed_loop import run_closed_loop
from pronk_ros.core.errors import PronkError
from pronk_ros.core.scenario import load_scenario
from pronk_ros.ros import topics
from pronk_ros.ros.environment import ros_environment
from pronk_ros.ros.recorder_node import (
    TopicSelection,
    agreed_type_hash,
    recorder_spec,
    subscription_qos,
    suite_topics,
    timestamped_name,
)
from tests.bag.bag_samples import read_anyreader, read_mcap_ros2, read_rosbags_file
from tests.ros.test_node_suite import start_suite

#: Published by the suite: what a complete recording must hold besides /rosout etc.
GAIT_TOPICS = (topics.APEX, topics.LEG_COMMAND, topics.STIFFNESS, topics.GAIT_EVENT_BATCH,
               topics.BODY_STATE_BATCH, topics.CLOCK)
#: The collector's topics, /pronk/apex last: the simulator starts when it sees that one.
COLLECTED = {topics.BODY_STATE_BATCH: BodyStateBatch, topics.CLOCK: Clock,
             topics.GAIT_EVENT_BATCH: GaitEventBatch, topics.LEG_COMMAND: LegCommand,
             topics.STIFFNESS: StiffnessEstimate,
             topics.APEX: ApexState}
#: Volatile matches every publisher (a transient-local reader would refuse volatile writers).
COLLECTOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)
EVENTS_PER_STRIDE = 4  # SLIP: touchdown, bottom, lift-off, apex


# -- reading a recorded run back --------------------------------------------------------------
@dataclass
class RecordedRun:
    """A bag as the independent readers decoded it, per topic in log-time order."""

    metadata: Any
    anyreader: dict[str, list[Any]] = field(default_factory=dict)
    mcap_ros2: dict[str, list[Any]] = field(default_factory=dict)

    @property
    def counts(self) -> dict[str, int]:
        return {topic: len(messages) for topic, messages in self.anyreader.items()}

    def sample_grid(self, rate: float) -> list[int]:
        """The BodyStateBatch samples' stamps as grid indices round(t * rate), in order."""
        return [round(stamp_seconds(stamp) * rate)
                for d in self.anyreader[topics.BODY_STATE_BATCH] for stamp in d.message.stamps]


def stamp_seconds(stamp: Any) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def read_run(bag: Path) -> RecordedRun:
    """Read the bag with all three readers; they must agree with each other and the metadata."""
    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    run = RecordedRun(metadata)
    anyreader: dict[str, list[Any]] = defaultdict(list)
    for decoded in read_anyreader(bag):
        anyreader[decoded.topic].append(decoded)
    run.anyreader = dict(anyreader)
    rosbags_counts: Counter[str] = Counter()
    mcap_ros2: dict[str, list[Any]] = defaultdict(list)
    for name in metadata.relative_file_paths:
        counts, _ = read_rosbags_file(bag / name)
        rosbags_counts.update(counts)
        for decoded in read_mcap_ros2(bag / name):
            mcap_ros2[decoded.topic].append(decoded)
    run.mcap_ros2 = dict(mcap_ros2)
    recorded = {t: n for t, n in rosbags_counts.items() if n}
    assert {t: len(m) for t, m in run.mcap_ros2.items()} == run.counts == recorded
    assert {t.topic_metadata.name: t.message_count
            for t in metadata.topics_with_message_count if t.message_count} == run.counts
    assert metadata.message_count == sum(run.counts.values())
    for topic, messages in run.mcap_ros2.items():
        assert all(d.publish_time_ns <= d.log_time_ns for d in messages), topic  # source, receive
        if topic in GAIT_TOPICS:
            # One publisher: log-time order is write order (the per-topic sequence). Samples of
            # several publishers (/diagnostics) are taken in DDS queue order, not receive order.
            assert [d.sequence for d in messages] == list(range(len(messages))), topic
    return run


def check_types_and_qos(run: RecordedRun) -> None:
    """Every suite topic carries its type hash and the offered QoS of its publishers."""
    described = {t.topic_metadata.name: t.topic_metadata
                 for t in run.metadata.topics_with_message_count}
    for topic in GAIT_TOPICS:
        assert described[topic].type_description_hash == type_hash(described[topic].type)
        assert all(p.reliability == "reliable"
                   for p in described[topic].offered_qos_profiles), topic
    assert all(p.durability == "transient_local"
               for p in described["/rosout"].offered_qos_profiles)


def check_complete(run: RecordedRun, strides: int, rate: float) -> None:
    """Nothing of the run is missing: every stride, every sample of the grid in one batch per
    stride, the stride's events in one batch, a clock at every apex but the last."""
    apexes = [d.message.stride for d in run.anyreader[topics.APEX]]
    assert apexes == list(range(strides + 1))
    assert [d.message.stride for d in run.anyreader[topics.LEG_COMMAND]] == apexes
    assert sorted(d.message.stride for d in run.anyreader[topics.STIFFNESS]) == apexes[1:]
    batches = run.anyreader[topics.GAIT_EVENT_BATCH]
    assert [d.message.stride for d in batches] == apexes[:-1]
    events = Counter(event.stride for d in batches for event in d.message.events)
    assert events == dict.fromkeys(range(strides), EVENTS_PER_STRIDE)
    first, last = (stamp_seconds(run.anyreader[topics.APEX][i].message.header.stamp)
                   for i in (0, -1))
    grid = run.sample_grid(rate)
    assert grid == list(range(math.floor(first * rate) + 1, math.floor(last * rate) + 1))
    assert [d.message.stride for d in run.anyreader[topics.BODY_STATE_BATCH]] == apexes[:-1]
    clocks = [d.message.clock for d in run.anyreader[topics.CLOCK]]
    assert [(c.sec, c.nanosec) for c in clocks] == [
        (d.message.header.stamp.sec, d.message.header.stamp.nanosec)
        for d in run.anyreader[topics.APEX][:-1]]


APEX_FIELDS = ("stride", "height", "speed", "pitch", "pitch_rate", "position")
COMMAND_FIELDS = ("stride", "touchdown_angle", "touchdown_length", "liftoff_length",
                  "hip_torque", "input_set", "predicted_height", "predicted_speed",
                  "map_stiffness", "feasible", "residual", "solve_time")
BODY_FIELDS = ("stride", "legs", "y", "z", "pitch", "y_dot", "z_dot", "pitch_rate", "phase",
               "leg_length", "hip_torque", "leg_in_contact")


def same_fields(recorded: Any, published: Any, names: tuple[str, ...]) -> bool:
    """Field by field equality, bit for bit (NaN equals NaN), stamps included."""
    def same(a: Any, b: Any) -> bool:
        if isinstance(b, float):
            return (math.isnan(a) and math.isnan(b)) or a == b
        if not isinstance(b, str | int | bool):  # a sequence: rclpy's array, a reader's list
            return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
        return bool(a == b)

    stamps = (recorded.header.stamp.sec, recorded.header.stamp.nanosec) == (
        published.header.stamp.sec, published.header.stamp.nanosec)
    return stamps and all(same(getattr(recorded, n), getattr(published, n)) for n in names)


def check_against_collector(run: RecordedRun, collector: Any) -> None:
    """Whatever a subscriber alongside received is in the bag, field for field.

    The collector is a slow in-process subscriber that can itself miss messages under load
    (the run's publishers exit without waiting for acknowledgements), so completeness is
    checked on the run's structure (check_complete) and here the bag must hold a superset.
    """
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and any(
            len(collector.messages[t]) < run.counts[t] for t in COLLECTED):
        time.sleep(0.05)
    for topic, names in ((topics.APEX, APEX_FIELDS), (topics.LEG_COMMAND, COMMAND_FIELDS),
                         (topics.BODY_STATE_BATCH, BODY_FIELDS)):
        published = collector.messages[topic]
        for reader in (run.anyreader, run.mcap_ros2):
            recorded = {message_key(d.message): d.message for d in reader[topic]}
            for message in published:
                assert message_key(message) in recorded, (topic, message_key(message))
                assert same_fields(recorded[message_key(message)], message, names), topic
                if topic == topics.BODY_STATE_BATCH:
                    assert [(t.sec, t.nanosec) for t in recorded[message_key(message)].stamps] \
                        == [(t.sec, t.nanosec) for t in message.stamps]
    for topic in COLLECTED:
        assert len(collector.messages[topic]) <= run.counts[topic], topic


def check_against_reference(run: RecordedRun, strides: int) -> None:
    """Decoded apexes, commands and estimates equal the in-process closed loop's, every stride
    (the lockstep nodes reproduce it to 1e-9, tests/ros/test_node_suite.py)."""
    expected = run_closed_loop(load_scenario("stiffness_low_20").with_changes(
        plant="slip", strides=strides))
    for reader in (run.anyreader, run.mcap_ros2):
        apexes = {d.message.stride: d.message for d in reader[topics.APEX]}
        commands = {d.message.stride: d.message for d in reader[topics.LEG_COMMAND]}
        estimates = {d.message.stride: d.message for d in reader[topics.STIFFNESS]}
        for record in expected.records:
            n = record.stride
            assert apexes[n].height == pytest.approx(record.apex.height, abs=1e-9)
            assert apexes[n].speed == pytest.approx(record.apex.speed, abs=1e-9)
            assert commands[n].touchdown_angle == pytest.approx(record.solution.command.angle,
                                                                abs=1e-9)
            assert commands[n].map_stiffness == pytest.approx(record.stiffness, abs=1e-9)
            if n > 0:
                assert estimates[n].stiffness == pytest.approx(record.update.stiffness,
                                                               abs=1e-9)


def message_key(message: Any) -> tuple[int, int, int]:
    """What identifies a message of the run: its stride and header stamp."""
    return (message.stride, message.header.stamp.sec, message.header.stamp.nanosec)


# -- launched runs ----------------------------------------------------------------------------
def wait_for_a_fresh_graph(collector: Any, timeout: float = 60.0) -> None:
    """Wait until no endpoint of an earlier run is left on /pronk/apex but our collector's.

    A SIGKILLed node stays in the graph until its DDS lease expires (~20 s); the simulator
    would count its stale subscription and start before the recorder subscribed.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        others = [i.node_name for i in collector.node.get_subscriptions_info_by_topic(
            topics.APEX) if i.node_name != collector.node.get_name()]
        if not others and collector.node.count_publishers(topics.APEX) == 0:
            return
        time.sleep(0.2)
    pytest.fail(f"stale endpoints on {topics.APEX}: {others}")


def wait_until_gone(collector: Any, node_name: str, timeout: float) -> bool:
    """True once no endpoint of ``node_name`` is left on /pronk/apex."""
    deadline = time.monotonic() + timeout
    while any(i.node_name == node_name
              for i in collector.node.get_subscriptions_info_by_topic(topics.APEX)):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.2)
    return True


def launch_cli(tmp_path: Path, domain: int, *args: str) -> str:
    """Run `pronk launch` (SLIP plant) in a subprocess; its output, after checking exit 0."""
    result = subprocess.run(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--param", "pronk_sim:plant:=slip",
         "--no-colour", "--domain-id", str(domain), *args],
        cwd=tmp_path, env=ros_environment(domain_id=domain), capture_output=True, text=True,
        timeout=240)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    return output


def printed_bag(output: str) -> Path:
    printed = re.search(r"^bag: +(\S+)$", output, re.MULTILINE)
    assert printed, output
    return Path(printed[1])


@pytest.mark.ros
@pytest.mark.parametrize("compression", [  # each one a launch: by default one, compressed
    pytest.param("none", marks=pytest.mark.slow), "zstd",  # (tests/bag: every compression)
    pytest.param("lz4", marks=pytest.mark.slow)])
def test_launched_run_is_recorded_completely(compression: str, tmp_path: Path, ros_domain: int,
                                             collector_factory) -> None:
    strides, rate = 15, 100.0
    collector = collector_factory(COLLECTED, COLLECTOR_QOS)
    wait_for_a_fresh_graph(collector)
    # The simulator waits for the controller, adapter, launch monitor, recorder and collector.
    output = launch_cli(tmp_path, ros_domain, "--param", "pronk_sim:subscribers:=5",
                        "--strides", str(strides), "--body-state-rate", str(rate),
                        "--compression", compression, "--bag", "run")
    bag = printed_bag(output)
    assert bag == tmp_path / "run"
    run = read_run(bag)
    assert set(run.counts) >= {*GAIT_TOPICS, "/rosout", topics.DIAGNOSTICS}
    assert {f.path for f in run.metadata.files} == {"run_0.mcap"}
    check_complete(run, strides, rate)
    check_types_and_qos(run)
    check_against_reference(run, strides)
    check_against_collector(run, collector)
    chunks = read_bag_summary(bag).compressions
    assert chunks == (compression,)


def recorder_counts(output: str) -> tuple[dict[str, int], int, int]:
    """Per-topic counts, sequence gaps and DDS losses from the recorder's exit summary."""
    counts = {m[1]: int(m[2]) for m in re.finditer(r"pronk_recorder: +(/\S+): (\d+) \(", output)}
    totals = re.search(r"sequence gaps (\d+), DDS lost (\d+)", output)
    assert totals, output
    return counts, int(totals[1]), int(totals[2])


@pytest.mark.ros
def test_full_speed_lockstep_run_loses_nothing(tmp_path: Path, ros_domain: int,
                                               collector_factory) -> None:
    """`pronk launch` records by default; a few hundred strides at 100 Hz, nothing lost."""
    strides, rate = 300, 100.0
    wait_for_a_fresh_graph(collector_factory({}))  # subscribes to nothing: not counted
    output = launch_cli(tmp_path, ros_domain, "--strides", str(strides),
                        "--body-state-rate", str(rate))
    bag = printed_bag(output)
    assert bag.parent == tmp_path / "bags"
    assert re.fullmatch(r"stiffness_low_20_\d{4}_\d\d_\d\d-\d\d_\d\d_\d\d", bag.name)
    run = read_run(bag)
    check_complete(run, strides, rate)
    counts, gaps, lost = recorder_counts(output)
    assert (gaps, lost) == (0, 0), output
    assert {t: counts[t] for t in run.counts} == run.counts
    assert f"pronk_sim: {strides} strides" in output
    print(f"lockstep {strides} strides at {rate:g} Hz: {sum(run.counts.values())} messages "
          f"recorded, {len(run.sample_grid(rate))} samples in "
          f"{run.counts[topics.BODY_STATE_BATCH]} BodyStateBatch, none lost")


@pytest.mark.ros
def test_a_lockstep_fall_reaches_the_summary_and_the_bag(tmp_path: Path, ros_domain: int) -> None:
    """A lockstep stride's events travel in one GaitEventBatch: its FALL still counts."""
    output = launch_cli(tmp_path, ros_domain, "--strides", "3", "--body-state-rate", "0",
                        "--param", "pronk_sim:initial_height:=0.06", "--bag", "fall")
    assert re.search(r"^falls: +1$", output, re.MULTILINE), output
    run = read_recorded_run(printed_bag(output))
    assert [(row.stride, row.failure) for row in run.strides] == [(0, "no_touchdown")]


@pytest.mark.ros
def test_sigkill_then_recover_keeps_a_gapless_prefix(tmp_path: Path, ros_processes,
                                                     collector_factory,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    rate = 100.0
    bag = tmp_path / "crashed"
    collector = collector_factory({topics.APEX: ApexState}, COLLECTOR_QOS)
    wait_for_a_fresh_graph(collector)
    recorder = ros_processes.start_module(
        "recorder", "pronk_ros.ros.recorder_node", "--ros-args", "-p", f"output:={bag}",
        "-p", "all:=true", "-p", "flush_interval:=0.2",
        "-p", f"expected_topics:={list(suite_topics(adapter=True))}")
    start_suite(ros_processes, "slip", 5000, listeners=4,  # controller, adapter, recorder, us
                sim_args=("-p", f"body_state_rate:={rate}"))
    seen_before = 40
    assert collector.wait_for(topics.APEX, seen_before, timeout=90)
    time.sleep(2.0)  # ten flush intervals: the first strides are surely on disk
    recorder.send(signal.SIGKILL)
    ros_processes.allow_abnormal_exit("recorder")
    assert recorder.wait(30) == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()

    code = pronk(["bag", "recover", str(bag)])
    assert code in (0, 3), capsys.readouterr()  # killed between or during a chunk write
    run = read_run(bag)
    apexes = [d.message.stride for d in run.anyreader[topics.APEX]]
    kept = len(apexes)
    assert apexes == list(range(kept)) and kept >= seen_before
    commands = [d.message.stride for d in run.anyreader[topics.LEG_COMMAND]]
    # As surely on disk as the apexes seen before the kill. With Fast DDS's 3 s heartbeat a
    # datagram the recorder's full socket dropped stalled that topic until it was sent again:
    # commands 0..1 kept of 40+ apexes in a loaded suite run. Reproduced with a 3 s heartbeat
    # (102 commands of 249 apexes, 10 datagrams dropped); with the loopback profile's 100 ms,
    # every apex's command was kept in 5 of 5 runs (850-6077 datagrams dropped, load 5-7).
    assert commands == list(range(len(commands))) and len(commands) >= seen_before - 1
    grid = run.sample_grid(rate)
    assert grid == list(range(grid[0], grid[0] + len(grid))) and grid[0] == 1
    events = [d.message.stride for d in run.anyreader[topics.GAIT_EVENT_BATCH]]
    assert sorted(events) == list(range(len(events)))
    print(f"SIGKILL after {seen_before}+ strides: recovered {sum(run.counts.values())} "
          f"messages, strides 0..{kept - 1} without a gap, commands 0..{len(commands) - 1}")
    # Later tests count /pronk/apex subscribers: outwait the killed recorder's DDS lease.
    started = time.monotonic()
    assert wait_until_gone(collector, "pronk_recorder", timeout=60)
    print(f"stale recorder endpoints gone after {time.monotonic() - started:.1f} s")


@pytest.mark.ros
def test_a_second_publisher_does_not_switch_gap_counting_off(tmp_path: Path, ros_processes,
                                                             collector_factory) -> None:
    """A stopped recorder with a short queue loses messages of one of two publishers: the
    gaps are counted per publisher (before, any second publisher switched the counting off)."""
    from diagnostic_msgs.msg import DiagnosticArray

    from tests.ros.test_faults import counters

    diagnostics = collector_factory({topics.DIAGNOSTICS: DiagnosticArray},
                                    topics.DIAGNOSTICS_QOS)
    recorder = ros_processes.start_module(
        "recorder", "pronk_ros.ros.recorder_node", "--ros-args", "-p",
        f"output:={tmp_path / 'gaps'}", "-p", f"topics:=['{topics.APEX}']",
        "-p", "queue_depth:=10")
    node = diagnostics.node
    real, second = (node.create_publisher(ApexState, topics.APEX, COLLECTOR_QOS)
                    for _ in range(2))
    key = f"recorded {topics.APEX}"

    def recorded() -> int:
        return counters(diagnostics.messages[topics.DIAGNOSTICS], "pronk_recorder").get(key, 0)

    deadline = time.monotonic() + 60
    while recorded() < 10 and time.monotonic() < deadline:
        if real.get_subscription_count() and second.get_subscription_count():
            for publisher in (real, second):  # one of each until both streams are recorded
                publisher.publish(ApexState(stride=1, height=0.2, speed=1.6))
        time.sleep(1.0)
    before = recorded()
    assert before >= 10, recorder.output
    recorder.send(signal.SIGSTOP)
    try:
        for stride in range(200):  # far more than the recorder's queue of 10 holds
            real.publish(ApexState(stride=stride, height=0.2, speed=1.6))
        second.publish(ApexState(stride=7, height=0.2, speed=1.6))
        time.sleep(1.0)
    finally:
        recorder.send(signal.SIGCONT)
    time.sleep(3.0)
    recorder.stop()
    counts, gaps, lost = recorder_counts(recorder.output)
    print(f"two publishers, recorder stopped: {counts[topics.APEX]} recorded, {gaps} counted "
          f"as sequence gaps, {lost} DDS lost, of {before + 201}")
    assert gaps > 100, recorder.output
    assert counts[topics.APEX] + gaps == before + 201, recorder.output


# -- the functional parts ---------------------------------------------------------------------
def test_the_recorder_runs_off_the_critical_path() -> None:
    """SCHED_BATCH for the recorder's thread and the threads it starts after (DDS's)."""
    code = ("import os, threading\n"
            "from pronk_ros.ros.recorder_node import off_the_critical_path\n"
            "off_the_critical_path()\n"
            "seen = []\n"
            "thread = threading.Thread(target=lambda: seen.append(os.sched_getscheduler(0)))\n"
            "thread.start(); thread.join()\n"
            "print(os.sched_getscheduler(0) == seen[0] == os.SCHED_BATCH)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=True)
    assert done.stdout.strip() == "True", done.stderr


def test_selection_like_ros2_bag_record() -> None:
    listed = TopicSelection(topics=("pronk/apex", "/_hidden"))
    assert listed.topics == ("/pronk/apex", "/_hidden")
    assert listed.selects("/pronk/apex") and listed.selects("/_hidden")
    assert not listed.selects("/pronk/leg_command")
    every = TopicSelection(all=True, exclude=r"^/pronk/body")
    assert every.selects("/rosout") and not every.selects("/pronk/body_state")
    assert not every.selects("/ns/_private/topic")
    assert TopicSelection(all=True, include_hidden=True).selects("/ns/_private/topic")
    pattern = TopicSelection(regex=r"stiff|apex", exclude="apex")
    assert pattern.selects("/pronk/stiffness") and not pattern.selects("/pronk/apex")
    assert TopicSelection(topics=("/pronk/apex",), exclude="apex").selects("/pronk/apex")
    with pytest.raises(PronkError, match="nothing to record"):
        TopicSelection()
    with pytest.raises(PronkError, match="invalid regex"):
        TopicSelection(regex="(")


def test_qos_adapts_to_every_publisher() -> None:
    reliable = QosProfile(reliability="reliable", durability="volatile")
    latched = QosProfile(reliability="reliable", durability="transient_local")
    best_effort = QosProfile(reliability="best_effort", durability="transient_local")
    qos = subscription_qos([latched], 1000)
    assert (qos.reliability, qos.durability, qos.history, qos.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, HistoryPolicy.KEEP_LAST,
        1000)
    qos = subscription_qos([latched, reliable], 10)
    assert (qos.reliability, qos.durability) == (ReliabilityPolicy.RELIABLE,
                                                 DurabilityPolicy.VOLATILE)
    qos = subscription_qos([latched, best_effort], 10)
    assert (qos.reliability, qos.durability) == (ReliabilityPolicy.BEST_EFFORT,
                                                 DurabilityPolicy.TRANSIENT_LOCAL)
    with pytest.raises(ValueError):
        subscription_qos([], 10)


def test_type_hash_only_when_publishers_agree() -> None:
    apex = type_hash("pronk_msgs/msg/ApexState")
    command = type_hash("pronk_msgs/msg/LegCommand")
    assert agreed_type_hash([apex, apex]) == apex
    assert agreed_type_hash([apex, command]) == ""
    assert agreed_type_hash([]) == ""
    assert agreed_type_hash(["RIHS01_" + "0" * 3]) == ""


def test_bag_names_and_launch_spec() -> None:
    from datetime import UTC, datetime

    assert timestamped_name("nominal", datetime(2025, 3, 4, 5, 6, 7, tzinfo=UTC)) == \
        "nominal_2025_03_04-05_06_07"
    spec = recorder_spec(Path("/tmp/x"), adapter=False, compression="zstd")
    assert spec.parameters["expected_topics"] == list(suite_topics(adapter=False))
    assert topics.STIFFNESS not in suite_topics(adapter=False)
    assert "expected_topics:=['/pronk/apex'," in " ".join(spec.argv())
