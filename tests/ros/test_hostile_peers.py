"""A hostile peer on the run's domain: fake apexes, hijacked commands, estimates off the band,
and a parameter client that would wedge the run. Each is rejected and counted; the run goes on.

The test plays the other side of the node under test with real messages over DDS; every fake
differs from the real message in one way (run identity, stride, stamp, value), so what the node
answers (or applies) shows whether it was fooled.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import time

import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from pronk_msgs.msg import ApexState, LegCommand, StiffnessEstimate
from rcl_interfaces.msg import Log

from pronk_ros.core.closed_loop import plant_stride
from pronk_ros.core.scenario import load_scenario
from pronk_ros.messages.conversions import time_msg
from pronk_ros.ros import topics
from pronk_ros.ros.environment import ros_environment
from pronk_ros.ros.graph import wait_for_matched
from tests.ros.test_faults import counters

pytestmark = pytest.mark.ros

COMMON = ("--ros-args", "-p", "scenario:=stiffness_low_20")
RUN = 4242  # the run identity the test plays


def apex(stride: int, stamp: float, run_id: int = RUN) -> ApexState:
    message = ApexState(stride=stride, run_id=run_id, height=0.195 + 0.002 * stride, speed=1.6)
    message.header.stamp = time_msg(stamp)
    return message


def estimate(stride: int, stiffness: float, stamp: float, run_id: int = RUN) -> StiffnessEstimate:
    message = StiffnessEstimate(stride=stride, run_id=run_id, stiffness=stiffness,
                                previous_stiffness=stiffness, accepted=True)
    message.header.stamp = time_msg(stamp)
    return message


def latest_counters(diagnostics, node: str, wanted: dict[str, int], timeout: float) -> dict:
    """The node's counters once they reach ``wanted`` (or what they were at the timeout)."""
    deadline = time.monotonic() + timeout
    while True:
        got = counters(diagnostics.messages[topics.DIAGNOSTICS], node)
        if all(got.get(k, 0) >= v for k, v in wanted.items()) or time.monotonic() > deadline:
            return got
        time.sleep(0.2)


def test_the_controller_answers_only_its_run_and_takes_only_banded_estimates(
        ros_processes, collector_factory) -> None:
    strides, period = 6, 0.35
    collector = collector_factory({topics.LEG_COMMAND: LegCommand})
    diagnostics = collector_factory({topics.DIAGNOSTICS: DiagnosticArray},
                                    topics.DIAGNOSTICS_QOS)
    controller = ros_processes.start_module("controller", "pronk_ros.ros.controller_node",
                                            *COMMON, "-p", "wait_for_estimate:=true")
    node = collector.node
    apexes = node.create_publisher(ApexState, topics.APEX, topics.GAIT_QOS)
    estimates = node.create_publisher(StiffnessEstimate, topics.STIFFNESS, topics.ANSWER_QOS)
    assert wait_for_matched(apexes, 1, timeout=60), controller.output
    assert wait_for_matched(estimates, 1, timeout=60), controller.output
    commands = collector.messages[topics.LEG_COMMAND]
    for n in range(strides):
        t = 1.0 + n * period
        if n:
            for fake in (apex(n, t, RUN + 1),  # another run
                         apex(n + 1, t),  # skips a stride
                         apex(n, t - period - 0.1),  # before the previous apex
                         apex(n, t - period + 20.0)):  # far in the future
                apexes.publish(fake)
        apexes.publish(apex(n, t))
        if n:
            for fake in (estimate(n, 1e12, t), estimate(n, 1e-3, t),  # off the band
                         estimate(n, 12000.0, t, RUN + 1),  # another run
                         estimate(n, 12000.0, t - 0.01)):  # not its apex's stamp
                estimates.publish(fake)
            estimates.publish(estimate(n, 12000.0 + n, t))
        deadline = time.monotonic() + 60
        while not any(m.stride == n for m in commands) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert any(m.stride == n for m in commands), controller.output
    time.sleep(0.5)  # anything still on its way would be a second answer
    assert [m.stride for m in commands] == list(range(strides))
    assert all(m.run_id == RUN for m in commands)
    assert all(m.header.stamp == time_msg(1.0 + m.stride * period) for m in commands)
    initial = load_scenario("stiffness_low_20").map_params().stiffness
    assert [m.map_stiffness for m in commands] == [initial] + [12000.0 + n
                                                               for n in range(1, strides)]
    fakes = 4 * (strides - 1)
    got = latest_counters(diagnostics, "pronk_controller",
                          {"rejected_apex": fakes, "rejected_estimate": 3 * (strides - 1)}, 10)
    assert got.get("rejected_apex") == fakes, got
    # The stale-stamp estimate is caught on arrival, or when its apex comes (then overwritten).
    assert 3 * (strides - 1) <= got.get("rejected_estimate", 0) <= fakes, got


def test_the_simulator_applies_no_hijacked_command(ros_processes, collector_factory) -> None:
    strides, timeout = 3, 3.0
    scenario = load_scenario("stiffness_low_20").with_changes(plant="slip")
    collector = collector_factory({topics.APEX: ApexState})
    sim = ros_processes.start_module(
        "sim", "pronk_ros.ros.sim_node", *COMMON, "-p", "plant:=slip", "-p",
        f"strides:={strides}", "-p", "subscribers:=1", "-p", "body_state_rate:=0.0", "-p",
        f"command_timeout:={timeout}")
    node = collector.node
    hijacker = node.create_publisher(LegCommand, topics.LEG_COMMAND, topics.ANSWER_QOS)
    received = collector.messages[topics.APEX]
    hostile = 0
    for n in range(strides):
        assert collector.wait_for(topics.APEX, n + 1, timeout=60), sim.output
        real = received[n]
        assert real.stride == n and real.run_id != 0
        for run_id, stride, stamp in ((real.run_id + 1, n, real.header.stamp),  # another run
                                      (real.run_id, n, Time(sec=999)),  # not the apex's stamp
                                      (real.run_id, n + 1, real.header.stamp)):  # ahead
            command = LegCommand(stride=stride, run_id=run_id, touchdown_angle=0.45,
                                 touchdown_length=0.15, liftoff_length=0.2,
                                 map_stiffness=9600.0, predicted_height=math.nan,
                                 predicted_speed=math.nan)
            command.header.stamp = stamp
            hijacker.publish(command)
            hostile += 1
    assert sim.wait(120) == 0, sim.output
    assert collector.wait_for(topics.APEX, strides + 1, timeout=10)
    assert {m.run_id for m in received} == {received[0].run_id}
    # Every stride ran on the fallback (the previous command), none on a hijacked one.
    expected, command = scenario.initial, scenario.fallback_command()
    for message in received[1:]:
        expected = plant_stride(scenario, expected, command, message.stride - 1).next_apex
        assert message.height == pytest.approx(expected.height, abs=1e-9)
        assert message.speed == pytest.approx(expected.speed, abs=1e-9)
    assert f"missed_command={strides}" in sim.output
    assert f"rejected_command={hostile}" in sim.output, sim.output


def cli(domain: int, *argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pronk_ros.cli", *argv],
                          env=ros_environment(domain_id=domain), capture_output=True, text=True,
                          timeout=120)


def test_a_parameter_client_cannot_wedge_the_run(ros_processes, collector_factory,
                                                 ros_domain) -> None:
    collector = collector_factory({topics.APEX: ApexState, "/rosout": Log})
    ros_processes.start_module("controller", "pronk_ros.ros.controller_node", *COMMON,
                               "-p", "wait_for_estimate:=false")
    sim = ros_processes.start_module(
        "sim", "pronk_ros.ros.sim_node", *COMMON, "-p", "plant:=slip", "-p", "strides:=100000",
        "-p", "subscribers:=2", "-p", "body_state_rate:=0.0", "-p", "mode:=realtime",
        "-p", "rate_factor:=2.0", "-p", "on_fall:=reset")
    apexes = collector.messages[topics.APEX]
    assert collector.wait_for(topics.APEX, 3, timeout=120), sim.output

    wedge = cli(ros_domain, "param", "set", "/pronk_sim", "use_sim_time", "true",
                "--timeout", "30")
    assert wedge.returncode == 1, wedge
    assert "use_sim_time must stay false: the simulator is the source of /clock" in (
        wedge.stdout + wedge.stderr)
    fixed = cli(ros_domain, "param", "set", "/pronk_sim", "plant", "slimpod", "--timeout", "30")
    assert fixed.returncode == 1 and "read-only" in fixed.stdout + fixed.stderr, fixed
    # The controller's timeout timer is on the wall clock: sim time cannot stop it.
    assert cli(ros_domain, "param", "set", "/pronk_controller", "use_sim_time", "true",
               "--timeout", "30").returncode == 0
    target = cli(ros_domain, "param", "set", "/pronk_controller", "target_height", "0.2",
                 "--timeout", "30")
    assert target.returncode == 0, target
    seen = len(apexes)
    assert collector.wait_for(topics.APEX, seen + 10, timeout=60), "the run stopped"
    events = [m.msg for m in collector.messages["/rosout"] if m.msg.startswith("event:")]
    assert any(re.match(r"event: parameter target_height changed to 0\.2 mid-run: a new "
                        "target", line) for line in events), events


def test_use_sim_time_at_start_is_refused_with_one_line(ros_processes) -> None:
    sim = ros_processes.start_module("sim", "pronk_ros.ros.sim_node", *COMMON,
                                     "-p", "use_sim_time:=true")
    ros_processes.allow_abnormal_exit("sim")
    assert sim.wait(60) == 1, sim.output
    assert ("pronk_sim: error: invalid parameter: use_sim_time must stay false: the simulator "
            "is the source of /clock") in sim.output
    assert "Traceback" not in sim.output


#: A reader of /pronk/apex outside the run (default partition), started before it: prints once
#: it is matched with the simulator's writer, then counts what it gets until stopped.
OUTSIDE_READER = """
import time
import rclpy
from pronk_msgs.msg import ApexState
from pronk_ros.ros import topics
from pronk_ros.ros.environment import enforce_localhost
enforce_localhost()
rclpy.init()
node = rclpy.create_node("outside_reader")
reader = node.create_subscription(ApexState, topics.APEX, lambda _: None, topics.GAIT_QOS)
print("subscribed", flush=True)
while reader.get_publisher_count() < 1:
    rclpy.spin_once(node, timeout_sec=0.05)
print("matched the simulator", flush=True)
try:
    rclpy.spin(node)
except KeyboardInterrupt:  # the test's stop
    pass
"""


def test_a_reader_outside_the_run_does_not_start_the_simulator_before_the_runs_own(
        ros_processes, collector_factory) -> None:
    strides = 3
    outsider = ros_processes.start("outsider", [sys.executable, "-c", OUTSIDE_READER])
    assert outsider.wait_for_output("subscribed", timeout=60), outsider.output
    sim = ros_processes.start_module(
        "sim", "pronk_ros.ros.sim_node", *COMMON, "-p", "plant:=slip", "-p",
        f"strides:={strides}", "-p", "subscribers:=1", "-p", "body_state_rate:=0.0", "-p",
        "command_timeout:=0.5", "-p", "subscriber_nodes:=['test_collector']")
    assert outsider.wait_for_output("matched the simulator", timeout=60), outsider.output
    # Matched with the outsider alone, the simulator waits for the run's reader (before: it
    # started at once, and apex 0 was gone before the run's reader subscribed).
    time.sleep(1.0)
    collector = collector_factory({topics.APEX: ApexState})  # the run's reader, started last
    assert collector.wait_for(topics.APEX, strides + 1, timeout=60), sim.output
    assert [m.stride for m in collector.messages[topics.APEX]] == list(range(strides + 1))
    assert sim.wait(60) == 0, sim.output
    assert "missed_startup" not in sim.output, sim.output
