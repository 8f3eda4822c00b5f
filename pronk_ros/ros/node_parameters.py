"""Declared, validated node parameters: descriptors with ranges, live-change vetoes.

A node's parameters are either fields of its `Scenario` (same name, e.g. ``target_height``;
`with_scenario_values` applies them) or fields of its own typed settings dataclass
(`settings_from`); no node reads a parameter out of a string-keyed dict after start-up.
Read-only parameters are refused live (rclpy enforces the descriptor); an accepted live change
of an operationally dangerous one is logged as a warning, which the bag keeps in /rosout next
to the change itself in /parameter_events.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, TypeVar

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from pronk_ros.core.errors import PronkError
from pronk_ros.core.scenario import Scenario, load_scenario

Settings = TypeVar("Settings")
MAP_CHANGE = "the map changes under the adapted k_hat"
NEW_TARGET = "a new target: the robot is steered to it from the next stride"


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
    danger: str = ""  # what an accepted live change does to a running robot (logged)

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
        for name, value in changes.items():
            if by_name[name].danger:
                node.get_logger().warning(f"event: parameter {name} changed to {value!r} "
                                          f"mid-run: {by_name[name].danger}")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(validate)
    return values


def refuse_sim_time(node: Node, reason: str) -> None:
    """Refuse ``use_sim_time`` = true, at start (PronkError) and live (vetoed); ``reason`` says
    why it would wedge the node."""
    problem = f"use_sim_time must stay false: {reason}"
    if node.get_parameter("use_sim_time").value:
        raise PronkError(f"invalid parameter: {problem}")

    def veto(parameters: list[Parameter]) -> SetParametersResult:
        if any(p.name == "use_sim_time" and p.value is True for p in parameters):
            return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(veto)


def map_specs(scenario: Scenario) -> list[Spec]:
    """The controller's approximate map and target: Scenario fields of the same names."""
    return [
        Spec("map_stiffness_error", scenario.map_stiffness_error, "initial map stiffness "
             "k_hat relative to the plant's template, as a fraction (-0.2: 20 % low) [-]",
             -0.9, 5.0, danger="k_hat restarts from the new initial value"),
        Spec("map_damping_error", scenario.map_damping_error, "map damping b_hat relative to "
             "the plant's template, as a fraction [-]", -0.9, 5.0, danger=MAP_CHANGE),
        Spec("map_mass_error", scenario.map_mass_error, "map body mass m_hat relative to the "
             "plant's, as a fraction [-]", -0.9, 5.0, danger=MAP_CHANGE),
        Spec("variant", scenario.variant, "closed-form map variant", choices=("v0", "v1", "v3"),
             danger=MAP_CHANGE),
        Spec("map_output_bias", scenario.map_output_bias, "constant offset of every "
             "prediction as a fraction of the target apex [-]", -0.5, 0.5, danger=MAP_CHANGE),
        Spec("target_height", scenario.target_height, "target apex height z* [m]", 0.05, 1.0,
             danger=NEW_TARGET),
        Spec("target_speed", scenario.target_speed, "target apex forward speed [m/s]",
             0.05, 10.0, danger=NEW_TARGET),
    ]


def with_scenario_values(scenario: Scenario, values: Mapping[str, Any]) -> Scenario:
    """The scenario with the values of parameters that name its fields (others are ignored);
    InvalidParameterError (a PronkError) when the result is not a valid scenario."""
    names = {f.name for f in fields(Scenario)}
    return scenario.with_changes(**{k: v for k, v in values.items() if k in names})


def settings_from(settings: Settings, values: Mapping[str, Any]) -> Settings:
    """``settings`` (a dataclass) with the values of parameters that name its fields."""
    names = {f.name for f in fields(settings)}  # type: ignore[arg-type]
    return replace(settings, **{k: v for k, v in values.items() if k in names})  # type: ignore[type-var]


def declare_string_array(node: Node, name: str, description: str) -> list[str]:
    """Declare a read-only string-array parameter, empty unless set (a default [] would be
    bytes)."""
    value = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, ParameterDescriptor(
        name=name, description=description, read_only=True)).value
    return list(value or [])
