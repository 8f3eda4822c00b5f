"""pronk_controller: answers every ApexState with the dead-beat LegCommand on its own map.

With an adapter in the graph, the solve for apex n waits for the StiffnessEstimate of apex n
(bounded by ``estimate_timeout``, after which it proceeds on its last estimate and counts a
miss); when the adapter disappears it stops waiting and runs on its last estimate.
"""

from __future__ import annotations

import math
import sys
import time

from pronk_msgs.msg import ApexState, LegCommand, StiffnessEstimate
from rclpy.node import Node

from pronk_ros.core.closed_loop import command_bounds
from pronk_ros.core.deadbeat import DeadbeatController
from pronk_ros.core.errors import PronkError
from pronk_ros.ros import topics
from pronk_ros.ros.conversions import FRAME_ID, apex_from_msg, stiffness_from_msg
from pronk_ros.ros.diagnostics import NodeDiagnostics
from pronk_ros.ros.node_parameters import (
    Spec,
    declare_parameters,
    map_from_values,
    map_specs,
    scenario_parameter,
    target_from_values,
)
from pronk_ros.ros.spin import spin_node

POLL_PERIOD = 0.005  # s, wall clock: how often a waiting solve checks its timeout


class ControllerNode(Node):
    """Subscribes to ApexState and StiffnessEstimate, publishes LegCommand."""

    def __init__(self) -> None:
        super().__init__("pronk_controller")
        self.scenario = scenario_parameter(self)
        specs = map_specs(self.scenario) + [
            Spec("wait_for_estimate", self.scenario.adaptive, "lockstep: wait for the "
                 "adapter's estimate of each apex before solving"),
            Spec("estimate_timeout", 5.0, "longest wait for an estimate [s, wall clock]",
                 0.001, 60.0),
        ]
        self.values = declare_parameters(self, specs, on_change=self.values_changed)
        self.diagnostics = NodeDiagnostics(self)
        self.k_hat = self.values["map_stiffness"]
        self.controller = DeadbeatController(map_from_values(self.values, self.scenario),
                                             target_from_values(self.values),
                                             bounds=command_bounds(self.scenario))
        self.estimates: dict[int, float] = {}
        self.pending: ApexState | None = None
        self.pending_since = 0.0
        self.adapter_seen = False
        self.adapter_present = False
        self.adapter_responsive = True
        self.publisher = self.create_publisher(LegCommand, topics.LEG_COMMAND, topics.ANSWER_QOS)
        self.create_subscription(ApexState, topics.APEX, self.on_apex, topics.GAIT_QOS)
        self.create_subscription(StiffnessEstimate, topics.STIFFNESS, self.on_estimate,
                                 topics.RECENT_ANSWER_QOS)
        self.create_timer(POLL_PERIOD, self.check_timeout)

    def values_changed(self, changes: dict) -> str | None:
        merged = {**self.values, **changes}
        try:
            map_from_values(merged, self.scenario, self.k_hat)
            target = target_from_values(merged)
        except PronkError as exc:
            return str(exc)
        if "map_stiffness" in changes:
            self.k_hat = changes["map_stiffness"]
        self.values = merged
        self.controller.target = target
        self.get_logger().info(f"parameters changed: {changes}")
        return None

    def on_apex(self, message: ApexState) -> None:
        try:
            apex_from_msg(message)
        except PronkError as exc:
            self.diagnostics.count("rejected_apex", f"rejected ApexState {message.stride}: {exc}")
            return
        if self.pending is not None:
            self.diagnostics.count("missed_estimate", f"apex {message.stride} arrived before "
                                   f"apex {self.pending.stride} was answered")
            self.solve(self.pending, self.k_hat)
        self.pending, self.pending_since = message, time.monotonic()
        self.try_solve()

    def on_estimate(self, message: StiffnessEstimate) -> None:
        try:
            k = stiffness_from_msg(message)
        except PronkError as exc:
            self.diagnostics.count("rejected_estimate",
                                   f"rejected StiffnessEstimate {message.stride}: {exc}")
            return
        self.adapter_seen = True
        self.adapter_responsive = True
        self.estimates[message.stride] = k
        for old in [s for s in self.estimates if s < message.stride - 8]:
            del self.estimates[old]
        self.try_solve()

    def waiting_for_adapter(self) -> bool:
        """Lockstep waits while an adapter is expected: before it first appears and while it
        answers; not after it vanished from the graph or let an estimate time out (a killed
        process stays in the graph until its lease expires)."""
        if not self.values["wait_for_estimate"]:
            return False
        if self.count_publishers(topics.STIFFNESS) > 0:
            self.adapter_present = True
            return self.adapter_responsive
        if self.adapter_present:
            self.adapter_present = False
            self.diagnostics.count("adapter_lost", f"adapter gone: running on k_hat = "
                                   f"{self.k_hat:.6g} N/m")
        return not self.adapter_seen

    def try_solve(self) -> None:
        message = self.pending
        if message is None:
            return
        if message.stride in self.estimates:
            self.solve(message, self.estimates[message.stride])
        elif message.stride == 0 or not self.waiting_for_adapter():
            self.solve(message, self.k_hat)

    def check_timeout(self) -> None:
        if self.pending is None:
            return
        if not self.waiting_for_adapter():
            self.try_solve()
        elif time.monotonic() - self.pending_since > self.values["estimate_timeout"]:
            self.diagnostics.count("missed_estimate", f"no estimate for apex "
                                   f"{self.pending.stride} within "
                                   f"{self.values['estimate_timeout']} s: k_hat = "
                                   f"{self.k_hat:.6g} N/m; not waiting until it answers")
            self.adapter_responsive = False
            self.solve(self.pending, self.k_hat)

    def solve(self, message: ApexState, k_hat: float) -> None:
        self.pending = None
        self.k_hat = k_hat
        self.controller.return_map = map_from_values(self.values, self.scenario, k_hat)
        start = time.perf_counter()
        solution = self.controller.command(apex_from_msg(message))
        elapsed = time.perf_counter() - start
        predicted = solution.predicted_apex
        command = solution.command
        reply = LegCommand(stride=message.stride, touchdown_angle=command.angle,
                           touchdown_length=command.r_td, liftoff_length=command.r_lo,
                           hip_torque=command.torque,
                           input_set=self.controller.bounds.input_set,
                           predicted_height=predicted.height if predicted else math.nan,
                           predicted_speed=predicted.speed if predicted else math.nan,
                           map_stiffness=k_hat, feasible=solution.feasible,
                           residual=solution.residual, solve_time=elapsed)
        reply.header.stamp = message.header.stamp
        reply.header.frame_id = FRAME_ID
        self.publisher.publish(reply)
        self.diagnostics.count("solves")
        if not solution.feasible:
            self.diagnostics.count("not_deadbeat")
        worst = self.diagnostics.values.get("solve_time_max", 0.0)
        self.diagnostics.values["solve_time_max"] = max(worst, elapsed)
        self.diagnostics.values["solve_time_last"] = elapsed
        self.diagnostics.values["stiffness"] = k_hat

    def summary(self) -> str:
        return f"pronk_controller: {self.diagnostics.summary()}"


def main(args: list[str] | None = None) -> int:
    return spin_node(ControllerNode, "pronk_controller", args)


if __name__ == "__main__":
    sys.exit(main())
