"""The CDR writer against rclpy's deserializer, on layouts a stride's batches do not reach."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from pronk_msgs.msg import ApexState, BodyStateBatch, GaitEventBatch, LegCommand, StiffnessEstimate
from rclpy.serialization import deserialize_message, serialize_message

from pronk_ros.messages.cdr import CdrWriter, decoder, stamp_parts
from pronk_ros.messages.conversions import time_msg


def test_empty_sequences_are_not_aligned_and_the_next_field_still_is() -> None:
    want = BodyStateBatch(stride=7, legs=3, phase=[1, 2], hip_torque=[5.0, -0.25],
                          leg_in_contact=[True, False, True])
    want.header.frame_id = "frame_0"  # an odd length before the first aligned field
    cdr = CdrWriter()
    cdr.stamp(0, 0)
    cdr.string("frame_0")
    cdr.u32(7)
    cdr.u32(3)
    cdr.stamps(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
    for _ in range(6):
        cdr.doubles([])
    cdr.octets(np.array([1, 2]))
    cdr.doubles([])  # after two octets: aligned to 8 only if it had elements
    cdr.doubles([5.0, -0.25])
    cdr.octets(np.array([True, False, True]))
    assert deserialize_message(bytes(cdr.data), BodyStateBatch) == want


def test_stamps_round_as_the_message_conversion_does() -> None:
    times = np.array([0.0, 1e-10, 0.5e-9, 1.5e-9, 2.0000000005, 1234.999999999, -1.0])
    sec, nanosec = stamp_parts(times)
    assert [(s, n) for s, n in zip(sec.tolist(), nanosec.tolist(), strict=True)] == [
        (stamp.sec, stamp.nanosec) for stamp in map(time_msg, times.tolist())]


def stride_messages() -> list:
    """The three stride messages with values that move every alignment: strings of several
    lengths (the fields after them shift), empty and full float64[], NaN, the extremes."""
    out: list = []
    for text in ("", "w", "world", "abcdefg"):
        apex = ApexState(stride=2**32 - 1, run_id=7, height=0.2, speed=-1.5, pitch=math.nan,
                         pitch_rate=1e-300, position=-0.0)
        apex.header.frame_id = text
        apex.header.stamp.sec, apex.header.stamp.nanosec = -3, 999_999_999
        for sensitivities in ([], [0.5], [1.0, -2.0, 3.25]):
            command = LegCommand(stride=4, run_id=2**31, touchdown_angle=0.3, input_set=text,
                                 feasible=bool(sensitivities), predicted_height=math.nan,
                                 sensitivity_height=sensitivities,
                                 sensitivity_speed=sensitivities[::-1], map_output_bias=-0.1)
            command.header.frame_id = text[::-1]
            out.append(command)
        estimate = StiffnessEstimate(stride=9, stiffness=3000.0, accepted=not text,
                                     reason=text * 3, output_bias=0.01)
        estimate.header.frame_id = text
        out += [apex, estimate]
    return out


@pytest.mark.parametrize("message", stride_messages(), ids=lambda m: type(m).__name__)
def test_stride_messages_decode_from_cdr_as_rclpy_decodes_them(message) -> None:
    raw = serialize_message(message)
    expected = deserialize_message(raw, type(message))
    decoded = decoder(type(message))(raw)
    for name in type(message).get_fields_and_field_types():
        want, got = getattr(expected, name), getattr(decoded, name)
        if name == "header":
            assert (got.stamp.sec, got.stamp.nanosec, got.frame_id) == (
                want.stamp.sec, want.stamp.nanosec, want.frame_id)
            assert type(got.stamp) is type(want.stamp)  # a Time: it goes into answers' headers
        elif isinstance(want, float) and math.isnan(want):
            assert math.isnan(got)
        else:
            assert (tuple(got) if name.startswith("sensitivity") else got) == (
                tuple(want) if name.startswith("sensitivity") else want), name
            assert type(got) is type(want) or name.startswith("sensitivity")


def test_bytes_that_are_not_the_message_raise_and_other_kinds_are_left_to_rclpy() -> None:
    command = LegCommand(input_set="torque", sensitivity_height=[1.0, 2.0])
    raw = serialize_message(command)
    decode = decoder(LegCommand)
    for bad in (raw[:3], b"\x07" + raw[1:], raw[:40], raw[:-12]):
        with pytest.raises((ValueError, struct.error)):
            decode(bad)
    assert decoder(GaitEventBatch) is None  # nested messages: rclpy's deserializer
