"""pronk_controller: answers every ApexState with the dead-beat LegCommand of its scenario's map.

With an adapter in the graph, the solve for apex n waits for the StiffnessEstimate of apex n
(bounded by ``estimate_timeout``, after which it proceeds on its last estimate and counts a
miss); when the adapter disappears it stops waiting and runs on its last estimate. Both waits
are events, never polls: the timeout is a one-shot timer armed by the apex, and the adapter's
presence is the count of matched StiffnessEstimate writers its matched events keep.

It answers only the next apex of its run and takes only estimates of that run's apexes within
the adapter's projection band (`run_identity`). A restarted controller resumes from the last
estimate the adapter published: they are transient local, so the adapter's recent estimates
reach a new reader when it matches, oldest first. Its first apex therefore waits (bounded by
``estimate_timeout``) for that history, and for ``HISTORY_SETTLE`` without a further estimate,
then is answered with the latest one.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

from builtin_interfaces.msg import Time
from pronk_msgs.msg import LegCommand, StiffnessEstimate
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import QoSSubscriptionMatchedInfo, SubscriptionEventCallbacks

from pronk_ros.core.errors import PronkError
from pronk_ros.core.exchange import ApexSample, ControllerStep
from pronk_ros.core.states import Command
from pronk_ros.messages.conversions import command_msg, estimate_from_msg
from pronk_ros.ros import topics
from pronk_ros.ros.diagnostics import NodeDiagnostics
from pronk_ros.ros.envelope import apex_subscription, screened_subscription
from pronk_ros.ros.node_parameters import (
    Spec,
    declare_parameters,
    map_specs,
    scenario_parameter,
    settings_from,
    with_scenario_values,
)
from pronk_ros.ros.run_identity import RunFollower
from pronk_ros.ros.spin import SuiteNode, spin_node

HISTORY_SETTLE = 0.1  # s, wall clock: a restart's estimate history has all arrived after this

@dataclass(frozen=True)
class ControllerSettings:
    """The controller's own parameters (its map and target are the scenario's)."""

    wait_for_estimate: bool = True  # lockstep: wait for the adapter's estimate of each apex
    estimate_timeout: float = 5.0  # longest wait for an estimate [s, wall clock]


class ControllerNode(SuiteNode):
    """Subscribes to ApexState and StiffnessEstimate, publishes LegCommand."""

    def __init__(self) -> None:
        super().__init__("pronk_controller")
        scenario = scenario_parameter(self)
        defaults = ControllerSettings(wait_for_estimate=scenario.adaptive)
        specs = map_specs(scenario) + [
            Spec("wait_for_estimate", defaults.wait_for_estimate, "lockstep: wait for the "
                 "adapter's estimate of each apex before solving"),
            Spec("estimate_timeout", defaults.estimate_timeout, "longest wait for an estimate "
                 "[s, wall clock]", 0.001, 60.0),
        ]
        values = declare_parameters(self, specs, on_change=self.values_changed)
        self.step = ControllerStep(with_scenario_values(scenario, values))
        self.settings = settings_from(defaults, values)
        self.diagnostics = NodeDiagnostics(self)
        self.k_hat = self.step.initial_stiffness
        self.output_bias = self.step.initial_output_bias
        self.warm_up()
        self.warm: Command | None = None
        self.answered = -1  # the stride of the last apex answered
        self.run = RunFollower()
        # stride -> (k_hat, the output bias when the adapter moved it: law "mit2"; else None,
        # the estimate's run_id and stamp)
        self.estimates: dict[int, tuple[float, float | None, int, Time]] = {}
        self.pending: tuple[ApexSample, Time] | None = None
        self.adapter_seen = False
        self.adapter_present = False
        self.adapter_responsive = True
        self.adapter_writers = 0  # StiffnessEstimate writers matched with this node
        self.publisher = self.create_publisher(LegCommand, topics.LEG_COMMAND, topics.ANSWER_QOS)
        # Screened on their envelopes: another run's messages are rejected undecoded.
        apex_subscription(self, self.run, self.diagnostics, self.on_apex)
        screened_subscription(
            self, StiffnessEstimate, topics.STIFFNESS, self.on_estimate,
            topics.RECENT_ANSWER_QOS,
            lambda m: self.run.answer_problem(m.run_id, m.stride, m.stamp),
            lambda problem: self.diagnostics.count("rejected_estimate", problem),
            event_callbacks=SubscriptionEventCallbacks(matched=self.on_adapter_matched))
        self.timeout = self.estimate_timer()
        self.settle = self.create_timer(HISTORY_SETTLE, self.on_history_settled,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.settle.cancel()

    def warm_up(self) -> None:
        """Solve the scenario's initial apex once, before the ApexState reader exists: the
        first solve loads the compiled kernels and lazy imports (over 5 s under load, which cost
        a lockstep run its first stride), and the simulator starts the run only once this
        reader is matched. The answer is dropped; the map it built is the one apex 0 uses."""
        start = time.perf_counter()
        try:
            self.step.answer(ApexSample(0, self.step.scenario.initial), self.k_hat, None,
                             self.output_bias)
        except Exception as exc:  # noqa: BLE001  (the first apex reports a failing solve)
            self.get_logger().warning(f"warm-up solve failed: {type(exc).__name__}: {exc}")
        self.get_logger().info(f"ready: warm-up solve {time.perf_counter() - start:.3g} s")

    def estimate_timer(self):
        """The one-shot estimate timeout, stopped until an apex arms it. Wall time, whatever the
        node's clock: a lockstep run's /clock stands still while the simulator waits for this
        node, so a timeout on simulated time would never fire."""
        timer = self.create_timer(self.settings.estimate_timeout, self.on_timeout,
                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
        timer.cancel()
        return timer

    def values_changed(self, changes: dict) -> str | None:
        try:
            step = ControllerStep(with_scenario_values(self.step.scenario, changes))
            settings = settings_from(self.settings, changes)
        except PronkError as exc:
            return str(exc)
        if "map_stiffness_error" in changes:
            self.k_hat = step.initial_stiffness
        if "map_output_bias" in changes:
            self.output_bias = step.initial_output_bias
        self.step, self.settings = step, settings
        if "estimate_timeout" in changes:
            armed = not self.timeout.is_canceled()
            self.destroy_timer(self.timeout)
            self.timeout = self.estimate_timer()
            if armed:
                self.timeout.reset()
        self.get_logger().info(f"parameters changed: {changes}")
        if "wait_for_estimate" in changes:
            self.try_solve()
        return None

    def on_apex(self, sample: ApexSample, stamp: Time, new_run: bool) -> None:
        if new_run:
            self.follow(self.run.run_id)
        if self.pending is not None:
            self.diagnostics.count("missed_estimate", f"apex {sample.stride} arrived before "
                                   f"apex {self.pending[0].stride} was answered")
            self.solve(self.k_hat)
        self.pending = (sample, stamp)
        self.timeout.reset()
        self.try_solve()

    def follow(self, run_id: int) -> None:
        """Serve run ``run_id`` from now on, resuming from its latest estimate if one came."""
        self.estimates = {n: e for n, e in self.estimates.items() if e[2] == run_id}
        self.adapter_seen = bool(self.estimates)  # another run's (stale) answers do not count
        if self.estimates:
            self.k_hat, output_bias, _, _ = self.estimates[max(self.estimates)]
            if output_bias is not None:
                self.output_bias = output_bias
            self.get_logger().info(f"resuming run {run_id} from its estimate of stride "
                                   f"{max(self.estimates)}: k_hat = {self.k_hat:.6g} N/m")

    def on_estimate(self, message: StiffnessEstimate) -> None:
        try:
            estimate = estimate_from_msg(message)
        except PronkError as exc:
            self.diagnostics.count("rejected_estimate",
                                   f"rejected StiffnessEstimate {message.stride}: {exc}")
            return
        low, high = (b * self.step.initial_stiffness for b in self.step.scenario.adapter.band)
        problem = self.run.answer_problem(message.run_id, estimate.stride, message.header.stamp)
        if problem is None and not low <= estimate.stiffness <= high:
            problem = (f"k_hat = {estimate.stiffness:.6g} N/m is outside the adapter's band "
                       f"[{low:.6g}, {high:.6g}] N/m")
        if problem is not None:
            self.diagnostics.count("rejected_estimate",
                                   f"rejected StiffnessEstimate {message.stride}: {problem}")
            return
        self.adapter_seen = True
        self.adapter_responsive = True
        update = estimate.update
        moved = update.output_bias != update.previous_output_bias
        self.estimates[estimate.stride] = (update.stiffness,
                                           update.output_bias if moved else None,
                                           message.run_id, message.header.stamp)
        for old in [s for s in self.estimates if s < estimate.stride - 8]:
            del self.estimates[old]
        self.try_solve()

    def waiting_for_adapter(self) -> bool:
        """Lockstep waits while an adapter is expected: before it first appears and while it
        answers; not after it vanished from the graph or let an estimate time out (a killed
        process stays in the graph until its lease expires)."""
        if not self.settings.wait_for_estimate:
            return False
        if self.adapter_writers > 0:
            self.adapter_present = True
            return self.adapter_responsive
        if self.adapter_present:
            self.adapter_present = False
            self.diagnostics.count("adapter_lost", f"adapter gone: running on k_hat = "
                                   f"{self.k_hat:.6g} N/m")
        return not self.adapter_seen

    def try_solve(self) -> None:
        if self.pending is None:
            return
        stride = self.pending[0].stride
        if stride in self.estimates:
            k_hat, output_bias, run_id, stamp = self.estimates[stride]
            if problem := self.run.answer_problem(run_id, stride, stamp):
                del self.estimates[stride]
                self.diagnostics.count("rejected_estimate",
                                       f"rejected StiffnessEstimate {stride}: {problem}")
            else:
                self.solve(k_hat, output_bias)
                return
        history = any(s <= stride for s in self.estimates)
        if self.answered < 0 < stride and (history or self.waiting_for_adapter()):
            # A restart: the adapter's history answers, not an estimate of this apex. Its
            # samples can come before its writer's matched event (then no adapter is counted).
            if history:
                self.settle.reset()
            return
        # The estimate of apex n needs this node's answer to apex n - 1: without one (a
        # missed answer) there is none to wait for.
        if stride == 0 or stride - 1 != self.answered or not self.waiting_for_adapter():
            self.solve(self.k_hat)

    def on_history_settled(self) -> None:
        """Answer a restart's first apex with the latest estimate of the adapter's history."""
        self.settle.cancel()
        if self.pending is None or self.answered >= 0:
            return
        latest = max(s for s in self.estimates if s <= self.pending[0].stride)
        k_hat, output_bias, _, _ = self.estimates[latest]
        self.get_logger().info(f"resuming from the estimate of stride {latest}: "
                               f"k_hat = {k_hat:.6g} N/m")
        self.solve(k_hat, output_bias)

    def on_adapter_matched(self, info: QoSSubscriptionMatchedInfo) -> None:
        self.adapter_writers = info.current_count
        self.try_solve()  # an adapter gone: the pending apex waits no longer

    def on_timeout(self) -> None:
        self.timeout.cancel()
        if self.pending is not None and self.waiting_for_adapter():
            self.diagnostics.count("missed_estimate", f"no estimate for apex "
                                   f"{self.pending[0].stride} within "
                                   f"{self.settings.estimate_timeout} s: k_hat = "
                                   f"{self.k_hat:.6g} N/m; not waiting until it answers")
            self.adapter_responsive = False
            self.solve(self.k_hat)

    def solve(self, k_hat: float, output_bias: float | None = None) -> None:
        """Answer the pending apex on the map with ``k_hat`` [N/m] and ``output_bias`` (default:
        the last one, the scenario's unless the two-parameter law moved it)."""
        assert self.pending is not None
        (sample, stamp), self.pending = self.pending, None
        self.timeout.cancel()
        self.settle.cancel()
        self.k_hat = k_hat
        if output_bias is not None:
            self.output_bias = output_bias
        start = time.perf_counter()
        try:
            answer = self.step.answer(sample, k_hat, self.warm, self.output_bias)
        except Exception as exc:  # noqa: BLE001  (one apex must never kill the node)
            self.diagnostics.count("rejected_apex", f"apex {sample.stride}: the solve failed: "
                                   f"{type(exc).__name__}: {exc}")
            return
        elapsed = time.perf_counter() - start
        self.warm = answer.command
        message = command_msg(answer, stamp, self.step.scenario.input_set, elapsed)
        message.run_id = self.run.run_id or 0
        self.publisher.publish(message)
        self.answered = sample.stride
        self.diagnostics.count("solves")
        if not answer.solution.feasible:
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
