"""pronk_adapter: turns each apex's prediction error into a new map stiffness estimate.

For apex n+1 it needs apex n and the command answering it (which carries the prediction and the
k_hat_n it was solved with), so the node keeps no estimate of its own: a restarted adapter
resumes from the controller's latest k_hat as soon as it has seen one stride.
"""

from __future__ import annotations

import sys

from pronk_msgs.msg import ApexState, LegCommand, StiffnessEstimate
from rclpy.node import Node

from pronk_ros.core.errors import PronkError
from pronk_ros.core.stiffness_adapter import LAWS, AdapterSettings, updated_stiffness
from pronk_ros.ros import topics
from pronk_ros.ros.conversions import (
    apex_from_msg,
    command_from_msg,
    estimate_msg,
    predicted_apex_from_msg,
)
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

HISTORY = 8  # strides of apexes and commands kept for late or reordered messages


class AdapterNode(Node):
    """Subscribes to apexes and commands, publishes StiffnessEstimate once per stride."""

    def __init__(self) -> None:
        super().__init__("pronk_adapter")
        self.scenario = scenario_parameter(self)
        settings = self.scenario.adapter
        specs = map_specs(self.scenario) + [
            Spec("enabled", self.scenario.adaptive, "adapt k_hat (false: publish nothing)"),
            Spec("law", settings.law, "update rule", choices=LAWS),
            Spec("gain", settings.gain, "MIT-rule gain gamma [-]", 0.0, 2.5),
            Spec("literal_gain", settings.literal_gain, "gain K_e of the seed's literal rule "
                 "[N/m per m^2]", 0.0, 1e7),
            Spec("band_low", settings.band[0], "lowest k_hat relative to map_stiffness [-]",
                 0.01, 0.99),
            Spec("band_high", settings.band[1], "highest k_hat relative to map_stiffness [-]",
                 1.01, 100.0),
        ]
        self.values = declare_parameters(self, specs, on_change=self.values_changed)
        self.diagnostics = NodeDiagnostics(self)
        self.apexes: dict[int, ApexState] = {}
        self.commands: dict[int, LegCommand] = {}
        self.published: set[int] = set()
        self.publisher = self.create_publisher(StiffnessEstimate, topics.STIFFNESS,
                                               topics.ANSWER_QOS)
        self.create_subscription(ApexState, topics.APEX, self.on_apex, topics.GAIT_QOS)
        self.create_subscription(LegCommand, topics.LEG_COMMAND, self.on_command,
                                 topics.RECENT_ANSWER_QOS)
        self.get_logger().info(f"adapting k_hat with the {self.values['law']} law, "
                               f"gain {self.values['gain']}")

    def values_changed(self, changes: dict) -> str | None:
        merged = {**self.values, **changes}
        try:
            self.settings_from(merged)
            map_from_values(merged, self.scenario)
        except PronkError as exc:
            return str(exc)
        self.values = merged
        return None

    def settings_from(self, values: dict) -> AdapterSettings:
        return AdapterSettings(law=values["law"], gain=values["gain"],
                               literal_gain=values["literal_gain"],
                               band=(values["band_low"], values["band_high"]),
                               max_relative_error=self.scenario.adapter.max_relative_error)

    def on_apex(self, message: ApexState) -> None:
        try:
            apex_from_msg(message)
        except PronkError as exc:
            self.diagnostics.count("rejected_apex", f"rejected ApexState {message.stride}: {exc}")
            return
        self.apexes[message.stride] = message
        self.try_update(message.stride)

    def on_command(self, message: LegCommand) -> None:
        try:
            command_from_msg(message)
            predicted_apex_from_msg(message)
        except PronkError as exc:
            self.diagnostics.count("rejected_command",
                                   f"rejected LegCommand {message.stride}: {exc}")
            return
        self.commands[message.stride] = message
        self.try_update(message.stride + 1)

    def try_update(self, stride: int) -> None:
        """Publish the estimate for apex ``stride`` once its inputs have all arrived."""
        if not self.values["enabled"] or stride in self.published:
            return
        measured = self.apexes.get(stride)
        previous = self.apexes.get(stride - 1)
        command = self.commands.get(stride - 1)
        if measured is None or previous is None or command is None:
            return
        approximate_map = map_from_values(self.values, self.scenario, command.map_stiffness)
        update = updated_stiffness(approximate_map, apex_from_msg(previous),
                                   command_from_msg(command), predicted_apex_from_msg(command),
                                   apex_from_msg(measured), target_from_values(self.values),
                                   self.values["map_stiffness"], self.settings_from(self.values))
        if not update.accepted:
            self.diagnostics.count("rejected_error", f"stride {stride}: {update.reason}")
        self.publisher.publish(estimate_msg(update, stride, measured.header.stamp,
                                            self.values["gain"]))
        self.diagnostics.count("updates")
        self.diagnostics.values["stiffness"] = update.stiffness
        self.published.add(stride)
        for old in [s for s in self.apexes if s < stride - HISTORY]:
            del self.apexes[old]
        for old in [s for s in self.commands if s < stride - HISTORY]:
            del self.commands[old]
        self.published = {s for s in self.published if s >= stride - HISTORY}


    def summary(self) -> str:
        return f"pronk_adapter: {self.diagnostics.summary()}"


def main(args: list[str] | None = None) -> int:
    return spin_node(AdapterNode, "pronk_adapter", args)


if __name__ == "__main__":
    sys.exit(main())
