"""The stiffness adapter: direction, rate, projection, rejection of untrustworthy errors."""

from __future__ import annotations

import math

import pytest

from pronk_ros.core.approximate_map import ApproximateMap, stiffness_sensitivity
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.parameters import nominal_slip
from pronk_ros.core.states import Apex, Command
from pronk_ros.core.stiffness_adapter import (
    AdapterSettings,
    PredictionSensitivity,
    updated_stiffness,
)

TRUE = nominal_slip()
TARGET = Apex(0.195, 1.6)
COMMAND = Command(math.radians(19.82), 0.9219 * TRUE.rest_length, TRUE.rest_length)


def map_with(stiffness: float) -> ApproximateMap:
    return ApproximateMap(TRUE.with_changes(stiffness=stiffness))


def sensitivity(approximate_map: ApproximateMap) -> PredictionSensitivity:
    s = stiffness_sensitivity(approximate_map, TARGET, COMMAND)
    return PredictionSensitivity((s.height,), (s.speed,))


def adapt(k_hat: float, settings: AdapterSettings, reference: float) -> float:
    """One update where the 'plant' is the map with the true stiffness."""
    believed = map_with(k_hat)
    predicted = believed.predict(TARGET, COMMAND).next_apex
    measured = map_with(TRUE.stiffness).predict(TARGET, COMMAND).next_apex
    update = updated_stiffness(k_hat, TARGET, predicted, sensitivity(believed), measured,
                               TARGET, reference, settings)
    assert update.accepted, update.reason
    assert update.previous_stiffness == k_hat
    assert update.error_height == pytest.approx(measured.height - predicted.height, abs=0)
    return update.stiffness


@pytest.mark.parametrize("gain", [0.25, 0.5, 1.0, 1.5])
def test_mit_rule_contracts_a_small_stiffness_error_by_one_minus_gain(gain: float) -> None:
    k0 = 0.97 * TRUE.stiffness
    k1 = adapt(k0, AdapterSettings(gain=gain), k0)
    ratio = (k1 - TRUE.stiffness) / (k0 - TRUE.stiffness)
    assert ratio == pytest.approx(1.0 - gain, abs=0.03)


def test_mit_rule_converges_to_the_true_stiffness_from_both_sides() -> None:
    for k in (0.7 * TRUE.stiffness, 1.3 * TRUE.stiffness):
        reference = k
        for _ in range(30):
            k = adapt(k, AdapterSettings(gain=0.5), reference)
        assert k == pytest.approx(TRUE.stiffness, rel=1e-6)


def test_literal_rule_moves_towards_the_true_stiffness() -> None:
    k0 = 0.8 * TRUE.stiffness
    k1 = adapt(k0, AdapterSettings(law="literal"), k0)
    assert k0 < k1 < TRUE.stiffness


def test_estimate_is_projected_onto_the_band() -> None:
    k0 = 0.6 * TRUE.stiffness
    k1 = adapt(k0, AdapterSettings(gain=1.9, band=(0.5, 1.2)), reference=k0)
    assert k1 == pytest.approx(1.2 * k0)


@pytest.mark.parametrize(("measured", "reason"), [
    (None, "the stride failed"),
    (Apex(0.9, 1.6), "exceeds"),
])
def test_untrustworthy_errors_leave_the_estimate_unchanged(measured, reason: str) -> None:
    k = 0.8 * TRUE.stiffness
    believed = map_with(k)
    predicted = believed.predict(TARGET, COMMAND).next_apex
    update = updated_stiffness(k, TARGET, predicted, sensitivity(believed), measured, TARGET, k)
    assert not update.accepted and reason in update.reason
    assert update.stiffness == update.previous_stiffness == k


def test_non_finite_prediction_is_rejected() -> None:
    k = TRUE.stiffness
    believed = map_with(k)
    nan_prediction = Apex.__new__(Apex)
    object.__setattr__(nan_prediction, "height", math.nan)
    object.__setattr__(nan_prediction, "speed", 1.6)
    update = updated_stiffness(k, TARGET, nan_prediction, sensitivity(believed), TARGET,
                               TARGET, k)
    assert not update.accepted and "not finite" in update.reason
    assert update.stiffness == k


def test_only_the_mit_rule_needs_the_sensitivity() -> None:
    k = 0.9 * TRUE.stiffness
    predicted = map_with(k).predict(TARGET, COMMAND).next_apex
    measured = map_with(TRUE.stiffness).predict(TARGET, COMMAND).next_apex
    mit = updated_stiffness(k, TARGET, predicted, None, measured, TARGET, k)
    assert not mit.accepted and "no sensitivity" in mit.reason and mit.stiffness == k
    literal = updated_stiffness(k, TARGET, predicted, None, measured, TARGET, k,
                                AdapterSettings(law="literal"))
    assert literal.accepted and literal.stiffness > k


def test_a_sensitivity_has_one_entry_per_adapted_parameter() -> None:
    for heights, speeds in [((1e-5, 0.2, 2e-5), (3e-5, 1.6, 4e-5)), ((1e-5,), (3e-5, 1.6)),
                            ((), ())]:
        with pytest.raises(InvalidParameterError, match="per adapted parameter"):
            PredictionSensitivity(heights, speeds)
    PredictionSensitivity((1e-5,), (3e-5,))  # a recording older than the output bias's entry


def two_parameter_sensitivity(approximate_map: ApproximateMap) -> PredictionSensitivity:
    s = stiffness_sensitivity(approximate_map, TARGET, COMMAND)
    return PredictionSensitivity((s.height, TARGET.height), (s.speed, TARGET.speed))


def test_the_two_parameter_law_zeroes_an_error_the_stiffness_cannot_explain() -> None:
    """A 'plant' that is the map with the true stiffness and an output bias of -3 % of X*: the
    one-parameter law stops where its error is orthogonal to S_k, mit2 removes it."""
    plant = map_with(TRUE.stiffness).with_output_bias(-0.03, TARGET)
    measured = plant.predict(TARGET, COMMAND).next_apex
    settings = AdapterSettings(law="mit2")
    k, beta = 0.9 * TRUE.stiffness, 0.0
    for _ in range(400):  # the slow mode's factor is ~0.94 per update at gamma = 0.5
        believed = map_with(k).with_output_bias(beta, TARGET)
        update = updated_stiffness(k, TARGET, believed.predict(TARGET, COMMAND).next_apex,
                                   two_parameter_sensitivity(believed), measured, TARGET,
                                   0.9 * TRUE.stiffness, settings, output_bias=beta)
        assert update.accepted and update.previous_output_bias == beta
        k, beta = update.stiffness, update.output_bias
    assert k == pytest.approx(TRUE.stiffness, rel=1e-6) and beta == pytest.approx(-0.03, abs=1e-8)
    assert abs(update.error_height) < 1e-9 and abs(update.error_speed) < 1e-8


def test_the_paper_laws_leave_the_output_bias_alone() -> None:
    believed = map_with(0.9 * TRUE.stiffness).with_output_bias(-0.05, TARGET)
    measured = map_with(TRUE.stiffness).predict(TARGET, COMMAND).next_apex
    for law in ("mit", "literal"):
        update = updated_stiffness(believed.params.stiffness, TARGET,
                                   believed.predict(TARGET, COMMAND).next_apex,
                                   two_parameter_sensitivity(believed), measured, TARGET,
                                   TRUE.stiffness, AdapterSettings(law=law), output_bias=-0.05)
        assert update.accepted and update.stiffness != believed.params.stiffness
        assert update.output_bias == update.previous_output_bias == -0.05


@pytest.mark.parametrize("scale", [3.0, 1.9, -0.9])
def test_the_two_parameter_step_is_limited_and_projected_under_a_hostile_error(
        scale: float) -> None:
    """Errors just inside the rejection gate (+190 % and -90 % of z*; a 300 % one is rejected)
    moves neither parameter more than max_step per stride, and a run of them stops at the
    band's edges instead of running away."""
    believed = map_with(TRUE.stiffness)
    predicted = believed.predict(TARGET, COMMAND).next_apex
    hostile = Apex(predicted.height + scale * TARGET.height, predicted.speed)
    settings = AdapterSettings(law="mit2", max_step=0.05, bias_limit=0.2, band=(0.5, 1.5))
    k, beta = TRUE.stiffness, 0.0
    for n in range(100):
        update = updated_stiffness(k, TARGET, predicted, two_parameter_sensitivity(believed),
                                   hostile, TARGET, TRUE.stiffness, settings, output_bias=beta)
        if abs(scale) > settings.max_relative_error:
            assert not update.accepted and "exceeds" in update.reason
            assert (update.stiffness, update.output_bias) == (k, beta)
            return
        assert abs(update.stiffness - k) <= 0.05 * TRUE.stiffness * (1 + 1e-12)
        assert abs(update.output_bias - beta) <= 0.05 + 1e-12
        k, beta = update.stiffness, update.output_bias
        if n == 0:
            assert max(abs(k / TRUE.stiffness - 1.0), abs(beta)) == pytest.approx(0.05)
    assert 0.5 * TRUE.stiffness <= k <= 1.5 * TRUE.stiffness and abs(beta) <= 0.2
    assert abs(beta) == 0.2 or k in (0.5 * TRUE.stiffness, 1.5 * TRUE.stiffness)


def test_the_two_parameter_law_needs_the_output_bias_entry() -> None:
    believed = map_with(0.9 * TRUE.stiffness)
    measured = map_with(TRUE.stiffness).predict(TARGET, COMMAND).next_apex
    update = updated_stiffness(believed.params.stiffness, TARGET,
                               believed.predict(TARGET, COMMAND).next_apex,
                               sensitivity(believed), measured, TARGET, TRUE.stiffness,
                               AdapterSettings(law="mit2"))
    assert not update.accepted and "output-bias sensitivity" in update.reason


@pytest.mark.parametrize("changes", [{"law": "lms"}, {"gain": -0.1}, {"gain": math.nan},
                                     {"max_step": -0.1}, {"bias_limit": math.inf},
                                     {"band": (1.2, 3.0)}, {"max_relative_error": -1.0}])
def test_invalid_settings_name_the_field(changes: dict) -> None:
    with pytest.raises(InvalidParameterError, match=next(iter(changes))):
        AdapterSettings(**changes)
