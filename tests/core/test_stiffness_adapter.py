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
    with pytest.raises(InvalidParameterError, match="per adapted parameter"):
        PredictionSensitivity((1e-5, 2e-5), (3e-5, 4e-5))


@pytest.mark.parametrize("changes", [{"law": "lms"}, {"gain": -0.1}, {"gain": math.nan},
                                     {"band": (1.2, 3.0)}, {"max_relative_error": -1.0}])
def test_invalid_settings_name_the_field(changes: dict) -> None:
    with pytest.raises(InvalidParameterError, match=next(iter(changes))):
        AdapterSettings(**changes)
