"""Faults: malformed messages are rejected without loss; dead nodes are survived and reported."""

from __future__ import annotations

import math
import re
import signal
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from pronk_msgs.msg import ApexState, LegCommand, StiffnessEstimate

from pronk_ros.core.closed_loop import run_closed_loop
from pronk_ros.core.scenario import load_scenario
from pronk_ros.ros import topics
from pronk_ros.ros.graph import wait_for_matched
from tests.harness import start_launch
from tests.ros.test_node_suite import start_suite

pytestmark = pytest.mark.ros


def counters(arrays: list[DiagnosticArray], node: str) -> dict[str, int]:
    """The latest integer counters a node reported on /diagnostics."""
    out: dict[str, int] = {}
    for array in arrays:
        for status in array.status:
            if status.name.endswith(node):
                out.update({v.key: int(v.value) for v in status.values if v.value.isdigit()})
    return out


def test_malformed_messages_are_rejected_counted_and_nothing_is_lost(
        ros_processes, collector_factory) -> None:
    strides = 12
    collector = collector_factory({topics.APEX: ApexState, topics.LEG_COMMAND: LegCommand,
                                   topics.STIFFNESS: StiffnessEstimate})
    diagnostics = collector_factory({topics.DIAGNOSTICS: DiagnosticArray},
                                    topics.DIAGNOSTICS_QOS)
    common = ("--ros-args", "-p", "scenario:=stiffness_low_20")
    ros_processes.start_module("controller", "pronk_ros.ros.controller_node", *common)
    ros_processes.start_module("adapter", "pronk_ros.ros.adapter_node", *common)
    node = collector.node
    bad_apex = node.create_publisher(ApexState, topics.APEX, topics.GAIT_QOS)
    bad_estimate = node.create_publisher(StiffnessEstimate, topics.STIFFNESS, topics.ANSWER_QOS)
    assert wait_for_matched(bad_apex, 3, timeout=60)
    assert wait_for_matched(bad_estimate, 2, timeout=60)
    bad_apex.publish(ApexState(stride=0, height=math.nan, speed=1.6))
    bad_apex.publish(ApexState(stride=0, height=1e308, speed=1.6))  # killed both nodes
    bad_estimate.publish(StiffnessEstimate(stride=1, stiffness=-5.0))
    bad_estimate.publish(StiffnessEstimate(stride=1, stiffness=1e12))
    from rclpy.duration import Duration

    assert bad_apex.wait_for_all_acked(Duration(seconds=10))
    assert bad_estimate.wait_for_all_acked(Duration(seconds=10))
    ros_processes.start_module("sim", "pronk_ros.ros.sim_node", *common, "-p", "plant:=slip",
                               "-p", f"strides:={strides}", "-p", "subscribers:=3",
                               "-p", "body_state_rate:=0.0")
    assert ros_processes.processes[-1].wait(120) == 0
    expected = run_closed_loop(load_scenario("stiffness_low_20").with_changes(
        plant="slip", strides=strides))
    collector.wait_for_strides({topics.LEG_COMMAND: [r.stride for r in expected.records]},
                               timeout=30)
    commands = {m.stride: m for m in collector.messages[topics.LEG_COMMAND]}
    for record in expected.records:
        assert commands[record.stride].touchdown_angle == pytest.approx(
            record.solution.command.angle, abs=1e-9)
        assert commands[record.stride].map_stiffness == pytest.approx(record.stiffness,
                                                                      abs=1e-9)
    rejected = {"pronk_controller": {"rejected_apex": 2, "rejected_estimate": 2},
                "pronk_adapter": {"rejected_apex": 2}}

    def reported() -> dict[str, dict[str, int]]:
        return {node: {key: counters(diagnostics.messages[topics.DIAGNOSTICS], node).get(key)
                       for key in keys} for node, keys in rejected.items()}
    diagnostics.wait_until(lambda: reported() == rejected, timeout=30,
                           what=f"the rejection counters {rejected} on /diagnostics",
                           context=lambda: f"latest: {reported()}")
    controller = ros_processes.processes[0]
    assert controller.wait_for_output("rejected StiffnessEstimate 1", timeout=30), \
        controller.output


def test_killed_adapter_is_survived_and_a_restarted_one_resumes(
        ros_processes, collector_factory) -> None:
    collector = collector_factory({topics.APEX: ApexState, topics.LEG_COMMAND: LegCommand,
                                   topics.STIFFNESS: StiffnessEstimate})
    start_suite(ros_processes, "slip", 2000, listeners=3,
                sim_args=("-p", "mode:=realtime", "-p", "rate_factor:=3.0",
                          "-p", "on_fall:=reset"),
                controller_args=("-p", "estimate_timeout:=0.01"))
    controller, adapter, sim = ros_processes.processes
    assert collector.wait_for(topics.STIFFNESS, 20, timeout=60)
    adapter.send(signal.SIGKILL)
    ros_processes.allow_abnormal_exit("adapter")
    killed_at = len(collector.messages[topics.APEX])
    assert collector.wait_for(topics.APEX, killed_at + 40, timeout=60), "the run stalled"
    assert (controller.wait_for_output("not waiting until it answers", timeout=10)
            or "adapter gone" in controller.output), controller.output
    restarted_at = max(m.stride for m in collector.messages[topics.APEX])
    restarted = ros_processes.start_module("adapter2", "pronk_ros.ros.adapter_node",
                                           "--ros-args", "-p", "scenario:=stiffness_low_20")

    def taken() -> int:
        """The restarted adapter's estimates the controller used for their own stride.
        Realtime: one that comes after the 10 ms estimate timeout is not used (a quiet
        fresh-clone run had only 6 of the new process's first 20 in time), so the test waits
        for 10 used ones instead of judging a fraction."""
        used = {m.stride: m.map_stiffness for m in list(collector.messages[topics.LEG_COMMAND])}
        return sum(used.get(m.stride) == m.stiffness
                   for m in list(collector.messages[topics.STIFFNESS]) if m.stride > restarted_at)
    collector.wait_until(lambda: taken() >= 10, timeout=120,
                         what="10 estimates of the restarted adapter used by the controller",
                         context=lambda: restarted.output + controller.output)
    assert sim.running(), sim.output


def test_a_restarted_controller_answers_with_the_latest_estimate_of_the_adapters_history(
        ros_processes, collector_factory) -> None:
    """Before: a restarted controller whose first apex came before the adapter's transient-local
    history answered at once with the scenario's k_hat (9600 N/m; seen in a loaded suite run).
    Here the history is offered only after the apex, so the answer must wait for it."""
    from pronk_ros.messages.conversions import time_msg

    run, stride, stamp = 77, 5, 3.0
    collector = collector_factory({topics.LEG_COMMAND: LegCommand})
    controller = ros_processes.start_module("controller", "pronk_ros.ros.controller_node",
                                            "--ros-args", "-p", "scenario:=stiffness_low_20",
                                            "-p", "wait_for_estimate:=true")
    node = collector.node
    apexes = node.create_publisher(ApexState, topics.APEX, topics.GAIT_QOS)
    assert wait_for_matched(apexes, 1, timeout=60), controller.output
    message = ApexState(stride=stride, run_id=run, height=0.2, speed=1.6)
    message.header.stamp = time_msg(stamp)
    apexes.publish(message)
    time.sleep(1.0)
    assert not collector.messages[topics.LEG_COMMAND], "answered before the adapter's history"
    history = node.create_publisher(StiffnessEstimate, topics.STIFFNESS, topics.ANSWER_QOS)
    stiffnesses = [11000.0, 11500.0, 12000.0, 12500.0]
    for n, k in enumerate(stiffnesses, start=1):
        estimate = StiffnessEstimate(stride=n, run_id=run, stiffness=k, previous_stiffness=k,
                                     accepted=True)
        estimate.header.stamp = time_msg(stamp - (stride - n) * 0.3)
        history.publish(estimate)
    assert collector.wait_for(topics.LEG_COMMAND, 1, timeout=30), controller.output
    answer = collector.messages[topics.LEG_COMMAND][0]
    assert (answer.stride, answer.map_stiffness) == (stride, stiffnesses[-1]), controller.output


def test_killed_controller_makes_the_simulator_fall_back(ros_processes,
                                                         collector_factory) -> None:
    collector = collector_factory({topics.LEG_COMMAND: LegCommand})
    start_suite(ros_processes, "slip", 150, listeners=1, adapter=False,
                sim_args=("-p", "mode:=realtime", "-p", "rate_factor:=8.0",
                          "-p", "on_fall:=reset"))
    controller, sim = ros_processes.processes
    assert collector.wait_for(topics.LEG_COMMAND, 5, timeout=120), sim.output  # was: 3 s
    controller.send(signal.SIGKILL)
    ros_processes.allow_abnormal_exit("controller")
    assert sim.wait(120) == 0, sim.output
    assert "applying the previous one" in sim.output
    misses = re.search(r"missed_deadline=(\d+)", sim.output)
    assert misses and int(misses.group(1)) > 10, sim.output


def test_launcher_reports_a_dead_node_and_stops_everything(ros_domain) -> None:
    launcher = start_launch(ros_domain, "--param", "pronk_sim:plant:=slip", "--mode",
                            "realtime", "--rate-factor", "4", "--strides", "2000",
                            "--no-respawn")
    lines = []
    pid = None
    assert launcher.stdout is not None
    for line in launcher.stdout:
        lines.append(line)
        match = re.search(r"pronk_controller \(pid (\d+)\)", line)
        if match:
            pid = int(match.group(1))
        if pid and "pronk_sim: " not in line and "plant, scenario" in line:
            break
    assert pid is not None, "".join(lines)
    time.sleep(1.0)
    import os

    os.kill(pid, signal.SIGKILL)
    rest, _ = launcher.communicate(timeout=60)
    output = "".join(lines) + rest
    assert launcher.returncode == 1, output
    assert "pronk_controller died" in output
    assert "died:             pronk_controller exited with -9" in output
    # Before: "returncode -9 (exited by itself)".
    assert "pronk_controller: returncode -9 (killed by SIGKILL, not by the launcher)" in output
    assert re.search(r"process: +pronk_sim: returncode 0 \(SIGINT\)", output), output
