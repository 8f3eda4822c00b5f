"""Serialized markers and TF read back with rclpy: every field where the poses put it."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, TransformStamped
from rclpy.serialization import deserialize_message, serialize_message
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from pronk_ros.core.robot_geometry import ToeState, leg_loads, leg_set, robot_poses
from pronk_ros.core.sampling import resample, sample_times
from pronk_ros.messages.conversions import time_msg
from pronk_ros.ros.robot_markers import (
    BODY,
    BODY_SIZE,
    FORCE_SCALE,
    FORCES,
    GROUND,
    LEGS,
    TOE_COLOURS,
    TOES,
    RobotMessages,
    SerializedTemplate,
    hip_transforms,
    pitch_of,
)
from tests.core.test_robot_geometry import stride


def poses_of_a_stride():
    scenario, command, result = stride("slimpod")
    legs = leg_set(scenario.plant_params(0))
    times = sample_times(scenario.initial.time, result.next_apex.time, 200.0)
    samples = resample(result.trajectory, result.events, times)
    loads = leg_loads(result.trajectory, result.events, legs, command).at(
        times, samples.leg_in_contact)
    return robot_poses(samples, loads, legs.hip_offsets)


def test_every_instant_decodes_to_its_poses() -> None:
    poses = poses_of_a_stride()
    markers, transforms = RobotMessages(3).encode(poses)
    assert len(markers) == len(transforms) == len(poses) > 40
    states = set()
    for i in range(len(poses)):
        array = deserialize_message(markers[i], MarkerArray)
        (transform,) = deserialize_message(transforms[i], TFMessage).transforms
        stamp = time_msg(poses.time[i])
        y, z, pitch = poses.body[i]
        for header in [m.header for m in array.markers] + [transform.header]:
            assert (header.stamp.sec, header.stamp.nanosec) == (stamp.sec, stamp.nanosec)
            assert header.frame_id == "world"
        t = transform.transform
        assert (transform.child_frame_id, t.translation.x, t.translation.y,
                t.translation.z) == ("body", y, 0.0, z)
        assert pitch_of(t.rotation) == pytest.approx(pitch, abs=1e-15)
        by_key = {(m.ns, m.id): m for m in array.markers}
        assert len(by_key) == len(array.markers) == 2 + 3 * 3
        body = by_key[(BODY, 0)]
        assert (body.type, body.action) == (Marker.CUBE, Marker.ADD)
        assert (body.scale.x, body.scale.y, body.scale.z) == BODY_SIZE
        assert (body.pose.position.x, body.pose.position.z) == (y, z)
        assert (body.pose.orientation.y, body.pose.orientation.w) == (
            -math.sin(0.5 * pitch), math.cos(0.5 * pitch))
        ground = by_key[(GROUND, 0)]
        assert [(p.x, p.z) for p in ground.points] == [(y - 1.0, 0.0), (y + 1.0, 0.0)]
        for leg in range(3):
            hip, toe = poses.hips[i, leg], poses.toes[i, leg]
            line = by_key[(LEGS, leg)]
            assert [(p.x, p.z) for p in line.points] == [tuple(hip), tuple(toe)]
            sphere = by_key[(TOES, leg)]
            state = ToeState(int(poses.toe_state[i, leg]))
            states.add(state)
            assert (sphere.pose.position.x, sphere.pose.position.z) == tuple(toe)
            rgba = (sphere.color.r, sphere.color.g, sphere.color.b, sphere.color.a)
            np.testing.assert_allclose(rgba, TOE_COLOURS[state], atol=1e-7)  # float32
            arrow = by_key[(FORCES, leg)]
            assert arrow.action == (Marker.DELETE if state == ToeState.FLIGHT else Marker.ADD)
            tip = toe + FORCE_SCALE * poses.ground_force[i, leg]
            assert [(p.x, p.z) for p in arrow.points] == [tuple(toe), tuple(tip)]
    assert {ToeState.FLIGHT, ToeState.STANCE} <= states


def test_static_hip_transforms_sit_on_the_body_axis() -> None:
    message = hip_transforms(np.array([0.2, 0.0, -0.2]), time_msg(0.0))
    assert [(t.header.frame_id, t.child_frame_id, t.transform.translation.x,
             t.transform.rotation.w) for t in message.transforms] == [
        ("body", "hip_0", 0.2, 1.0), ("body", "hip_1", 0.0, 1.0), ("body", "hip_2", -0.2, 1.0)]


def test_a_sentinel_left_out_of_the_message_is_an_error() -> None:
    template = SerializedTemplate()
    template.add("d")
    with pytest.raises(RuntimeError, match="found 0 times, not 1"):
        template.compile(MarkerArray())
    point = Point(x=template.add("d"))
    marker = Marker(points=[point])
    template.slots.pop(0)
    with pytest.raises(RuntimeError, match="found 2 times, not 1"):  # in a second marker too
        template.compile(MarkerArray(markers=[marker, marker]))
    assert template.repeated(MarkerArray(markers=[marker, marker]), 2)


def test_a_stale_sentinel_in_the_padding_is_not_a_field() -> None:
    """CDR leaves padding uninitialised: the last full-suite run crashed the simulator with a
    stride's TFMessage template finding a nanosecond sentinel 26 times for 25 transforms."""
    template = SerializedTemplate()
    transform = TransformStamped(child_frame_id="body")
    transform.header.frame_id = "world"
    transform.header.stamp = Time(sec=template.add("i"), nanosec=template.add("I"))
    transform.transform.translation.x = template.add("d")
    message = TFMessage(transforms=[transform] * 3)
    data = bytearray(serialize_message(message))
    # After "world", "body" and its NUL, 7 bytes pad the first transform's translation to 8
    # bytes; the aligned word at 40 is inside them. Put the nanosecond sentinel there.
    nanosec = struct.pack("<I", transform.header.stamp.nanosec)
    assert data.find(b"body\0") == 32
    data[40:44] = nanosec
    assert deserialize_message(bytes(data), TFMessage) == message
    template.compile(message, 3, bytes(data))
    values = np.array([[5, 6, 0.25, 7, 8, 0.5, 9, 10, 0.75]], dtype=float)
    packed = deserialize_message(template.pack(values)[0], TFMessage)
    assert [(t.header.stamp.sec, t.header.stamp.nanosec, t.transform.translation.x)
            for t in packed.transforms] == [(5, 6, 0.25), (7, 8, 0.5), (9, 10, 0.75)]


def test_a_stride_in_one_message_holds_every_instant_in_order() -> None:
    """encode_stride: one MarkerArray and one TFMessage equal to the instants' concatenated."""
    poses = poses_of_a_stride()
    encoder = RobotMessages(3)
    markers, transforms = encoder.encode(poses)
    array_bytes, tf_bytes = encoder.encode_stride(poses)
    array = deserialize_message(array_bytes, MarkerArray)
    assert list(array.markers) == [m for data in markers
                                   for m in deserialize_message(data, MarkerArray).markers]
    assert list(deserialize_message(tf_bytes, TFMessage).transforms) == [
        t for data in transforms for t in deserialize_message(data, TFMessage).transforms]
    # A stride of another length gets its own template; the same length reuses its own.
    shorter = poses_of_a_stride()
    shorter = type(shorter)(*(np.asarray(v)[:7] for v in vars(shorter).values()))
    array = deserialize_message(encoder.encode_stride(shorter)[0], MarkerArray)
    assert len(array.markers) == 7 * (2 + 3 * 3)
    assert encoder.encode_stride(poses) == (array_bytes, tf_bytes)
