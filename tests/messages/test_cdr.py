"""The CDR writer against rclpy's deserializer, on layouts a stride's batches do not reach."""

from __future__ import annotations

import numpy as np
from pronk_msgs.msg import BodyStateBatch
from rclpy.serialization import deserialize_message

from pronk_ros.messages.cdr import CdrWriter, stamp_parts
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
