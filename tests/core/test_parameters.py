"""Parameter sets: the nominal robot under both readings, and validation messages."""

from __future__ import annotations

import math

import pytest

from pronk_ros.core.errors import InvalidParameterError, PronkError
from pronk_ros.core.parameters import SlimpodParams, SlipParams, nominal_slimpod, nominal_slip


@pytest.mark.parametrize("reading, k_leg, b_leg", [("P6", 4000.0, 24.0), ("P3", 2000.0, 12.0)])
def test_nominal_robot_under_each_reading(reading: str, k_leg: float, b_leg: float) -> None:
    anchor = nominal_slimpod(reading)  # type: ignore[arg-type]
    assert (anchor.leg_stiffness, anchor.leg_damping) == (k_leg, b_leg)
    assert (anchor.mass, anchor.rest_length, anchor.gravity) == (9.0, 0.175, 9.8)
    assert anchor.inertia == pytest.approx(9.0 * (0.5**2 + 0.1**2) / 12.0)
    assert anchor.hip_offsets == (0.20, 0.0, -0.20) and anchor.leg_count == 3
    template = nominal_slip(reading)  # type: ignore[arg-type]
    assert template == anchor.template()
    assert (template.stiffness, template.damping) == (3 * k_leg, 3 * b_leg)
    assert (template.mass, template.rest_length, template.gravity) == (9.0, 0.175, 9.8)


def test_default_slip_params_are_the_p6_template() -> None:
    assert SlipParams() == nominal_slip("P6") == nominal_slip()


def test_unknown_reading_is_rejected_by_name() -> None:
    with pytest.raises(InvalidParameterError, match=r"reading .*'P4'"):
        nominal_slimpod("P4")  # type: ignore[arg-type]


BAD_SLIP = [(field, value) for field in ("mass", "stiffness", "rest_length", "gravity")
            for value in (0.0, -1.0, math.nan, math.inf)]
BAD_SLIP += [("damping", value) for value in (-0.5, math.nan, math.inf)]


@pytest.mark.parametrize("field, value", BAD_SLIP)
def test_slip_params_reject_bad_values_naming_field_and_value(field: str, value: float) -> None:
    with pytest.raises(InvalidParameterError) as info:
        SlipParams(**{field: value})
    message = str(info.value)
    assert f"SlipParams.{field}" in message and repr(value) in message
    assert isinstance(info.value, ValueError) and isinstance(info.value, PronkError)


def test_zero_damping_is_valid_and_with_changes_validates() -> None:
    assert SlipParams(damping=0.0).damping == 0.0
    changed = nominal_slip().with_changes(stiffness=6000.0)
    assert changed.stiffness == 6000.0 and changed.damping == 72.0
    with pytest.raises(InvalidParameterError, match=r"SlipParams\.mass .*-9\.0"):
        nominal_slip().with_changes(mass=-9.0)


BAD_SLIMPOD = [(field, value) for field in ("mass", "inertia", "rest_length", "gravity",
                                            "leg_stiffness", "torque_limit")
               for value in (0.0, -2.0, math.nan)]
BAD_SLIMPOD += [("leg_damping", -1.0), ("leg_damping", math.inf)]


@pytest.mark.parametrize("field, value", BAD_SLIMPOD)
def test_slimpod_params_reject_bad_values_naming_field_and_value(field: str,
                                                                 value: float) -> None:
    with pytest.raises(InvalidParameterError) as info:
        SlimpodParams(**{field: value})  # type: ignore[arg-type]
    assert f"SlimpodParams.{field}" in str(info.value) and repr(value) in str(info.value)


@pytest.mark.parametrize("offsets, reason", [
    ((0.2, -0.2), "three finite"),
    ((0.2, math.nan, -0.2), "three finite"),
    ((0.0, 0.2, -0.2), "ordered"),
    ((0.2, 0.0, 0.0), "ordered"),
    ((0.8, 0.0, -0.2), "beyond"),
])
def test_slimpod_hip_offsets_are_validated(offsets: tuple[float, ...], reason: str) -> None:
    with pytest.raises(InvalidParameterError, match=reason) as info:
        SlimpodParams(hip_offsets=offsets)  # type: ignore[arg-type]
    assert "SlimpodParams.hip_offsets" in str(info.value)


def test_slimpod_with_changes_and_template_follow_the_legs() -> None:
    anchor = nominal_slimpod().with_changes(leg_stiffness=5000.0, leg_damping=10.0, mass=12.0)
    template = anchor.template()
    assert (template.stiffness, template.damping, template.mass) == (15000.0, 30.0, 12.0)
    with pytest.raises(InvalidParameterError, match="leg_stiffness"):
        anchor.with_changes(leg_stiffness=0.0)
