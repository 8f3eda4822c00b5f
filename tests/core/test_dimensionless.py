"""SI <-> dimensionless conversion: the seed's numbers and exact round trips."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pronk_ros.core.dimensionless import (
    Scales,
    apex_from_dimensionless,
    apex_to_dimensionless,
    command_from_dimensionless,
    command_to_dimensionless,
    dimensionless_damping,
    dimensionless_stiffness,
    from_dimensionless_params,
    to_dimensionless_params,
)
from pronk_ros.core.parameters import SlipParams, nominal_slimpod, nominal_slip
from pronk_ros.core.states import Apex, Command


def test_units_of_the_nominal_robot() -> None:
    scales = Scales.of(nominal_slip())
    assert scales.time == pytest.approx(0.13363, abs=1e-5)  # physics.md A, g = 9.8
    assert scales.speed == pytest.approx(1.30958, abs=1e-5)
    assert scales.speed == pytest.approx(scales.length / scales.time, rel=1e-15)
    assert scales.force == pytest.approx(88.2)
    assert scales.torque == pytest.approx(88.2 * 0.175)
    assert scales.energy == scales.torque
    assert scales.stiffness == pytest.approx(88.2 / 0.175)
    assert scales.damping == pytest.approx(9.0 / scales.time)
    assert scales.inertia == pytest.approx(9.0 * 0.175**2)


def test_seed_dimensionless_groups() -> None:
    rhex_leg = SlipParams(stiffness=2000.0, damping=12.0)  # one RHex leg, seed Table 1
    assert dimensionless_stiffness(rhex_leg) == pytest.approx(3.968, abs=5e-4)
    assert dimensionless_damping(rhex_leg) == pytest.approx(0.1782, abs=5e-5)
    p6 = nominal_slip("P6")
    assert dimensionless_stiffness(p6) == pytest.approx(6 * 3.968, abs=3e-3)
    # damping ratio zeta = b_bar / (2 sqrt(r_s)) is the same per leg and summed
    zeta = dimensionless_damping(p6) / (2 * math.sqrt(dimensionless_stiffness(p6)))
    assert zeta == pytest.approx(12.0 / (2 * math.sqrt(2000.0 * 9.0)) * math.sqrt(6), rel=1e-12)
    x_star = apex_to_dimensionless(Apex(0.195, 1.6), Scales.of(p6))
    assert (x_star.height, x_star.speed) == (pytest.approx(1.1143, abs=1e-4),
                                             pytest.approx(1.2218, abs=1e-4))


def test_dimensionless_params_have_unit_mass_length_gravity() -> None:
    params = to_dimensionless_params(nominal_slip("P3"))
    assert (params.mass, params.rest_length, params.gravity) == (1.0, 1.0, 1.0)
    assert params.stiffness == pytest.approx(6000.0 * 0.175 / (9.0 * 9.8), rel=1e-15)
    assert to_dimensionless_params(params) == params


positive = st.floats(1e-3, 1e3)


@settings(max_examples=200, deadline=None)
@given(mass=positive, length=positive, gravity=positive, r_s=positive,
       b_bar=st.floats(0.0, 1e2))
def test_params_round_trip(mass: float, length: float, gravity: float, r_s: float,
                           b_bar: float) -> None:
    scales = Scales(mass=mass, length=length, gravity=gravity)
    params = from_dimensionless_params(r_s, b_bar, scales)
    assert dimensionless_stiffness(params) == pytest.approx(r_s, rel=1e-12)
    assert dimensionless_damping(params) == pytest.approx(b_bar, rel=1e-12, abs=1e-300)
    assert Scales.of(params) == scales
    back = from_dimensionless_params(dimensionless_stiffness(params),
                                     dimensionless_damping(params), scales)
    assert back.stiffness == pytest.approx(params.stiffness, rel=1e-12)
    assert back.damping == pytest.approx(params.damping, rel=1e-12, abs=1e-300)


@settings(max_examples=200, deadline=None)
@given(mass=positive, length=positive, gravity=positive, height=positive,
       speed=st.floats(-1e2, 1e2), pitch=st.floats(-3.0, 3.0), rate=st.floats(-1e2, 1e2),
       position=st.floats(-1e3, 1e3), time=st.floats(0.0, 1e4))
def test_apex_round_trip(mass: float, length: float, gravity: float, height: float,
                         speed: float, pitch: float, rate: float, position: float,
                         time: float) -> None:
    scales = Scales(mass=mass, length=length, gravity=gravity)
    apex = Apex(height, speed, pitch, rate, position, time)
    bar = apex_to_dimensionless(apex, scales)
    assert bar.pitch == pitch and bar.height == pytest.approx(height / length, rel=1e-15)
    back = apex_from_dimensionless(bar, scales)
    for field in ("height", "speed", "pitch", "pitch_rate", "position", "time"):
        assert getattr(back, field) == pytest.approx(getattr(apex, field), rel=1e-12,
                                                     abs=1e-300)


@settings(max_examples=200, deadline=None)
@given(mass=positive, length=positive, gravity=positive, angle=st.floats(-1.5, 1.5),
       r_td=positive, r_lo=positive, torque=st.floats(-1e3, 1e3))
def test_command_round_trip(mass: float, length: float, gravity: float, angle: float,
                            r_td: float, r_lo: float, torque: float) -> None:
    scales = Scales(mass=mass, length=length, gravity=gravity)
    command = Command(angle, r_td, r_lo, torque)
    bar = command_to_dimensionless(command, scales)
    assert bar.angle == angle
    assert bar.torque == pytest.approx(torque / (mass * gravity * length), rel=1e-12,
                                       abs=1e-300)
    back = command_from_dimensionless(bar, scales)
    for field in ("angle", "r_td", "r_lo", "torque"):
        assert getattr(back, field) == pytest.approx(getattr(command, field), rel=1e-12,
                                                     abs=1e-300)


def test_scales_of_the_anchor_template_match_the_anchor() -> None:
    anchor = nominal_slimpod()
    assert Scales.of(anchor.template()) == Scales(anchor.mass, anchor.rest_length,
                                                  anchor.gravity)
