"""Node diagnostics over real DDS: every rejection counted, at most one /rosout line per second
per cause however fast the rejections come."""

from __future__ import annotations

import time

import pytest
from rcl_interfaces.msg import Log

from pronk_ros.ros.diagnostics import LOG_INTERVAL, NodeDiagnostics
from pronk_ros.ros.spin import OwnNode

FLOOD_RATE = 5000  # rejections per (simulated wall) second
SECONDS = 5


def lines_from(collector, name: str) -> list[str]:
    return [m.msg for m in collector.messages["/rosout"] if m.name == name]


@pytest.mark.ros
def test_a_flood_of_rejections_logs_once_per_second_per_cause(collector_factory) -> None:
    """Before: every rejected message logged a warning (9367 /rosout lines in one flood run)."""
    collector = collector_factory({"/rosout": Log})
    ticks = [0]
    with OwnNode("flooded_node") as own:
        diagnostics = NodeDiagnostics(own.node, now=lambda: ticks[0] / FLOOD_RATE)
        for ticks[0] in range(FLOOD_RATE * SECONDS):
            diagnostics.count("rejected_apex", "rejected ApexState 7: height is nan")
            if ticks[0] % 10 == 0:
                diagnostics.count("rejected_estimate", "rejected StiffnessEstimate 7: nan")
            diagnostics.count("solves")  # counted, never logged
        deadline = time.monotonic() + 20.0
        while (len(lines_from(collector, "flooded_node")) < 2 * SECONDS
               and time.monotonic() < deadline):
            own.spin_for(0.05)
        own.spin_for(0.5)  # nothing else is on its way
        status = {v.key: v.value for v in diagnostics.status().values}
    assert diagnostics.counts == {"rejected_apex": FLOOD_RATE * SECONDS,
                                  "rejected_estimate": FLOOD_RATE * SECONDS // 10,
                                  "solves": FLOOD_RATE * SECONDS}
    lines = lines_from(collector, "flooded_node")
    per_second = int(FLOOD_RATE * LOG_INTERVAL)
    apex = [line for line in lines if "rejected_apex" in line]
    assert apex[0] == "rejected ApexState 7: height is nan (rejected_apex: 1)"
    assert apex[1:] == [f"rejected ApexState 7: height is nan (rejected_apex: "
                        f"{n * per_second + 1}; {per_second - 1} more since the last line)"
                        for n in range(1, SECONDS)]
    assert len([line for line in lines if "rejected_estimate" in line]) == SECONDS
    assert len(lines) == 2 * SECONDS
    assert status["rejected_apex"] == str(FLOOD_RATE * SECONDS)
