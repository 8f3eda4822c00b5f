"""The stride exchange, apex -> command -> prediction error -> k_hat, in core terms.

The nodes exchange messages; these are their core twins and the two steps that answer them:

* `ControllerStep.answer` (apex X_n, k_hat_n) -> `CommandAnswer`: the dead-beat command u_n
  solved on the scenario's map with stiffness k_hat_n, the map's prediction X_hat_{n+1}, and
  the sensitivity of that prediction to the adapted parameters at (X_n, u_n, k_hat_n), which is
  all the adapter needs of the map;
* `AdapterStep.answer` (the command answer of stride n, X_n, X_{n+1}) -> `StiffnessAnswer`
  k_hat_{n+1}.

`closed_loop_step` composes one stride of the loop from them and a plant. It is the one place the
exchange is written: the in-process closed loop, the Poincare map of the stability analysis and
the offline re-check of a recording all call it (the nodes call the two steps it composes).

k_hat and the output bias beta_hat (adapted by the two-parameter law ``"mit2"`` only; the
scenario's own bias otherwise) are arguments of the controller step, never fields of a map
kept between strides; the sensitivity vector has one entry per parameter of `ADAPTED`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from pronk_ros.core.approximate_map import ApproximateMap, stiffness_sensitivity
from pronk_ros.core.deadbeat import CommandBounds, DeadbeatSolution, deadbeat_command
from pronk_ros.core.errors import InvalidStateError
from pronk_ros.core.scenario import Scenario
from pronk_ros.core.states import Apex, Command, StrideResult
from pronk_ros.core.stiffness_adapter import (
    AdapterSettings,
    PredictionSensitivity,
    StiffnessUpdate,
    updated_stiffness,
)

#: A plant stride: (apex X_n, command u_n, stride n) -> X_{n+1} or a failure.
Plant = Callable[[Apex, Command, int], StrideResult]


@dataclass(frozen=True)
class ApexSample:
    """Apex X_n of stride n (the twin of ApexState)."""

    stride: int
    apex: Apex


@dataclass(frozen=True)
class CommandAnswer:
    """The controller's answer to apex n (the twin of LegCommand).

    Attributes
    ----------
    stride : int
        n, the apex answered.
    solution : DeadbeatSolution
        Command u_n, prediction X_hat_{n+1}, feasibility and residual (a decoded message has no
        solver statistics: iterations and evaluations 0).
    stiffness : float
        Map stiffness k_hat_n the command was solved with [N/m].
    sensitivity : PredictionSensitivity or None
        d X_hat_{n+1} / d p at (X_n, u_n, p_n) for the parameters in `ADAPTED`; None when
        the map predicts no completed stride there, or a recording predates the field.
    output_bias : float
        Map output bias beta_hat_n the command was solved with [fraction of X*].
    """

    stride: int
    solution: DeadbeatSolution
    stiffness: float
    sensitivity: PredictionSensitivity | None
    output_bias: float

    @property
    def command(self) -> Command:
        return self.solution.command

    @property
    def predicted(self) -> Apex | None:
        return self.solution.predicted_apex


@dataclass(frozen=True)
class StiffnessAnswer:
    """The adapter's estimate for the solve answering apex ``stride`` (the twin of
    StiffnessEstimate)."""

    stride: int
    update: StiffnessUpdate

    @property
    def stiffness(self) -> float:
        return self.update.stiffness

    @property
    def output_bias(self) -> float:
        return self.update.output_bias


@dataclass(frozen=True)
class ControllerStep:
    """The dead-beat controller of a scenario: its map, target and command bounds."""

    scenario: Scenario
    _bounds: CommandBounds = field(init=False, repr=False, compare=False)
    #: The last map built, by (k_hat, beta_hat): a repeated estimate does not rebuild it.
    _map: dict[tuple[float, float], ApproximateMap] = field(
        default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_bounds", self.scenario.command_bounds())

    def approximate_map(self, stiffness: float, output_bias: float) -> ApproximateMap:
        """The scenario's map with k_hat = ``stiffness`` [N/m] and beta_hat = ``output_bias``."""
        key = (stiffness, output_bias)
        if key not in self._map:
            self._map.clear()
            self._map[key] = self.scenario.approximate_map(stiffness, output_bias)
        return self._map[key]

    @property
    def initial_stiffness(self) -> float:
        """k_hat_0, the map's stiffness before any adaptation [N/m]."""
        return self.scenario.map_params().stiffness

    @property
    def initial_output_bias(self) -> float:
        """beta_hat_0, the map's output bias before any adaptation [fraction of X*]."""
        return self.scenario.map_output_bias

    def answer(self, apex: ApexSample, stiffness: float, warm: Command | None = None,
               output_bias: float | None = None) -> CommandAnswer:
        """Solve u_n for X_n on the map with k_hat_n = ``stiffness`` [N/m] and beta_hat_n =
        ``output_bias`` (default beta_hat_0), warm-started from ``warm`` (the previous
        command)."""
        bias = self.initial_output_bias if output_bias is None else output_bias
        approximate_map = self.approximate_map(stiffness, bias)
        solution = deadbeat_command(apex.apex, self.scenario.target, approximate_map,
                                    bounds=self._bounds, initial=warm, reference=warm)
        return CommandAnswer(apex.stride, solution, stiffness,
                             self._sensitivity(approximate_map, apex.apex, solution.command),
                             bias)

    def sensitivity(self, apex: Apex, command: Command, stiffness: float,
                    output_bias: float | None = None) -> PredictionSensitivity | None:
        """d X_hat / d p at (X_n, u_n, p_n); None where the map predicts no stride."""
        return self._sensitivity(self.scenario.approximate_map(stiffness, output_bias), apex,
                                 command)

    def _sensitivity(self, approximate_map: ApproximateMap, apex: Apex,
                     command: Command) -> PredictionSensitivity | None:
        """(d X_hat / d k_hat, d X_hat / d beta_hat = X*, the bias being beta X*)."""
        try:
            s = stiffness_sensitivity(approximate_map, apex, command)
        except InvalidStateError:
            return None
        target = self.scenario.target
        return PredictionSensitivity((s.height, target.height), (s.speed, target.speed))


@dataclass(frozen=True)
class AdapterStep:
    """The stiffness adapter: target (error weights), band reference and law settings."""

    target: Apex
    reference_stiffness: float
    settings: AdapterSettings = AdapterSettings()

    @classmethod
    def of(cls, scenario: Scenario, settings: AdapterSettings | None = None) -> AdapterStep:
        """The scenario's adapter (its settings unless others are given)."""
        return cls(scenario.target, scenario.map_params().stiffness,
                   scenario.adapter if settings is None else settings)

    def answer(self, previous: CommandAnswer, apex: Apex,
               measured: Apex | None) -> StiffnessAnswer:
        """k_hat_{n+1} from the answer to apex n, X_n and the measured X_{n+1} (None: the
        stride failed)."""
        update = updated_stiffness(previous.stiffness, apex, previous.predicted,
                                   previous.sensitivity, measured, self.target,
                                   self.reference_stiffness, self.settings,
                                   output_bias=previous.output_bias)
        return StiffnessAnswer(previous.stride + 1, update)


@dataclass(frozen=True)
class ExchangedStride:
    """One stride of the closed loop: the command answer, the plant's stride, the estimate
    made from its error (None without an adapter)."""

    answer: CommandAnswer
    result: StrideResult
    estimate: StiffnessAnswer | None


def closed_loop_step(controller: ControllerStep, adapter: AdapterStep | None, plant: Plant,
                     apex: ApexSample, stiffness: float, warm: Command | None = None,
                     output_bias: float | None = None) -> ExchangedStride:
    """Stride n of the loop: u_n answers X_n with k_hat_n (and beta_hat_n), the plant runs it,
    the adapter turns the prediction error into k_hat_{n+1} (and beta_hat_{n+1}).

    Parameters
    ----------
    controller, adapter : ControllerStep, AdapterStep or None
        The steps (no adapter: a non-adaptive loop, k_hat stays where it is).
    plant : Plant
        The plant's stride (a simulated one, or a recording's next apex).
    apex : ApexSample
        X_n and n.
    stiffness : float
        k_hat_n [N/m].
    warm : Command, optional
        u_{n-1}, the dead-beat solve's warm start.
    output_bias : float, optional
        beta_hat_n [fraction of X*] (default: the scenario's, beta_hat_0).

    References
    ----------
    Er & Ankarali, "Adaptive control of underactuated planar pronking hexapod" (the indirect
    adaptive scheme); physics.md sections E and F.
    """
    answer = controller.answer(apex, stiffness, warm, output_bias)
    result = plant(apex.apex, answer.command, apex.stride)
    estimate = None if adapter is None else adapter.answer(answer, apex.apex, result.next_apex)
    return ExchangedStride(answer, result, estimate)

