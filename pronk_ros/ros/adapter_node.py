"""pronk_adapter: turns each apex's prediction error into a new map estimate (k_hat; with the
law mit2, ours, also the output bias).

For apex n+1 it needs apex n and the command answering it, which carries the prediction, the
k_hat_n it was solved with and the prediction's sensitivity to k_hat: the node has no map of its
own and keeps no estimate, so a restarted adapter resumes from the controller's latest k_hat as
soon as it has seen one stride. Its target and band reference are its scenario's.
"""

from __future__ import annotations

import sys
from dataclasses import replace

from builtin_interfaces.msg import Time
from pronk_msgs.msg import LegCommand, StiffnessEstimate

from pronk_ros.core.errors import PronkError
from pronk_ros.core.exchange import AdapterStep, ApexSample, CommandAnswer
from pronk_ros.core.stiffness_adapter import LAWS, AdapterSettings
from pronk_ros.messages.conversions import command_answer_from_msg, estimate_msg
from pronk_ros.ros import topics
from pronk_ros.ros.diagnostics import NodeDiagnostics
from pronk_ros.ros.envelope import apex_subscription, screened_subscription
from pronk_ros.ros.node_parameters import Spec, declare_parameters, scenario_parameter
from pronk_ros.ros.run_identity import RunFollower
from pronk_ros.ros.spin import SuiteNode, spin_node

HISTORY = 8  # strides of apexes and commands kept for late or reordered messages


def adapter_settings(settings: AdapterSettings, values: dict) -> AdapterSettings:
    """The settings with the node's law parameters (``band_low``/``band_high`` the band)."""
    band = (values.get("band_low", settings.band[0]), values.get("band_high", settings.band[1]))
    names = ("law", "gain", "literal_gain", "max_step", "bias_limit")
    return replace(settings, band=band, **{k: values[k] for k in names if k in values})


class AdapterNode(SuiteNode):
    """Subscribes to apexes and commands, publishes StiffnessEstimate once per stride."""

    def __init__(self) -> None:
        super().__init__("pronk_adapter")
        scenario = scenario_parameter(self)
        settings = scenario.adapter
        specs = [
            Spec("enabled", scenario.adaptive, "adapt k_hat (false: publish nothing)",
                 danger="true/false: the controller takes / no longer gets estimates"),
            Spec("law", settings.law, "update rule", choices=LAWS),
            Spec("gain", settings.gain, "MIT-rule gain gamma [-]", 0.0, 2.5),
            Spec("literal_gain", settings.literal_gain, "gain K_e of the seed's literal rule "
                 "[N/m per m^2]", 0.0, 1e7),
            Spec("band_low", settings.band[0], "lowest k_hat relative to the map's initial "
                 "stiffness [-]", 0.01, 0.99),
            Spec("band_high", settings.band[1], "highest k_hat relative to the map's initial "
                 "stiffness [-]", 1.01, 100.0),
            Spec("max_step", settings.max_step, "law mit2: largest step per stride of k_hat / "
                 "k_hat_0 and of the output bias [-]", 1e-6, 1.0),
            Spec("bias_limit", settings.bias_limit, "law mit2: largest |output bias| as a "
                 "fraction of the target apex [-]", 0.0, 0.49),
        ]
        values = declare_parameters(self, specs, on_change=self.values_changed)
        self.enabled: bool = values["enabled"]
        self.step = AdapterStep.of(scenario, adapter_settings(settings, values))
        self.diagnostics = NodeDiagnostics(self)
        self.apexes: dict[int, tuple[ApexSample, Time]] = {}
        self.commands: dict[int, CommandAnswer] = {}
        self.origins: dict[int, tuple[int, Time]] = {}  # each command's run_id and stamp
        self.run = RunFollower()
        self.published: set[int] = set()
        self.publisher = self.create_publisher(StiffnessEstimate, topics.STIFFNESS,
                                               topics.ANSWER_QOS)
        # Screened on their envelopes: another run's messages are rejected undecoded.
        apex_subscription(self, self.run, self.diagnostics, self.on_apex)
        # Every command, as deep as the apexes: the adapter is outside the stride loop when the
        # controller stops waiting for it, and a short history then drops commands it lags on.
        screened_subscription(
            self, LegCommand, topics.LEG_COMMAND, self.on_command,
            topics.ANSWER_QOS, lambda m: self.run.answer_problem(m.run_id, m.stride, m.stamp),
            lambda problem: self.diagnostics.count("rejected_command", problem))
        self.get_logger().info(f"adapting {self.adapted()} with the {self.step.settings.law} "
                               f"law, gain {self.step.settings.gain}")

    def adapted(self) -> str:
        return "k_hat and the output bias" if self.step.settings.law == "mit2" else "k_hat"

    def values_changed(self, changes: dict) -> str | None:
        try:
            settings = adapter_settings(self.step.settings, changes)
        except PronkError as exc:
            return str(exc)
        self.step = replace(self.step, settings=settings)
        self.enabled = changes.get("enabled", self.enabled)
        return None

    def on_apex(self, sample: ApexSample, stamp: Time, _new_run: bool) -> None:
        self.apexes[sample.stride] = (sample, stamp)
        self.try_update(sample.stride)

    def on_command(self, message: LegCommand) -> None:
        try:
            answer = command_answer_from_msg(message)
        except PronkError as exc:
            self.diagnostics.count("rejected_command",
                                   f"rejected LegCommand {message.stride}: {exc}")
            return
        if problem := self.run.answer_problem(message.run_id, answer.stride,
                                              message.header.stamp):
            self.diagnostics.count("rejected_command",
                                   f"rejected LegCommand {message.stride}: {problem}")
            return
        self.commands[answer.stride] = answer
        self.origins[answer.stride] = (message.run_id, message.header.stamp)
        self.try_update(answer.stride + 1)

    def try_update(self, stride: int) -> None:
        """Publish the estimate for apex ``stride`` once its inputs have all arrived."""
        if not self.enabled or stride in self.published:
            return
        measured = self.apexes.get(stride)
        previous = self.apexes.get(stride - 1)
        command = self.commands.get(stride - 1)
        if measured is None or previous is None or command is None:
            return
        if problem := self.run.answer_problem(self.origins[stride - 1][0], stride - 1,
                                              self.origins[stride - 1][1]):
            del self.commands[stride - 1]
            self.diagnostics.count("rejected_command", f"rejected LegCommand {stride - 1}: "
                                   f"{problem}")
            return
        (sample, stamp), (before, _) = measured, previous
        try:
            estimate = self.step.answer(command, before.apex, sample.apex)
        except Exception as exc:  # noqa: BLE001  (one stride must never kill the node)
            self.diagnostics.count("rejected_error", f"stride {stride}: the update failed: "
                                   f"{type(exc).__name__}: {exc}")
            self.published.add(stride)
            return
        if not estimate.update.accepted:
            self.diagnostics.count("rejected_error", f"stride {stride}: {estimate.update.reason}")
        message = estimate_msg(estimate, stamp, self.step.settings.gain)
        message.run_id = self.run.run_id or 0
        self.publisher.publish(message)
        self.diagnostics.count("updates")
        self.diagnostics.values["stiffness"] = estimate.stiffness
        self.published.add(stride)
        for old in [s for s in self.apexes if s < stride - HISTORY]:
            del self.apexes[old]
        for old in [s for s in self.commands if s < stride - HISTORY]:
            del self.commands[old], self.origins[old]
        self.published = {s for s in self.published if s >= stride - HISTORY}

    def summary(self) -> str:
        return f"pronk_adapter: {self.diagnostics.summary()}"


def main(args: list[str] | None = None) -> int:
    return spin_node(AdapterNode, "pronk_adapter", args)


if __name__ == "__main__":
    sys.exit(main())
