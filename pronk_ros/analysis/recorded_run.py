"""A recorded closed-loop run, read back from its bag and re-checked offline.

`read_recorded_run` decodes the gait-level topics (ApexState, LegCommand, StiffnessEstimate,
GaitEvent or a lockstep stride's GaitEventBatch) of a bag into per-stride rows, through
`pronk_ros.messages.conversions`; a bag recorded before a message gained fields (LegCommand's
sensitivities) is decoded from its own schema. `reanalyse` recomputes, stride by stride and with no
ROS graph, what the controller and the adapter should have published, by
`pronk_ros.core.exchange.closed_loop_step` with the recording as the plant (the stride the
in-process loop and the stability map take), and reports where the recording differs. An unmodified
run differs by zero; an altered record shows the stride where the recording stops being
self-consistent. `in_process_reference` runs the recorded scenario with the in-process runner, in
the recording's mode (which a lockstep recording of the unmodified scenario equals) and in the
other one (adaptive <-> non-adaptive), for the figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pronk_ros.analysis.series import StrideSeries
from pronk_ros.bag.export import topic_decoder
from pronk_ros.bag.reader import read_bag_summary, read_messages
from pronk_ros.core.closed_loop import ClosedLoopRun, run_closed_loop
from pronk_ros.core.dimensionless import Scales
from pronk_ros.core.exchange import (
    AdapterStep,
    ApexSample,
    CommandAnswer,
    ControllerStep,
    closed_loop_step,
)
from pronk_ros.core.scenario import Scenario
from pronk_ros.core.states import Apex, Command, StrideResult
from pronk_ros.messages.conversions import (
    apex_from_msg,
    command_answer_from_msg,
    estimate_from_msg,
    fall_from_msg,
)
from pronk_ros.messages.introspection import message_class, message_from_data

APEX_TYPE = "pronk_msgs/msg/ApexState"
COMMAND_TYPE = "pronk_msgs/msg/LegCommand"
ESTIMATE_TYPE = "pronk_msgs/msg/StiffnessEstimate"
EVENT_TYPE = "pronk_msgs/msg/GaitEvent"
EVENT_BATCH_TYPE = "pronk_msgs/msg/GaitEventBatch"  # a lockstep stride's events
GAIT_TYPES = (APEX_TYPE, COMMAND_TYPE, ESTIMATE_TYPE, EVENT_TYPE, EVENT_BATCH_TYPE)
#: Custom-data keys a launched recording carries about its run.
SCENARIO_KEY = "pronk.scenario"


@dataclass(frozen=True)
class RecordedStride:
    """Stride n as recorded: apex X_n, the command answering it, the estimate made at X_n."""

    stride: int
    apex: Apex
    answer: CommandAnswer | None
    estimate: float | None
    failure: str = ""  # the GaitEvent FALL detail of this stride

    @property
    def command(self) -> Command | None:
        return self.answer.command if self.answer is not None else None

    @property
    def predicted(self) -> Apex | None:
        return self.answer.predicted if self.answer is not None else None

    @property
    def map_stiffness(self) -> float | None:
        return self.answer.stiffness if self.answer is not None else None

    @property
    def feasible(self) -> bool:
        return self.answer is not None and self.answer.solution.feasible


@dataclass(frozen=True)
class RecordedRun:
    """The gait-level record of a bag, ordered by stride."""

    path: Path
    strides: tuple[RecordedStride, ...]
    custom_data: dict[str, str]


def read_recorded_run(path: Path) -> RecordedRun:
    """Decode a bag's ApexState, LegCommand, StiffnessEstimate and GaitEvent (or GaitEventBatch)
    messages by stride (the first of each per stride)."""
    summary = read_bag_summary(Path(path))
    topics = {t.metadata.name: (message_class(t.metadata.type), topic_decoder(t))
              for t in summary.topics if t.metadata.type in GAIT_TYPES}
    apexes: dict[int, Apex] = {}
    answers: dict[int, CommandAnswer] = {}
    estimates: dict[int, float] = {}
    falls: dict[int, str] = {}
    for message in read_messages(Path(path), topics=list(topics)):
        message_type, decoder = topics[message.topic]
        decoded = message_from_data(message_type, decoder.message_data(message.data))
        if message.type_name == APEX_TYPE:
            sample = apex_from_msg(decoded)
            apexes.setdefault(sample.stride, sample.apex)
        elif message.type_name == COMMAND_TYPE:
            answer = command_answer_from_msg(decoded)
            answers.setdefault(answer.stride, answer)
        elif message.type_name == ESTIMATE_TYPE:
            estimates.setdefault(decoded.stride, estimate_from_msg(decoded).stiffness)
        else:
            events = decoded.events if message.type_name == EVENT_BATCH_TYPE else (decoded,)
            for event in events:
                if (fall := fall_from_msg(event)) is not None:
                    falls.setdefault(event.stride, fall)
    rows = tuple(RecordedStride(n, apexes[n], answers.get(n), estimates.get(n), falls.get(n, ""))
                 for n in sorted(apexes))
    return RecordedRun(Path(path), rows, dict(summary.metadata.custom_data))


@dataclass(frozen=True)
class StrideCheck:
    """Recorded minus recomputed values of stride n (NaN where nothing could be compared)."""

    stride: int
    estimate: float  # N/m: recorded estimate - adapter recomputed from stride n-1
    used_stiffness: float  # N/m: k_hat the command used - the recorded estimate
    angle: float  # rad
    r_td: float  # m
    predicted_height: float  # m
    predicted_speed: float  # m/s

    def worst(self, tolerance: float = 1e-9) -> bool:
        """True when any compared value differs by more than ``tolerance`` (relative)."""
        scale = {"estimate": 1e4, "used_stiffness": 1e4, "angle": 1.0, "r_td": 0.1,
                 "predicted_height": 0.1, "predicted_speed": 1.0}
        return any(abs(getattr(self, k)) > tolerance * s for k, s in scale.items()
                   if not math.isnan(getattr(self, k)))


@dataclass(frozen=True)
class ReplayReport:
    """Per-stride differences between a recording and its offline recomputation."""

    checks: tuple[StrideCheck, ...]
    tolerance: float

    @property
    def first_divergence(self) -> int | None:
        return next((c.stride for c in self.checks if c.worst(self.tolerance)), None)

    def max_abs(self, field: str) -> float:
        values = [abs(getattr(c, field)) for c in self.checks
                  if not math.isnan(getattr(c, field))]
        return max(values, default=0.0)


def reanalyse(run: RecordedRun, scenario: Scenario, *, tolerance: float = 1e-9) -> ReplayReport:
    """Recompute each stride's dead-beat solve and adapter update from the recording.

    Stride n is `closed_loop_step` from the recorded X_n with the recorded k_hat_n, warm-started
    from the recorded u_{n-1}, with the recorded X_{n+1} as the plant's answer: an unmodified
    recording is reproduced exactly. A recording without the commands' sensitivities (recorded
    before LegCommand carried them) is re-checked alike: the controller step computes them.
    """
    controller = ControllerStep(scenario)
    adapter = AdapterStep.of(scenario)
    # Only the two-parameter law moves the output bias; the paper's leave the scenario's, which
    # recordings older than LegCommand.map_output_bias (read as 0) did not record.
    two_parameter = adapter.settings.law == "mit2"
    by_stride = {row.stride: row for row in run.strides}
    recomputed: dict[int, float] = {}  # stride -> estimate recomputed from the stride before
    nan = math.nan
    checks = []
    previous = None
    for row in run.strides:
        d_angle = d_rtd = d_z = d_v = nan
        comparable = previous is not None or row.stride == 0  # a known warm start
        if row.answer is not None and comparable:
            after = by_stride.get(row.stride + 1)
            recorded = StrideResult(after.apex if after is not None else None, None)
            step = closed_loop_step(controller, adapter, lambda *_, answer=recorded: answer,
                                    ApexSample(row.stride, row.apex), row.answer.stiffness,
                                    previous.command if previous is not None else None,
                                    row.answer.output_bias if two_parameter else None)
            if after is not None and step.estimate is not None:
                recomputed[after.stride] = step.estimate.stiffness
            solved = step.answer
            d_angle = row.answer.command.angle - solved.command.angle
            d_rtd = row.answer.command.r_td - solved.command.r_td
            if row.predicted is not None and solved.predicted is not None:
                d_z = row.predicted.height - solved.predicted.height
                d_v = row.predicted.speed - solved.predicted.speed
        d_estimate = d_used = nan
        if row.estimate is not None and row.stride in recomputed:
            d_estimate = row.estimate - recomputed[row.stride]
        if row.estimate is not None and row.map_stiffness is not None:
            d_used = row.map_stiffness - row.estimate
        checks.append(StrideCheck(row.stride, d_estimate, d_used, d_angle, d_rtd, d_z, d_v))
        previous = row
    return ReplayReport(tuple(checks), tolerance)


@dataclass(frozen=True)
class InProcessReference:
    """The recorded scenario run in process: in the recording's mode and in the other one."""

    same: ClosedLoopRun
    other: ClosedLoopRun
    #: Largest |recorded - `same`| apex difference relative to the target (height or speed);
    #: inf when the two runs do not have the same strides.
    difference: float


def in_process_reference(run: RecordedRun, scenario: Scenario) -> InProcessReference:
    """Run ``scenario`` in process for the recording's strides, adaptive as the recording was
    (it has estimates) and the other way round, and compare the first with the recording."""
    adaptive = any(r.estimate is not None for r in run.strides)
    strides = run.strides[-1].stride if run.strides else 0
    same = run_closed_loop(scenario, adaptive=adaptive, strides=strides)
    other = run_closed_loop(scenario, adaptive=not adaptive, strides=strides)
    recorded = [r.apex for r in run.strides]
    if [r.stride for r in run.strides] != list(range(len(same.apexes))):
        return InProcessReference(same, other, math.inf)
    target = scenario.target
    difference = max((max(abs(a.height - b.height) / target.height,
                          abs(a.speed - b.speed) / target.speed)
                      for a, b in zip(recorded, same.apexes, strict=True)), default=0.0)
    return InProcessReference(same, other, difference)


def recorded_series(run: RecordedRun, scenario: Scenario,
                    label: str = "recorded") -> StrideSeries:
    """The run as a `StrideSeries`, so the experiments' figures can be drawn from a bag."""
    rows = run.strides
    nan = math.nan

    def column(values) -> np.ndarray:
        return np.array([nan if v is None else v for v in values], dtype=np.float64)

    return StrideSeries(
        label, any(r.estimate is not None for r in rows), scenario.target,
        Scales.of(scenario.slimpod_params().template()),
        np.array([r.stride for r in rows], dtype=np.int64),
        column(r.apex.height for r in rows), column(r.apex.speed for r in rows),
        column(r.apex.pitch for r in rows), column(r.apex.pitch_rate for r in rows),
        column(r.map_stiffness for r in rows),
        column(r.predicted.height if r.predicted else None for r in rows),
        column(r.predicted.speed if r.predicted else None for r in rows),
        np.array([r.feasible for r in rows], dtype=bool), tuple(r.failure for r in rows),
        column(scenario.slimpod_params(r.stride).template().stiffness for r in rows))
