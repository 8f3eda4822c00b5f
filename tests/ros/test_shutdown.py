"""Stopping a run: Ctrl-C ends the bag on a complete stride; every node answers SIGTERM at once.

Real launches and nodes over DDS; the bag is read back by rosbags (`read_run`).
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pronk_msgs.msg import ApexState, LegCommand

from pronk_ros.ros import topics
from pronk_ros.ros.environment import ros_environment
from pronk_ros.ros.recorder_node import suite_topics
from tests.ros.test_launch import read_until
from tests.ros.test_node_suite import start_suite
from tests.ros.test_recorder_node import read_run, recorder_counts, wait_for_a_fresh_graph

pytestmark = pytest.mark.ros


def test_ctrl_c_ends_the_bag_on_a_complete_stride(tmp_path: Path, ros_domain: int,
                                                  collector_factory) -> None:
    """Before: the controller and adapter were stopped first; the simulator ran on its
    fallback command meanwhile (33 extra strides in one run), the bag ended on apexes
    nobody answered."""
    bag = tmp_path / "interrupted"
    # Not on /pronk/apex: the simulator counts its readers there to start the run.
    collector = collector_factory({topics.LEG_COMMAND: LegCommand})
    launcher = subprocess.Popen(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--param", "pronk_sim:plant:=slip",
         "--no-colour", "--domain-id", str(ros_domain), "--strides", "100000", "--bag",
         str(bag)],
        env=ros_environment(domain_id=ros_domain), stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, cwd=tmp_path)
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
    body = {d.message.stride for d in run.anyreader[topics.BODY_STATE]}
    assert max(body) == last - 1, output  # no stride starts after the last apex
    _, gaps, lost = recorder_counts(output)
    assert (gaps, lost) == (0, 0), output
    print(f"Ctrl-C after {last} strides: {len(apexes)} apexes, {len(commands)} commands, "
          f"{len(estimates)} estimates in the bag")


def test_every_node_answers_sigterm_at_once(tmp_path: Path, ros_processes,
                                            collector_factory) -> None:
    """The simulator waits at its end for a reader that never acknowledges (a SIGSTOPped
    recorder): SIGTERM must end it within seconds, cleanly. Before: rclpy's handler shut the
    context down inside wait_for_all_acked (a FATAL timer traceback), or the wait ran on (5 s)."""
    collector = collector_factory({topics.APEX: ApexState})
    wait_for_a_fresh_graph(collector)  # a stale reader would start the run without the recorder
    strides = 20
    recorder = ros_processes.start_module(
        "recorder", "pronk_ros.ros.recorder_node", "--ros-args", "-p",
        f"output:={tmp_path / 'stalled'}", "-p", "all:=true",
        "-p", f"expected_topics:={list(suite_topics(adapter=True))}")
    start_suite(ros_processes, "slip", strides, listeners=4)
    controller, adapter, sim = ros_processes.processes[1:]
    assert collector.wait_for(topics.APEX, 3, timeout=120), sim.output
    recorder.send(signal.SIGSTOP)
    try:
        assert collector.wait_for(topics.APEX, strides + 1, timeout=60), sim.output
        time.sleep(0.5)  # the simulator now waits for the stopped recorder's acknowledgements
        assert sim.running(), sim.output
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
