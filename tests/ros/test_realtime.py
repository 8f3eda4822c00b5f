"""Real-time mode: paced by the wall clock; deadline misses are counted, never fatal."""

from __future__ import annotations

import re

import pytest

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


def test_overloaded_rate_factor_counts_misses_and_completes(ros_processes) -> None:
    """Commands that miss their deadline leave the robot open-loop; it may fall, and with
    on_fall=reset the run still completes every stride."""
    start_suite(ros_processes, "slip", 200, listeners=2,
                sim_args=("-p", "mode:=realtime", "-p", "rate_factor:=100.0",
                          "-p", "on_fall:=reset"))
    sim = ros_processes.processes[-1]
    assert sim.wait(120) == 0, sim.output
    assert "pronk_sim: 200 strides" in sim.output
    assert misses(sim.output) > 0, sim.output
