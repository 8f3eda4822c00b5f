"""Decoding: a finite but absurd value is refused like NaN, with one line naming the field."""

from __future__ import annotations

import math

import pytest
from pronk_msgs.msg import ApexState, LegCommand, StiffnessEstimate

from pronk_ros.core.errors import InvalidStateError
from pronk_ros.messages.conversions import (
    apex_from_msg,
    command_answer_from_msg,
    estimate_from_msg,
)


def apex(**changes: float) -> ApexState:
    return ApexState(**{"stride": 3, "height": 0.195, "speed": 1.6, **changes})


def command(**changes: float) -> LegCommand:
    return LegCommand(**{"stride": 3, "touchdown_angle": 0.35, "touchdown_length": 0.17,
                         "liftoff_length": 0.17, "predicted_height": 0.195,
                         "predicted_speed": 1.6, "map_stiffness": 9600.0, **changes})


def test_sane_messages_decode() -> None:
    assert apex_from_msg(apex()).apex.height == 0.195
    assert command_answer_from_msg(command()).command.angle == 0.35
    assert estimate_from_msg(StiffnessEstimate(stride=4, stiffness=16856.0)).stiffness == 16856.0


@pytest.mark.parametrize("changes, fragment", [
    ({"height": 1e308}, "Apex.height must lie in [0, 10]"),
    ({"height": 11.0}, "Apex.height"),
    ({"speed": -1e300}, "Apex.speed"),
    ({"pitch": 7.0}, "Apex.pitch"),
    ({"pitch_rate": 1e6}, "Apex.pitch_rate"),
    ({"position": 1e12}, "Apex.position"),
    ({"height": math.nan}, "Apex.height must be a finite number"),
])
def test_absurd_apexes_are_refused(changes: dict, fragment: str) -> None:
    with pytest.raises(InvalidStateError, match=fragment.replace("[", r"\[")):
        apex_from_msg(apex(**changes))


@pytest.mark.parametrize("changes, fragment", [
    ({"touchdown_length": 1e308}, "Command.r_td"),
    ({"hip_torque": -1e9}, "Command.torque"),
    ({"predicted_height": 1e308}, "Apex.height"),
    ({"map_stiffness": 1e12}, "LegCommand.map_stiffness"),
])
def test_absurd_commands_are_refused(changes: dict, fragment: str) -> None:
    with pytest.raises(InvalidStateError, match=fragment):
        command_answer_from_msg(command(**changes))


@pytest.mark.parametrize("stiffness", [1e12, 1e308, 0.0, -5.0, math.inf])
def test_absurd_estimates_are_refused(stiffness: float) -> None:
    with pytest.raises(InvalidStateError, match="StiffnessEstimate.stiffness"):
        estimate_from_msg(StiffnessEstimate(stride=4, stiffness=stiffness))
