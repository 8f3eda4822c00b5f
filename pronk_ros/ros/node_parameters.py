"""Declared, validated node parameters: descriptors with ranges, live-change vetoes."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from pronk_ros.core.approximate_map import ApproximateMap
from pronk_ros.core.errors import PronkError
from pronk_ros.core.parameters import SlipParams
from pronk_ros.core.scenario import Scenario, load_scenario
from pronk_ros.core.states import Apex


@dataclass(frozen=True)
class Spec:
    """One parameter: name, default, one-line description with its unit, and its valid values."""

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        descriptor = ParameterDescriptor(name=self.name, description=self.description,
                                         read_only=self.read_only)
        if self.choices:
            descriptor.additional_constraints = f"one of {', '.join(self.choices)}"
        if self.low is not None and self.high is not None:
            if isinstance(self.default, float):
                descriptor.floating_point_range = [
                    FloatingPointRange(from_value=float(self.low), to_value=float(self.high))]
            elif isinstance(self.default, int) and not isinstance(self.default, bool):
                descriptor.integer_range = [
                    IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)]
        return descriptor

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is invalid for this parameter, or None."""
        if isinstance(value, float) and not math.isfinite(value):
            return f"{self.name} must be finite, got {value!r}"
        if self.choices and value not in self.choices:
            return f"{self.name} must be one of {self.choices}, got {value!r}"
        if self.low is not None and self.high is not None and not isinstance(value, (bool, str)):
            if not self.low <= value <= self.high:
                return f"{self.name} must lie in [{self.low}, {self.high}], got {value!r}"
        return None


def scenario_parameter(node: Node) -> Scenario:
    """Declare the read-only ``scenario`` parameter and load it (defaults of the others)."""
    name = node.declare_parameter(
        "scenario", "stiffness_low_20",
        ParameterDescriptor(description="scenario name (pronk_ros/scenarios) or YAML path "
                                        "providing the defaults of the other parameters",
                            read_only=True)).value
    return load_scenario(name)


def declare_parameters(node: Node, specs: Sequence[Spec],
                       on_change: Callable[[dict[str, Any]], str | None] | None = None
                       ) -> dict[str, Any]:
    """Declare ``specs`` (overrides from --ros-args apply), validate them, veto bad live changes.

    Returns the initial values. Raises PronkError naming the first invalid override.
    ``on_change`` gets accepted live changes and may veto them by returning a reason.
    """
    by_name = {spec.name: spec for spec in specs}
    values = {}
    for spec in specs:
        value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
        problem = spec.problem(value)
        if problem is not None:
            raise PronkError(f"invalid parameter: {problem}")
        values[spec.name] = value

    def validate(parameters: list[Parameter]) -> SetParametersResult:
        changes = {}
        for parameter in parameters:
            spec = by_name.get(parameter.name)
            if spec is None:
                continue
            problem = spec.problem(parameter.value)
            if problem is not None:
                return SetParametersResult(successful=False, reason=problem)
            changes[parameter.name] = parameter.value
        if changes and on_change is not None:
            veto = on_change(changes)
            if veto is not None:
                return SetParametersResult(successful=False, reason=veto)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(validate)
    return values


def map_specs(scenario: Scenario) -> list[Spec]:
    """The approximate map and target, shared by the controller and the adapter."""
    params = scenario.map_params()
    return [
        Spec("map_stiffness", params.stiffness, "initial template stiffness k_hat of the "
             "map [N/m]", 1.0, 1e6),
        Spec("map_damping", params.damping, "template damping b_hat of the map [N s/m]",
             0.0, 1e4),
        Spec("map_mass", params.mass, "body mass m_hat of the map [kg]", 0.1, 1000.0),
        Spec("variant", scenario.variant, "closed-form map variant", choices=("v0", "v1", "v3")),
        Spec("map_output_bias", scenario.map_output_bias, "constant offset of every "
             "prediction as a fraction of the target apex [-]", -0.5, 0.5),
        Spec("target_height", scenario.target_height, "target apex height z* [m]", 0.05, 1.0),
        Spec("target_speed", scenario.target_speed, "target apex forward speed [m/s]",
             0.05, 10.0),
    ]


def map_from_values(values: dict[str, Any], scenario: Scenario,
                    stiffness: float | None = None) -> ApproximateMap:
    """The map the parameter values describe, optionally with another stiffness [N/m]."""
    base = scenario.map_params()
    params = SlipParams(mass=values["map_mass"],
                        stiffness=values["map_stiffness"] if stiffness is None else stiffness,
                        damping=values["map_damping"], rest_length=base.rest_length,
                        gravity=base.gravity)
    return ApproximateMap(params, values["variant"]).with_output_bias(
        values["map_output_bias"], target_from_values(values))


def target_from_values(values: dict[str, Any]) -> Apex:
    return Apex(values["target_height"], values["target_speed"])
