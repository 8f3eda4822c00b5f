"""A recorded closed-loop run, read back from its bag and re-checked offline.

`read_recorded_run` decodes the gait-level topics (ApexState, LegCommand, StiffnessEstimate)
of a bag into per-stride rows. `reanalyse` recomputes, stride by stride and with no ROS graph,
what the adapter and the controller should have published from the recorded apexes and
commands, using the same core functions the nodes call, and reports where the recording
differs. An unmodified run differs by zero; an altered record shows the stride where the
recording stops being self-consistent. `in_process_reference` runs the recorded scenario with
the in-process runner, in the recording's mode (which a lockstep recording of the unmodified
scenario equals) and in the other one (adaptive <-> non-adaptive), for the figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from pronk_ros.bag.reader import read_bag_summary, read_messages
from pronk_ros.core.closed_loop import (
    ClosedLoopRun,
    command_bounds,
    map_with_stiffness,
    run_closed_loop,
)
from pronk_ros.core.deadbeat import deadbeat_command
from pronk_ros.core.scenario import Scenario
from pronk_ros.core.states import Apex, Command
from pronk_ros.core.stiffness_adapter import updated_stiffness

APEX_TYPE = "pronk_msgs/msg/ApexState"
COMMAND_TYPE = "pronk_msgs/msg/LegCommand"
ESTIMATE_TYPE = "pronk_msgs/msg/StiffnessEstimate"
EVENT_TYPE = "pronk_msgs/msg/GaitEvent"
GAIT_TYPES = (APEX_TYPE, COMMAND_TYPE, ESTIMATE_TYPE, EVENT_TYPE)
#: Custom-data keys a launched recording carries about its run.
SCENARIO_KEY = "pronk.scenario"


@dataclass(frozen=True)
class RecordedStride:
    """Stride n as recorded: apex X_n, the command answering it, the estimate made at X_n."""

    stride: int
    apex: Apex
    command: Command | None
    predicted: Apex | None
    map_stiffness: float | None
    estimate: float | None
    feasible: bool = False
    failure: str = ""  # the GaitEvent FALL detail of this stride


@dataclass(frozen=True)
class RecordedRun:
    """The gait-level record of a bag, ordered by stride."""

    path: Path
    strides: tuple[RecordedStride, ...]
    custom_data: dict[str, str]


def _decode(type_name: str, data: bytes):
    from rclpy.serialization import deserialize_message

    from pronk_ros.ros.introspection import message_class

    return deserialize_message(data, message_class(type_name))


def read_recorded_run(path: Path) -> RecordedRun:
    """Decode a bag's ApexState, LegCommand and StiffnessEstimate messages by stride."""
    summary = read_bag_summary(Path(path))
    by_type = {t.metadata.type: t.metadata.name for t in summary.topics}
    wanted = [by_type[t] for t in GAIT_TYPES if t in by_type]
    apexes, commands, estimates, falls = {}, {}, {}, {}
    for message in read_messages(Path(path), topics=wanted):
        decoded = _decode(message.type_name, message.data)
        if message.type_name == APEX_TYPE:
            apexes.setdefault(decoded.stride, decoded)
        elif message.type_name == COMMAND_TYPE:
            commands.setdefault(decoded.stride, decoded)
        elif message.type_name == ESTIMATE_TYPE:
            estimates.setdefault(decoded.stride, decoded)
        elif decoded.kind == decoded.FALL:
            falls.setdefault(decoded.stride, decoded.detail or "fall")
    rows = []
    for n in sorted(apexes):
        a, c, e = apexes[n], commands.get(n), estimates.get(n)
        apex = Apex(a.height, a.speed, a.pitch, a.pitch_rate, a.position,
                    a.header.stamp.sec + 1e-9 * a.header.stamp.nanosec)
        command = predicted = None
        if c is not None:
            command = Command(c.touchdown_angle, c.touchdown_length, c.liftoff_length,
                              c.hip_torque)
            if math.isfinite(c.predicted_height) and math.isfinite(c.predicted_speed):
                predicted = Apex(c.predicted_height, c.predicted_speed)
        rows.append(RecordedStride(n, apex, command, predicted,
                                   c.map_stiffness if c is not None else None,
                                   e.stiffness if e is not None else None,
                                   bool(c is not None and c.feasible), falls.get(n, "")))
    return RecordedRun(Path(path), tuple(rows), dict(summary.metadata.custom_data))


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
    """Recompute each stride's adapter update and dead-beat solve from the recording.

    The controller's warm start is the recorded previous command, so an unmodified recording
    is reproduced to rounding; its map is the scenario's map with the recorded k_hat.
    """
    base_map = scenario.approximate_map()
    reference = base_map.params.stiffness
    target = scenario.target
    bounds = command_bounds(scenario)
    nan = math.nan
    checks = []
    previous = None
    for row in run.strides:
        d_estimate = d_used = nan
        if previous is not None and previous.command is not None and row.estimate is not None \
                and previous.map_stiffness is not None:
            update = updated_stiffness(map_with_stiffness(base_map, previous.map_stiffness),
                                       previous.apex, previous.command, previous.predicted,
                                       row.apex, target, reference, scenario.adapter)
            d_estimate = row.estimate - update.stiffness
        if row.estimate is not None and row.map_stiffness is not None:
            d_used = row.map_stiffness - row.estimate
        d_angle = d_rtd = d_z = d_v = nan
        comparable = previous is not None or row.stride == 0  # a known warm start
        if row.command is not None and row.map_stiffness is not None and comparable:
            solution = deadbeat_command(
                row.apex, target, map_with_stiffness(base_map, row.map_stiffness), bounds=bounds,
                initial=previous.command if previous is not None else None,
                reference=previous.command if previous is not None else None)
            d_angle = row.command.angle - solution.command.angle
            d_rtd = row.command.r_td - solution.command.r_td
            if row.predicted is not None and solution.predicted_apex is not None:
                d_z = row.predicted.height - solution.predicted_apex.height
                d_v = row.predicted.speed - solution.predicted_apex.speed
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


def recorded_series(run: RecordedRun, scenario: Scenario, label: str = "recorded"):
    """The run as a `StrideSeries`, so the experiments' figures can be drawn from a bag."""
    import numpy as np

    from pronk_ros.analysis.series import StrideSeries
    from pronk_ros.core.dimensionless import Scales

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
