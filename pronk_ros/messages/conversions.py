"""pronk_msgs messages <-> their core twins, both ways; incoming fields validated once.

Every decoder raises a `PronkError` (InvalidStateError) naming the bad field, so a node rejects
a message with one line and keeps the decoded twin for everything after. Decoded values lie in
the core's physical sanity ranges (`pronk_ros.core.states`): a finite but absurd value is as
bad as NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from pronk_msgs.msg import (
    ApexState,
    BodyState,
    BodyStateBatch,
    GaitEvent,
    LegCommand,
    StiffnessEstimate,
)

from pronk_ros.core.deadbeat import INPUT_TORQUE_LAWS, DeadbeatSolution
from pronk_ros.core.errors import InvalidStateError, PronkError
from pronk_ros.core.exchange import ApexSample, CommandAnswer, StiffnessAnswer
from pronk_ros.core.sampling import BodySamples
from pronk_ros.core.states import STIFFNESS_RANGE, Apex, Command, FailureKind
from pronk_ros.core.states import GaitEvent as CoreGaitEvent
from pronk_ros.core.stiffness_adapter import PredictionSensitivity, StiffnessUpdate
from pronk_ros.messages.cdr import CdrWriter, stamp_parts

FRAME_ID = "world"
EVENT_KINDS = {"touchdown": GaitEvent.TOUCHDOWN, "bottom": GaitEvent.BOTTOM,
               "liftoff": GaitEvent.LIFTOFF, "apex": GaitEvent.APEX, "fall": GaitEvent.FALL}


def time_msg(seconds: float) -> Time:
    """A builtin_interfaces/Time for a simulated time [s] (nanosecond resolution)."""
    nanoseconds = max(0, round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def seconds(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _stamped(message, stamp: Time):
    message.header.stamp = stamp
    message.header.frame_id = FRAME_ID
    return message


# -- ApexState ----------------------------------------------------------------------------
def apex_msg(sample: ApexSample) -> ApexState:
    apex = sample.apex
    return _stamped(ApexState(stride=sample.stride, height=apex.height, speed=apex.speed,
                              pitch=apex.pitch, pitch_rate=apex.pitch_rate,
                              position=apex.position), time_msg(apex.time))


def apex_from_msg(message: ApexState) -> ApexSample:
    """The apex a message carries; InvalidStateError for NaN/inf or a value outside its sanity
    range (a non-positive height among them)."""
    return ApexSample(message.stride,
                      Apex(height=message.height, speed=message.speed, pitch=message.pitch,
                           pitch_rate=message.pitch_rate, position=message.position,
                           time=seconds(message.header.stamp)).require_sane())


# -- LegCommand ---------------------------------------------------------------------------
def command_msg(answer: CommandAnswer, stamp: Time, input_set: str,
                solve_time: float = 0.0) -> LegCommand:
    """The LegCommand of an answer, stamped with the answered apex's time, naming the inputs
    the solve chose ("torque", "traction" or "radial"); ``solve_time`` [s]."""
    command, predicted, sensitivity = answer.command, answer.predicted, answer.sensitivity
    return _stamped(LegCommand(
        stride=answer.stride, touchdown_angle=command.angle, touchdown_length=command.r_td,
        liftoff_length=command.r_lo, hip_torque=command.torque, input_set=input_set,
        predicted_height=predicted.height if predicted else math.nan,
        predicted_speed=predicted.speed if predicted else math.nan,
        map_stiffness=answer.stiffness, feasible=answer.solution.feasible,
        residual=answer.solution.residual, solve_time=solve_time,
        sensitivity_height=list(sensitivity.height) if sensitivity else [],
        sensitivity_speed=list(sensitivity.speed) if sensitivity else [],
        map_output_bias=answer.output_bias), stamp)


def command_answer_from_msg(message: LegCommand) -> CommandAnswer:
    """The answer a LegCommand carries: a NaN prediction is none, empty sensitivities (or a
    recording older than them) are none; InvalidStateError for an impossible command or
    prediction, one outside its sanity ranges, a map stiffness outside its range, an output
    bias outside (-0.5, 0.5), or sensitivities of the wrong length."""
    law = INPUT_TORQUE_LAWS.get(message.input_set, "constant")  # "" in older recordings
    command = Command(angle=message.touchdown_angle, r_td=message.touchdown_length,
                      r_lo=message.liftoff_length, torque=message.hip_torque,
                      torque_law=law).require_sane()
    predicted = None
    if not (math.isnan(message.predicted_height) and math.isnan(message.predicted_speed)):
        predicted = Apex(height=message.predicted_height,
                         speed=message.predicted_speed).require_sane()
    stiffness = _stiffness(message.map_stiffness, "LegCommand.map_stiffness")
    heights, speeds = tuple(message.sensitivity_height), tuple(message.sensitivity_speed)
    sensitivity = None
    if heights or speeds:
        if not all(math.isfinite(v) for v in heights + speeds):
            raise InvalidStateError("LegCommand sensitivities must be finite")
        try:
            sensitivity = PredictionSensitivity(heights, speeds)
        except PronkError as exc:
            raise InvalidStateError(f"LegCommand: {exc}") from None
    solution = DeadbeatSolution(command, predicted, bool(message.feasible), message.residual,
                                iterations=0, evaluations=0)
    return CommandAnswer(message.stride, solution, stiffness, sensitivity,
                         _output_bias(message.map_output_bias, "LegCommand.map_output_bias"))


# -- StiffnessEstimate --------------------------------------------------------------------
def estimate_msg(answer: StiffnessAnswer, stamp: Time, gain: float) -> StiffnessEstimate:
    update = answer.update
    return _stamped(StiffnessEstimate(stride=answer.stride, stiffness=update.stiffness,
                                      previous_stiffness=update.previous_stiffness,
                                      error_height=update.error_height,
                                      error_speed=update.error_speed, gain=gain,
                                      accepted=update.accepted, reason=update.reason,
                                      output_bias=update.output_bias,
                                      previous_output_bias=update.previous_output_bias), stamp)


def estimate_from_msg(message: StiffnessEstimate) -> StiffnessAnswer:
    """The estimate a message carries; InvalidStateError unless its stiffness is finite and in
    its sanity range (> 0 N/m) and its output bias lies in (-0.5, 0.5)."""
    stiffness = _stiffness(message.stiffness, "StiffnessEstimate.stiffness")
    output_bias = _output_bias(message.output_bias, "StiffnessEstimate.output_bias")
    return StiffnessAnswer(message.stride, StiffnessUpdate(
        stiffness, message.previous_stiffness, output_bias, message.previous_output_bias,
        message.error_height, message.error_speed, bool(message.accepted), message.reason))


def _stiffness(value: float, name: str) -> float:
    low, high = STIFFNESS_RANGE
    if not (math.isfinite(value) and low < value <= high):
        raise InvalidStateError(f"{name} must be finite and in ({low:g}, {high:g}] N/m, "
                                f"got {value!r}")
    return value


def _output_bias(value: float, name: str) -> float:
    if not (math.isfinite(value) and abs(value) < 0.5):
        raise InvalidStateError(f"{name} must be a finite fraction of the target apex in "
                                f"(-0.5, 0.5), got {value!r}")
    return value


# -- GaitEvent, GaitEventBatch, BodyState and BodyStateBatch -----------------------------
def gait_event_msg(event: CoreGaitEvent, stride: int,
                   failure: FailureKind | None = None) -> GaitEvent:
    """A gait event of stride ``stride``; a fall carries its failure kind as the detail."""
    detail = failure.value if event.kind == "fall" and failure is not None else ""
    return _stamped(GaitEvent(kind=EVENT_KINDS[event.kind], stride=stride,
                              leg=-1 if event.leg is None else event.leg, detail=detail),
                    time_msg(event.time))


def gait_event_batch_cdr(events: Sequence[CoreGaitEvent], stride: int,
                         failure: FailureKind | None = None) -> bytes:
    """The events of stride ``stride`` as one serialized GaitEventBatch (each event as
    `gait_event_msg` makes it), stamped with the first one."""
    sec, nanosec = stamp_parts(np.array([event.time for event in events], dtype=float))
    cdr = CdrWriter()
    cdr.stamp(*((int(sec[0]), int(nanosec[0])) if len(events) else (0, 0)))
    cdr.string(FRAME_ID)
    cdr.u32(stride)
    cdr.u32(len(events))
    for event, event_sec, event_nanosec in zip(events, sec.tolist(), nanosec.tolist(),
                                               strict=True):
        cdr.stamp(event_sec, event_nanosec)
        cdr.string(FRAME_ID)
        cdr.byte(EVENT_KINDS[event.kind])
        cdr.u32(stride)
        cdr.byte(-1 if event.leg is None else event.leg)
        cdr.string(failure.value if event.kind == "fall" and failure is not None else "")
    return bytes(cdr.data)


def fall_from_msg(message: GaitEvent) -> str | None:
    """The failure a FALL event names ("fall" when it names none); None for other events."""
    if message.kind != GaitEvent.FALL:
        return None
    return message.detail or "fall"


def body_state_msgs(samples: BodySamples, stride: int) -> list[BodyState]:
    """One BodyState per sample of stride ``stride``."""
    return [_stamped(BodyState(stride=stride, y=samples.y[i], z=samples.z[i],
                               pitch=samples.pitch[i], y_dot=samples.y_dot[i],
                               z_dot=samples.z_dot[i], pitch_rate=samples.pitch_rate[i],
                               phase=int(samples.phase[i]),
                               leg_length=samples.leg_length[i].tolist(),
                               hip_torque=samples.hip_torque[i].tolist(),
                               leg_in_contact=samples.leg_in_contact[i].tolist()),
                     time_msg(samples.time[i]))
            for i in range(len(samples))]


def body_state_batch_cdr(samples: BodySamples, stride: int) -> bytes:
    """The samples of stride ``stride`` as one serialized BodyStateBatch, stamped with the
    first one."""
    sec, nanosec = stamp_parts(samples.time)
    cdr = CdrWriter()
    cdr.stamp(*((int(sec[0]), int(nanosec[0])) if len(samples) else (0, 0)))
    cdr.string(FRAME_ID)
    cdr.u32(stride)
    cdr.u32(samples.leg_length.shape[1])
    cdr.stamps(sec, nanosec)
    for values in (samples.y, samples.z, samples.pitch, samples.y_dot, samples.z_dot,
                   samples.pitch_rate):
        cdr.doubles(values)
    cdr.octets(samples.phase)
    cdr.doubles(samples.leg_length)
    cdr.doubles(samples.hip_torque)
    cdr.octets(samples.leg_in_contact)
    return bytes(cdr.data)


def body_samples_from_batch(message: BodyStateBatch) -> BodySamples:
    """The samples a BodyStateBatch carries; InvalidStateError when its arrays disagree in
    length (``stamps`` and the per-sample fields n, the per-leg ones n * legs)."""
    n, legs = len(message.stamps), message.legs
    for name in ("y", "z", "pitch", "y_dot", "z_dot", "pitch_rate", "phase"):
        if len(getattr(message, name)) != n:
            raise InvalidStateError(f"BodyStateBatch.{name} has {len(getattr(message, name))} "
                                    f"values for {n} stamps")
    for name in ("leg_length", "hip_torque", "leg_in_contact"):
        if len(getattr(message, name)) != n * legs:
            raise InvalidStateError(f"BodyStateBatch.{name} has {len(getattr(message, name))} "
                                    f"values for {n} stamps of {legs} legs")

    def column(name: str) -> np.ndarray:
        return np.array(getattr(message, name), dtype=np.float64)

    def per_leg(name: str, dtype: type = np.float64) -> np.ndarray:
        return np.array(getattr(message, name), dtype=dtype).reshape(n, legs)

    return BodySamples(np.array([seconds(t) for t in message.stamps]), column("y"), column("z"),
                       column("pitch"), column("y_dot"), column("z_dot"), column("pitch_rate"),
                       np.array(message.phase, dtype=np.int8), per_leg("leg_length"),
                       per_leg("hip_torque"), per_leg("leg_in_contact", bool))
