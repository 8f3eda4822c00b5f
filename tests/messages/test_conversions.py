"""Decoding: a finite but absurd value is refused like NaN, with one line naming the field."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pronk_msgs.msg import ApexState, BodyStateBatch, LegCommand, StiffnessEstimate
from rclpy.serialization import deserialize_message, serialize_message

from pronk_ros.core.errors import InvalidStateError
from pronk_ros.core.sampling import resample, sample_times
from pronk_ros.messages.conversions import (
    apex_from_msg,
    body_samples_from_batch,
    body_state_batch_msg,
    command_answer_from_msg,
    estimate_from_msg,
)
from tests.core.test_robot_geometry import stride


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


def test_a_stride_of_samples_round_trips_through_one_batch() -> None:
    scenario, _, result = stride("slimpod")
    samples = resample(result.trajectory, result.events,
                       sample_times(scenario.initial.time, result.next_apex.time, 100.0))
    message = body_state_batch_msg(samples, 7)
    assert (message.stride, message.legs, len(message.stamps)) == (7, 3, len(samples))
    assert message.header.stamp == message.stamps[0]
    back = body_samples_from_batch(deserialize_message(serialize_message(message),
                                                       BodyStateBatch))
    for name, want in vars(samples).items():
        got = getattr(back, name)
        assert got.shape == want.shape and got.dtype == want.dtype, name
        tolerance = 1e-9 if name == "time" else 0.0  # stamps: whole nanoseconds
        assert np.allclose(got, want, rtol=0.0, atol=tolerance), name
    message.hip_torque = message.hip_torque[:-1]
    with pytest.raises(InvalidStateError, match="BodyStateBatch.hip_torque has"):
        body_samples_from_batch(message)
