"""Decoding: a finite but absurd value is refused like NaN, with one line naming the field."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pronk_msgs.msg import (
    ApexState,
    BodyStateBatch,
    GaitEventBatch,
    LegCommand,
    StiffnessEstimate,
)
from rclpy.serialization import deserialize_message

from pronk_ros.core.errors import InvalidStateError
from pronk_ros.core.sampling import BodySamples, resample, sample_times
from pronk_ros.core.states import FailureKind, GaitEvent
from pronk_ros.messages.conversions import (
    apex_from_msg,
    body_samples_from_batch,
    body_state_batch_cdr,
    command_answer_from_msg,
    estimate_from_msg,
    gait_event_batch_cdr,
    gait_event_msg,
    time_msg,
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


def samples_of(plant: str, rate: float = 100.0) -> BodySamples:
    scenario, _, result = stride(plant)
    return resample(result.trajectory, result.events,
                    sample_times(scenario.initial.time, result.next_apex.time, rate))


def test_a_stride_of_samples_round_trips_through_one_batch() -> None:
    samples = samples_of("slimpod")
    message = deserialize_message(body_state_batch_cdr(samples, 7), BodyStateBatch)
    assert (message.stride, message.legs, len(message.stamps)) == (7, 3, len(samples))
    assert message.header.stamp == message.stamps[0]
    back = body_samples_from_batch(message)
    for name, want in vars(samples).items():
        got = getattr(back, name)
        assert got.shape == want.shape and got.dtype == want.dtype, name
        tolerance = 1e-9 if name == "time" else 0.0  # stamps: whole nanoseconds
        assert np.allclose(got, want, rtol=0.0, atol=tolerance), name
    message.hip_torque = message.hip_torque[:-1]
    with pytest.raises(InvalidStateError, match="BodyStateBatch.hip_torque has"):
        body_samples_from_batch(message)


def batch_of_objects(samples: BodySamples, stride: int) -> BodyStateBatch:
    """The BodyStateBatch built of rclpy objects, field by field (what the CDR must equal)."""
    stamps = [time_msg(t) for t in samples.time.tolist()]
    message = BodyStateBatch(
        stride=stride, legs=samples.leg_length.shape[1], stamps=stamps,
        **{name: getattr(samples, name).tolist() for name in
           ("y", "z", "pitch", "y_dot", "z_dot", "pitch_rate")},
        phase=samples.phase.astype(np.uint8).tolist(),
        leg_length=samples.leg_length.reshape(-1).tolist(),
        hip_torque=samples.hip_torque.reshape(-1).tolist(),
        leg_in_contact=samples.leg_in_contact.reshape(-1).tolist())
    message.header.stamp = stamps[0] if stamps else time_msg(0.0)
    message.header.frame_id = "world"
    return message


@pytest.mark.parametrize("plant, rate, first", [
    ("slimpod", 100.0, None), ("slip", 100.0, None), ("slimpod", 1000.0, None),
    ("slimpod", 100.0, 1), ("slip", 100.0, 0)])
def test_the_batch_written_as_cdr_is_the_message_rclpy_serializes(plant: str, rate: float,
                                                                   first: int | None) -> None:
    samples = samples_of(plant, rate)
    if first is not None:  # one sample, none: the sequences' alignment without elements
        samples = BodySamples(*(values[:first] for values in vars(samples).values()))
    data = body_state_batch_cdr(samples, 12)
    assert deserialize_message(data, BodyStateBatch) == batch_of_objects(samples, 12)


@pytest.mark.parametrize("failure", [None, FailureKind.FELL_OVER])
def test_the_event_batch_written_as_cdr_is_the_message_rclpy_serializes(
        failure: FailureKind | None) -> None:
    _, _, result = stride("slimpod")
    events = result.events
    if failure is not None:
        events = (*events, GaitEvent("fall", events[-1].time + 0.01))
    data = gait_event_batch_cdr(events, 5, failure)
    want = GaitEventBatch(stride=5, events=[gait_event_msg(e, 5, failure) for e in events])
    want.header.stamp, want.header.frame_id = want.events[0].header.stamp, "world"
    got = deserialize_message(data, GaitEventBatch)
    assert got == want and got.events[-1].detail == ("fell_over" if failure else "")
    assert {event.leg for event in got.events} >= {0, 1, 2}
    empty = deserialize_message(gait_event_batch_cdr((), 5), GaitEventBatch)
    assert (empty.stride, list(empty.events), empty.header.stamp) == (5, [], time_msg(0.0))
