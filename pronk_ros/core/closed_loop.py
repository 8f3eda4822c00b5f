"""The in-process closed loop: plant + dead-beat controller + optional stiffness adapter.

Each stride is `pronk_ros.core.exchange.closed_loop_step`, in the order the ROS nodes follow
too (the node-suite equivalence test holds them to the same numbers):

1. the controller solves u_n on the map with k_hat_n, warm-started from u_{n-1};
2. the plant (with its parameters of stride n) runs u_n from X_n to X_{n+1}, or fails;
3. the adapter turns the prediction error X_{n+1} - X_hat_{n+1} into k_hat_{n+1}.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from pronk_ros.core import slimpod, slip
from pronk_ros.core.deadbeat import DeadbeatSolution
from pronk_ros.core.exchange import AdapterStep, ApexSample, ControllerStep, closed_loop_step
from pronk_ros.core.parameters import SlimpodParams
from pronk_ros.core.scenario import Scenario
from pronk_ros.core.states import Apex, Command, FailureKind, StrideResult
from pronk_ros.core.stiffness_adapter import StiffnessUpdate


@dataclass(frozen=True)
class StrideRecord:
    """Everything that happened in stride n (SI units).

    Attributes
    ----------
    stride : int
        Index n.
    apex : Apex
        Measured apex X_n.
    stiffness : float
        Map stiffness k_hat_n the command was solved with [N/m].
    update : StiffnessUpdate or None
        The adaptation step that produced k_hat_n (None at n = 0 or without adaptation).
    solution : DeadbeatSolution
        Command u_n, the map's prediction X_hat_{n+1}, feasibility and residual.
    result : StrideResult
        The plant's next apex X_{n+1} or its failure.
    output_bias : float
        Map output bias beta_hat_n the command was solved with [fraction of X*] (the
        scenario's unless the two-parameter law adapts it).
    """

    stride: int
    apex: Apex
    stiffness: float
    update: StiffnessUpdate | None
    solution: DeadbeatSolution
    result: StrideResult
    output_bias: float

    @property
    def error(self) -> tuple[float, float] | None:
        """Prediction error X_{n+1} - X_hat_{n+1} (height [m], speed [m/s]); None on failure."""
        predicted, measured = self.solution.predicted_apex, self.result.next_apex
        if predicted is None or measured is None:
            return None
        return measured.height - predicted.height, measured.speed - predicted.speed


@dataclass(frozen=True)
class ClosedLoopRun:
    """A finished run: one record per stride attempted."""

    scenario: Scenario
    adaptive: bool
    records: tuple[StrideRecord, ...]

    @property
    def failure(self) -> FailureKind | None:
        return self.records[-1].result.failure if self.records else None

    @property
    def apexes(self) -> list[Apex]:
        """X_0 .. X_N (the last one missing when the run ended in a failure)."""
        out = [r.apex for r in self.records]
        if self.records and self.records[-1].result.next_apex is not None:
            out.append(self.records[-1].result.next_apex)
        return out


def plant_stride(scenario: Scenario, apex: Apex, command: Command, stride: int, *,
                 trajectory: bool = False) -> StrideResult:
    """Stride ``stride`` of the scenario's plant with its parameters at that stride."""
    params = scenario.plant_params(stride)
    if isinstance(params, SlimpodParams):
        return slimpod.simulate_stride(apex, command, params, trajectory=trajectory,
                                       embedding=scenario.embedding_settings(),
                                       options=scenario.slimpod_options())
    return slip.simulate_stride(apex, command, params, trajectory=trajectory)


def run_closed_loop(scenario: Scenario, *, adaptive: bool | None = None,
                    strides: int | None = None,
                    on_stride: Callable[[StrideRecord], None] | None = None) -> ClosedLoopRun:
    """Run the scenario's closed loop in process, stopping at the first failed stride.

    Parameters
    ----------
    scenario : Scenario
        Plant, map miscalibration, target, adapter settings, plant changes.
    adaptive : bool, optional
        Override ``scenario.adaptive``.
    strides : int, optional
        Override ``scenario.strides``.
    on_stride : callable, optional
        Called with each record as it completes (progress reporting).

    Returns
    -------
    ClosedLoopRun
        Deterministic: the same scenario gives identical records.

    References
    ----------
    Er & Ankarali, "Adaptive Control of Slimpod" (the indirect adaptive scheme of Fig.
    "AdaptiveDiagram"); physics.md sections E and F.
    """
    adaptive = scenario.adaptive if adaptive is None else adaptive
    count = scenario.strides if strides is None else strides
    controller = ControllerStep(scenario)
    adapter = AdapterStep.of(scenario) if adaptive else None

    def plant(apex: Apex, command: Command, stride: int) -> StrideResult:
        return plant_stride(scenario, apex, command, stride)

    k_hat, beta_hat = controller.initial_stiffness, controller.initial_output_bias
    apex = scenario.initial
    warm: Command | None = None
    update: StiffnessUpdate | None = None
    records: list[StrideRecord] = []
    for n in range(count):
        step = closed_loop_step(controller, adapter, plant, ApexSample(n, apex), k_hat, warm,
                                beta_hat)
        record = StrideRecord(n, apex, k_hat, update, step.answer.solution, step.result,
                              beta_hat)
        records.append(record)
        if on_stride is not None:
            on_stride(record)
        if step.result.next_apex is None:
            break
        apex, warm = step.result.next_apex, step.answer.command
        if step.estimate is not None:
            update = step.estimate.update
            k_hat, beta_hat = update.stiffness, update.output_bias
    return ClosedLoopRun(scenario, adaptive, tuple(records))


def weighted_error(apex: Apex, target: Apex) -> float:
    """sqrt(((z - z*)/z*)^2 + ((ydot - ydot*)/ydot*)^2), the tracking error norm [-]."""
    return math.hypot((apex.height - target.height) / target.height,
                      (apex.speed - target.speed) / target.speed)
