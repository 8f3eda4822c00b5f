"""Real-time mode: paced by the wall clock; deadline misses are counted, never fatal."""

from __future__ import annotations

import os
import re
import signal
import time

import pytest
from pronk_msgs.msg import ApexState

from pronk_ros.ros import topics
from tests.harness import published
from tests.ros.test_node_suite import start_suite

pytestmark = pytest.mark.ros


def misses(output: str) -> int:
    found = re.search(r"missed_deadline=(\d+)", output)
    return int(found.group(1)) if found else 0


def test_rate_factor_one_meets_every_deadline(ros_processes) -> None:
    start_suite(ros_processes, "slip", 30, listeners=2,
                sim_args=("-p", "mode:=realtime", "-p", "rate_factor:=1.0"))
    sim = ros_processes.processes[-1]
    assert sim.wait(120) == 0, sim.output
    assert "pronk_sim: 30 strides" in sim.output
    assert misses(sim.output) == 0, sim.output


def test_a_stalled_controller_costs_deadlines_not_the_run(ros_processes,
                                                          collector_factory) -> None:
    """Commands that miss their deadline leave the robot open-loop; it may fall, and with
    on_fall=reset the run still completes every stride. The controller is frozen (SIGSTOP) for
    a second of wall time mid-run: a fast machine meets a 100x rate factor, a frozen node never."""
    collector = collector_factory({topics.APEX: ApexState})
    start_suite(ros_processes, "slip", 300, listeners=2,
                sim_args=("-p", "mode:=realtime", "-p", "rate_factor:=10.0",
                          "-p", "on_fall:=reset"))
    controller, sim = ros_processes.processes[0], ros_processes.processes[-1]
    assert collector.wait_for(topics.APEX, 5, timeout=60), sim.output
    os.kill(controller.pid, signal.SIGSTOP)
    try:
        time.sleep(1.0)
    finally:
        os.kill(controller.pid, signal.SIGCONT)
    assert sim.wait(120) == 0, sim.output
    assert "pronk_sim: 300 strides" in sim.output
    assert misses(sim.output) > 0, sim.output


def test_sim_time_is_monotonic_when_the_simulator_overruns(ros_processes,
                                                            collector_factory) -> None:
    """A frozen simulator (SIGSTOP) overruns its wall-clock schedule and slips its clock back to
    the apex to keep the controller's flight window: /clock must hold, never run backwards."""
    from rosgraph_msgs.msg import Clock

    collector = collector_factory({topics.APEX: ApexState, topics.CLOCK: Clock})
    start_suite(ros_processes, "slip", 40, listeners=3,
                sim_args=("-p", "mode:=realtime", "-p", "rate_factor:=1.0"))
    sim = ros_processes.processes[-1]
    assert collector.wait_for(topics.APEX, 5, timeout=60), sim.output
    for _ in range(3):
        os.kill(sim.pid, signal.SIGSTOP)
        try:
            time.sleep(0.4)
        finally:
            os.kill(sim.pid, signal.SIGCONT)
        time.sleep(0.7)
    assert sim.wait(120) == 0, sim.output
    overruns = re.search(r"sim_overrun=(\d+)", sim.output)
    assert overruns and int(overruns.group(1)) >= 1, sim.output
    clocks = published(sim.output, "pronk_sim")[topics.CLOCK]
    collector.wait_until(lambda: len(collector.messages[topics.CLOCK]) >= clocks, timeout=30,
                         what=f"the {clocks} /clock messages the simulator published")
    stamps = [m.clock.sec + 1e-9 * m.clock.nanosec for m in collector.messages[topics.CLOCK]]
    assert len(stamps) > 100
    backwards = [(a, b) for a, b in zip(stamps, stamps[1:], strict=False) if b < a]
    assert not backwards, f"/clock ran backwards {len(backwards)} times, e.g. {backwards[:3]}"
