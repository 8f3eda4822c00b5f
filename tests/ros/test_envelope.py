"""The envelope (stamp, stride, run_id) read from serialized stride messages, against rclpy's own
deserialization of the same bytes."""

from __future__ import annotations

import math

import pytest
from pronk_msgs.msg import ApexState, LegCommand, StiffnessEstimate
from rclpy.serialization import serialize_message

from pronk_ros.ros.envelope import Envelope, Stamp, envelope


@pytest.mark.parametrize("message_type", [ApexState, LegCommand, StiffnessEstimate])
@pytest.mark.parametrize("frame_id", ["", "w", "wo", "wor", "world", "a_longer_frame_name"])
def test_the_envelope_is_what_rclpy_decodes(message_type: type, frame_id: str) -> None:
    message = message_type(stride=4_000_000_007, run_id=0xDEADBEEF)
    message.header.stamp.sec, message.header.stamp.nanosec = 12, 999_999_999
    message.header.frame_id = frame_id
    got = envelope(serialize_message(message))
    assert got == Envelope(Stamp(12, 999_999_999), 4_000_000_007, 0xDEADBEEF)
    assert got.stamp.sec == message.header.stamp.sec  # reads like a builtin_interfaces/Time


def test_a_nan_message_has_an_envelope_and_bytes_that_are_no_message_have_none() -> None:
    raw = serialize_message(ApexState(stride=3, height=math.nan))
    assert envelope(raw) == Envelope(Stamp(0, 0), 3, 0)
    assert envelope(raw[:10]) is None
    assert envelope(b"") is None
    long_name = bytearray(raw)
    long_name[12:16] = (1 << 31).to_bytes(4, "little")  # a frame_id longer than the message
    assert envelope(bytes(long_name)) is None
