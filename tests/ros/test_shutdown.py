"""Stopping a run: Ctrl-C ends the bag on a complete stride; every node answers SIGTERM at once.

Real launches and nodes over DDS; the bag is read back by rosbags (`read_run`).
"""

from __future__ import annotations

import json
import re
import signal
import sys
import time
from pathlib import Path
from xml.etree import ElementTree

import pytest
from pronk_msgs.msg import ApexState, LegCommand
from rclpy.duration import Duration

from pronk_ros.core.states import Apex
from pronk_ros.ros import topics
from pronk_ros.ros.environment import loopback_profile_file
from pronk_ros.ros.launch import LaunchSummary, write_published_counts
from pronk_ros.ros.processes import ManagedProcess
from pronk_ros.ros.recorder_node import suite_topics
from tests.harness import start_launch
from tests.ros.test_launch import read_until
from tests.ros.test_node_suite import start_suite
from tests.ros.test_recorder_node import read_run, recorder_counts, wait_for_a_fresh_graph

pytestmark = pytest.mark.ros


def test_ctrl_c_ends_the_bag_on_a_complete_stride(tmp_path: Path, ros_domain: int,
                                                  collector_factory) -> None:
    """Before: the controller and adapter were stopped first; the simulator ran on its
    fallback command meanwhile (33 extra strides in one run), the bag ended on apexes
    nobody answered. Then (5 of 10 runs at load 7-10) the bag lacked the tail of a topic,
    "bag lost: none": the simulator's wait for its readers' acknowledgements gave up after
    2 s, each came only with a writer's heartbeat (every 3 s), and a datagram the recorder's
    full socket buffer had dropped was never sent again once the simulator was gone."""
    bag = tmp_path / "interrupted"
    # Not on /pronk/apex: the simulator counts its readers there to start the run.
    collector = collector_factory({topics.LEG_COMMAND: LegCommand})
    launcher = start_launch(ros_domain, "--param", "pronk_sim:plant:=slip", "--strides",
                            "100000", "--bag", str(bag), cwd=str(tmp_path))
    lines: list[str] = []
    read_until(launcher, r"plant, scenario", lines)
    assert collector.wait_for(topics.LEG_COMMAND, 20, timeout=120), "".join(lines)
    launcher.send_signal(signal.SIGINT)
    rest, _ = launcher.communicate(timeout=180)
    output = "".join(lines) + rest
    assert launcher.returncode == 130, output
    assert "Traceback" not in output and "FATAL" not in output, output
    stops = re.findall(r"process: +(\w+): returncode (\S+) \((.*)\)", output)
    assert stops[0] == ("pronk_sim", "0", "SIGINT"), output  # the simulator first
    assert stops[-1][0] == "pronk_recorder", output  # the recorder last
    assert all(code == "0" and how == "SIGINT" for _, code, how in stops), output
    run = read_run(bag)
    apexes = [d.message.stride for d in run.anyreader[topics.APEX]]
    last = apexes[-1]
    assert last > 3 and apexes == list(range(last + 1)), output
    commands = [d.message.stride for d in run.anyreader[topics.LEG_COMMAND]]
    estimates = [d.message.stride for d in run.anyreader[topics.STIFFNESS]]
    assert commands == apexes, output  # every apex is answered, the last one too
    assert estimates == list(range(1, last + 1))
    body = {d.message.stride for d in run.anyreader[topics.BODY_STATE_BATCH]}
    assert max(body) == last - 1, output  # no stride starts after the last apex
    _, gaps, lost = recorder_counts(output)
    assert (gaps, lost) == (0, 0), output
    assert "missing at the end" not in output, output
    print(f"Ctrl-C after {last} strides: {len(apexes)} apexes, {len(commands)} commands, "
          f"{len(estimates)} estimates in the bag")


def recorder_with_three_apexes(ros_processes, collector_factory, bag: Path, counts: Path,
                               complete_timeout: float):
    """A recorder of /pronk/apex told of its publishers' counts by ``counts``, which has
    acknowledged three apexes (strides 0-2) of a publisher in this process."""
    recorder = ros_processes.start_module(
        "recorder", "pronk_ros.ros.recorder_node", "--ros-args", "-p", f"output:={bag}",
        "-p", f"topics:=['{topics.APEX}']", "-p", f"published_counts:={counts}",
        "-p", f"complete_timeout:={complete_timeout}")
    publisher = collector_factory({}).node.create_publisher(ApexState, topics.APEX,
                                                            topics.GAIT_QOS)
    deadline = time.monotonic() + 60
    while not publisher.get_subscription_count() and time.monotonic() < deadline:
        time.sleep(0.05)
    for stride in range(3):
        publisher.publish(ApexState(stride=stride, height=0.2, speed=1.6))
    assert publisher.wait_for_all_acked(Duration(seconds=30)), recorder.output
    return recorder


def test_the_recorder_waits_for_each_topics_last_message_and_names_those_it_never_got(
        tmp_path: Path, ros_processes, collector_factory) -> None:
    """A launch tells the stopping recorder what its publishers published: it takes messages
    until it has each topic's last one; one it never gets is named and fails it (exit 1)."""
    counts = tmp_path / "published.json"
    recorder = recorder_with_three_apexes(ros_processes, collector_factory, tmp_path / "short",
                                          counts, 1.0)
    counts.write_text(json.dumps({topics.APEX: 4, "/not/recorded": 9}))  # one never sent
    ros_processes.allow_abnormal_exit("recorder")
    recorder.send(signal.SIGINT)
    assert recorder.wait(30) == 1, recorder.output
    assert ("the bag lacks the last messages of /pronk/apex (recorded up to 3 of 4)"
            in recorder.output), recorder.output
    assert "sequence gaps 0, DDS lost 0, missing at the end 1" in recorder.output


@pytest.mark.parametrize("second", [signal.SIGINT, signal.SIGTERM])
def test_a_second_signal_ends_the_recorders_wait_for_the_last_messages(
        tmp_path: Path, ros_processes, collector_factory, second: signal.Signals) -> None:
    """Ctrl-C twice: the recorder stops waiting for what is still on its way, now, and leaves a
    readable bag. Before: it waited on for ``complete_timeout`` (here 300 s)."""
    counts, bag = tmp_path / "published.json", tmp_path / "hurried"
    recorder = recorder_with_three_apexes(ros_processes, collector_factory, bag, counts, 300.0)
    counts.write_text(json.dumps({topics.APEX: 1000}))  # never all sent
    ros_processes.allow_abnormal_exit("recorder")
    recorder.send(signal.SIGINT)
    assert recorder.wait_for_output("a second Ctrl-C", timeout=60), recorder.output
    recorder.send(second)
    assert recorder.wait(120) == 1, recorder.output
    assert ("the bag lacks the last messages of /pronk/apex (recorded up to 3 of 1000)"
            in recorder.output), recorder.output
    assert [d.message.stride for d in read_run(bag).anyreader[topics.APEX]] == [0, 1, 2]


def test_the_launch_passes_on_what_one_node_alone_published(tmp_path: Path) -> None:
    sim, controller = (ManagedProcess(name, [sys.executable, "-c", f"print({line!r})"], {})
                       for name, line in [
                           ("pronk_sim", "pronk_sim: published /diagnostics 3, /pronk/apex 6"),
                           ("pronk_controller", "pronk_controller: published /diagnostics 7, "
                                                "/pronk/leg_command 6")])
    for process in (sim, controller):
        process.wait(30)
        process.stop()  # the output read to its end
    counts = tmp_path / "counts.json"
    write_published_counts(counts, [sim, controller])
    assert json.loads(counts.read_text()) == {"/pronk/apex": 6, "/pronk/leg_command": 6}
    summary = LaunchSummary(strides=6, bag_loss=(0, 0), bag_unrecorded=2)
    assert not summary.ok
    assert "bag lost:         MESSAGES (sequence gaps 0, DDS lost 0, missing at the end 2)" \
        in summary.text(Apex(0.2, 1.6))


def test_a_node_stopped_as_it_starts_still_says_what_it_published(ros_processes) -> None:
    """The CI failure at 07df93f: a controller respawned as the run ended got the launch's
    SIGINT while it still imported or built itself (its warm-up solve) and logged no
    ``published`` line, so the launch's output did not say what it published. The SIGINT is
    sent before the process can have built its node: it waits, blocked, until then."""
    controller = ros_processes.start_module(
        "pronk_controller", "pronk_ros.ros.controller_node", "--ros-args", "-p",
        "scenario:=stiffness_low_20", defer_sigint=True)
    controller.send(signal.SIGINT)
    assert controller.wait(60) == 0, controller.output
    controller.stop()  # the output read to its end
    assert "pronk_controller: published nothing (stopped before it started)" in (
        controller.output.splitlines()), controller.output


def test_every_writer_heartbeats_well_within_a_second() -> None:
    """Acknowledgements and repairs wait for a heartbeat (Fast DDS's default period: 3 s)."""
    root = ElementTree.parse(loopback_profile_file()).getroot()
    (period,) = (e for e in root.iter() if e.tag.endswith("heartbeatPeriod"))
    seconds, nanoseconds = (int(child.text or "0") for child in period)
    assert seconds == 0 and 0 < nanoseconds <= 200_000_000


def test_every_node_answers_sigterm_at_once(tmp_path: Path, ros_processes,
                                            collector_factory) -> None:
    """The simulator, stopped (SIGINT), waits for a reader that never acknowledges (a SIGSTOPped
    recorder, ACK_TIMEOUT): SIGTERM must end that wait within seconds, cleanly; the controller
    and the adapter answer it at once too. Before: rclpy's handler shut the context down inside
    wait_for_all_acked (a FATAL timer traceback), or the wait ran on (5 s).

    The lockstep run is endless, so the recorder is stopped mid-run and the simulator published
    after it, whatever the machine's speed (a 20-stride run had ended before the recorder was
    stopped when the collector lagged under load, and the SIGTERM met a simulator past its wait,
    in its exit: -15)."""
    collector = collector_factory({topics.APEX: ApexState})
    wait_for_a_fresh_graph(collector)  # a stale reader would start the run without the recorder
    recorder = ros_processes.start_module(
        "recorder", "pronk_ros.ros.recorder_node", "--ros-args", "-p",
        f"output:={tmp_path / 'stalled'}", "-p", "all:=true",
        "-p", f"expected_topics:={list(suite_topics(adapter=True))}")
    start_suite(ros_processes, "slip", 100_000, listeners=4)
    controller, adapter, sim = ros_processes.processes[1:]
    assert collector.wait_for(topics.APEX, 3, timeout=120), sim.output
    recorder.send(signal.SIGSTOP)
    try:
        seen = len(collector.messages[topics.APEX])
        assert collector.wait_for(topics.APEX, seen + 3, timeout=60), sim.output
        sim.send(signal.SIGINT)  # it stops the run, then waits ACK_TIMEOUT for the recorder
        assert sim.wait_for_output("to acknowledge", timeout=60), sim.output  # within it
        for node in (sim, controller, adapter):
            started = time.monotonic()
            node.send(signal.SIGTERM)
            code = node.wait(10)
            took = time.monotonic() - started
            assert code == 0 and took < 3.0, (node.name, code, took, node.output)
            assert "Traceback" not in node.output, node.output
            print(f"{node.name}: exit 0 {took:.2f} s after SIGTERM")
    finally:
        recorder.send(signal.SIGCONT)


def test_sigusr1_prints_where_a_node_is_and_it_keeps_running(ros_processes) -> None:
    """The ladder's rung before SIGKILL: a node that did not stop says where it hangs."""
    adapter = ros_processes.start_module("adapter", "pronk_ros.ros.adapter_node")
    assert adapter.wait_for_output("adapting k_hat", timeout=60), adapter.output
    adapter.send(signal.SIGUSR1)
    deadline = time.monotonic() + 10.0
    while "spin_node" not in adapter.output and time.monotonic() < deadline:
        time.sleep(0.05)
    assert "Current thread" in adapter.output and "spin_node" in adapter.output, adapter.output
    assert adapter.running()  # stopped cleanly by the harness at teardown
