"""Conversions between pronk_msgs messages and core objects; validation of incoming fields."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from pronk_msgs.msg import ApexState, LegCommand, StiffnessEstimate

from pronk_ros.core.errors import InvalidStateError
from pronk_ros.core.states import Apex, Command
from pronk_ros.core.stiffness_adapter import StiffnessUpdate

FRAME_ID = "world"


def time_msg(seconds: float) -> Time:
    """A builtin_interfaces/Time for a simulated time [s] (nanosecond resolution)."""
    nanoseconds = max(0, round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def seconds(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def apex_msg(apex: Apex, stride: int) -> ApexState:
    message = ApexState(stride=stride, height=apex.height, speed=apex.speed, pitch=apex.pitch,
                        pitch_rate=apex.pitch_rate, position=apex.position)
    message.header.stamp = time_msg(apex.time)
    message.header.frame_id = FRAME_ID
    return message


def apex_from_msg(message: ApexState) -> Apex:
    """The apex a message carries; InvalidStateError for NaN/inf or a non-positive height."""
    return Apex(height=message.height, speed=message.speed, pitch=message.pitch,
                pitch_rate=message.pitch_rate, position=message.position,
                time=seconds(message.header.stamp))


def command_from_msg(message: LegCommand) -> Command:
    """The command a message carries; InvalidStateError for non-finite or impossible fields."""
    return Command(angle=message.touchdown_angle, r_td=message.touchdown_length,
                   r_lo=message.liftoff_length, torque=message.hip_torque)


def predicted_apex_from_msg(message: LegCommand) -> Apex:
    """The map's prediction of the next apex carried by a command."""
    return Apex(height=message.predicted_height, speed=message.predicted_speed)


def stiffness_from_msg(message: StiffnessEstimate) -> float:
    """The estimate a message carries; InvalidStateError unless finite and > 0 N/m."""
    k = message.stiffness
    if not (math.isfinite(k) and k > 0.0):
        raise InvalidStateError(f"StiffnessEstimate.stiffness must be finite and > 0 N/m, "
                                f"got {k!r}")
    return k


def estimate_msg(update: StiffnessUpdate, stride: int, stamp: Time,
                 gain: float) -> StiffnessEstimate:
    message = StiffnessEstimate(stride=stride, stiffness=update.stiffness,
                                previous_stiffness=update.previous_stiffness,
                                error_height=update.error_height,
                                error_speed=update.error_speed, gain=gain,
                                accepted=update.accepted, reason=update.reason)
    message.header.stamp = stamp
    message.header.frame_id = FRAME_ID
    return message
