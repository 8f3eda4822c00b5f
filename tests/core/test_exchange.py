"""The stride exchange: the steps' answers, and the one composition every front takes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pronk_ros.core.approximate_map import stiffness_sensitivity
from pronk_ros.core.closed_loop import plant_stride, run_closed_loop
from pronk_ros.core.exchange import (
    AdapterStep,
    ApexSample,
    ControllerStep,
    StiffnessAnswer,
    closed_loop_step,
)
from pronk_ros.core.scenario import load_scenario
from pronk_ros.core.stability import ClosedLoopMap
from pronk_ros.core.states import StrideResult
from pronk_ros.core.stiffness_adapter import AdapterSettings

SLIP_S2 = load_scenario("stiffness_low_20").with_changes(plant="slip", strides=6)


def test_the_command_carries_the_sensitivity_at_its_own_stiffness() -> None:
    controller = ControllerStep(SLIP_S2)
    k = 0.9 * controller.initial_stiffness
    answer = controller.answer(ApexSample(3, SLIP_S2.initial), k)
    assert answer.stride == 3 and answer.stiffness == k
    expected = stiffness_sensitivity(SLIP_S2.approximate_map(k), SLIP_S2.initial,
                                     answer.command)
    # The output bias beta enters the prediction as beta X*: its sensitivity is X* itself.
    target = SLIP_S2.target
    assert answer.sensitivity.height == (expected.height, target.height)
    assert answer.sensitivity.speed == (expected.speed, target.speed)
    assert answer.output_bias == SLIP_S2.map_output_bias == controller.initial_output_bias


def test_the_command_is_solved_with_the_given_output_bias() -> None:
    controller = ControllerStep(SLIP_S2)
    k = controller.initial_stiffness
    plain = controller.answer(ApexSample(0, SLIP_S2.initial), k)
    biased = controller.answer(ApexSample(0, SLIP_S2.initial), k, None, -0.02)
    assert biased.output_bias == -0.02
    # Dead-beat on the biased map: the unbiased prediction lands 2 % of X* above the target.
    unbiased = SLIP_S2.approximate_map(k, 0.0).predict(SLIP_S2.initial, biased.command)
    assert unbiased.next_apex.height == pytest.approx(1.02 * SLIP_S2.target_height, rel=1e-6)
    assert biased.command != plain.command


def test_the_adapter_needs_only_the_answer_and_the_two_apexes() -> None:
    controller, adapter = ControllerStep(SLIP_S2), AdapterStep.of(SLIP_S2)
    apex = SLIP_S2.initial
    answer = controller.answer(ApexSample(0, apex), controller.initial_stiffness)
    measured = plant_stride(SLIP_S2, apex, answer.command, 0).next_apex
    estimate = adapter.answer(answer, apex, measured)
    assert isinstance(estimate, StiffnessAnswer) and estimate.stride == 1
    assert estimate.update.accepted and estimate.stiffness > controller.initial_stiffness
    blind = adapter.answer(dataclasses.replace(answer, sensitivity=None), apex, measured)
    assert not blind.update.accepted and "no sensitivity" in blind.update.reason
    fallen = adapter.answer(answer, apex, None)
    assert not fallen.update.accepted and fallen.stiffness == answer.stiffness


def test_the_runner_and_the_stability_map_take_the_same_step() -> None:
    run = run_closed_loop(SLIP_S2)
    loop = ClosedLoopMap(SLIP_S2)
    controller, adapter = ControllerStep(SLIP_S2), AdapterStep.of(SLIP_S2)
    state, warm = loop.state(SLIP_S2.initial), None
    for record, following in zip(run.records, run.records[1:], strict=False):
        step = loop.step(state, warm)
        assert step.solution == record.solution
        assert step.update == following.update
        recorded = StrideResult(record.result.next_apex, None)
        again = closed_loop_step(controller, adapter, lambda *_, r=recorded: r,
                                 ApexSample(record.stride, record.apex), record.stiffness, warm)
        assert again.answer.solution == record.solution
        assert again.estimate.update == following.update
        state, warm = step.next_state, step.solution.command
        assert np.array_equal(state, loop.state(following.apex, following.stiffness))


def test_without_an_adapter_no_estimate_is_made() -> None:
    controller = ControllerStep(SLIP_S2)
    step = closed_loop_step(controller, None,
                            lambda a, u, n: plant_stride(SLIP_S2, a, u, n),
                            ApexSample(0, SLIP_S2.initial), controller.initial_stiffness)
    assert step.estimate is None and step.result.next_apex is not None


def test_the_runner_and_the_stability_map_take_the_same_two_parameter_step() -> None:
    scenario = SLIP_S2.with_changes(adapter=AdapterSettings(law="mit2"), map_output_bias=0.03)
    run = run_closed_loop(scenario)
    loop = ClosedLoopMap(scenario)
    assert loop.coordinates == ("height", "speed", "stiffness", "output_bias")
    state, warm = loop.state(scenario.initial), None
    assert loop.output_bias(state) == 0.03
    for record, following in zip(run.records, run.records[1:], strict=False):
        step = loop.step(state, warm)
        assert step.solution == record.solution and step.update == following.update
        state, warm = step.next_state, step.solution.command
        assert np.array_equal(state, loop.state(following.apex, following.stiffness,
                                                following.output_bias))
    assert run.records[-1].output_bias != 0.03


@pytest.mark.parametrize("name", ["stiffness_low_20", "nominal_torque"])
def test_the_fallback_command_is_dead_beat_on_the_true_template(name) -> None:
    scenario = load_scenario(name).with_changes(plant="slip")
    result = plant_stride(scenario, scenario.initial, scenario.fallback_command(), 0)
    assert result.next_apex.height == pytest.approx(scenario.target_height, rel=0.02)
