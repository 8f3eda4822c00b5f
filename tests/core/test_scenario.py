"""Scenarios: the shipped YAML files load, miscalibrations and plant changes apply."""

from __future__ import annotations

import pytest

from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.parameters import nominal_slimpod
from pronk_ros.core.scenario import PlantChange, load_scenario, scenario_names

PAPER = ["nominal", "stiffness_low_20", "damping_low_10", "stiffness_high_20_damping_low_20",
         "bias_minus_5", "bias_plus_5"]


def test_every_paper_experiment_and_ours_ship_as_scenarios() -> None:
    assert set(PAPER + ["stiffness_drift", "payload_step"]) <= set(scenario_names())
    for name in scenario_names():
        scenario = load_scenario(name)
        assert scenario.name == name and scenario.description


def test_map_miscalibration_and_bias() -> None:
    scenario = load_scenario("stiffness_high_20_damping_low_20")
    true = nominal_slimpod().template()
    assert scenario.map_params().stiffness == pytest.approx(1.2 * true.stiffness)
    assert scenario.map_params().damping == pytest.approx(0.8 * true.damping)
    biased = load_scenario("bias_minus_5").approximate_map()
    assert biased.bias_height == pytest.approx(-0.05 * 0.195)
    assert biased.bias_speed == pytest.approx(-0.05 * 1.6)


def test_stiffness_drift_ramps_then_holds() -> None:
    scenario = load_scenario("stiffness_drift")
    k0 = nominal_slimpod().leg_stiffness
    assert scenario.slimpod_params(0).leg_stiffness == k0
    assert scenario.slimpod_params(120).leg_stiffness == pytest.approx(0.85 * k0)
    assert scenario.slimpod_params(230).leg_stiffness == pytest.approx(0.7 * k0)


def test_payload_step_scales_mass_and_inertia_at_once() -> None:
    scenario = load_scenario("payload_step")
    before, after = scenario.slimpod_params(39), scenario.slimpod_params(40)
    assert after.mass == pytest.approx(1.2 * before.mass)
    assert after.inertia == pytest.approx(1.2 * before.inertia)
    assert scenario.with_changes(plant="slip").plant_params(40).mass == pytest.approx(10.8)


def test_scenario_file_by_path_and_errors(tmp_path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text("map_stiffness_error: -0.1\nadapter: {gain: 0.8}\nstrides: 5\n")
    scenario = load_scenario(path)
    assert scenario.name == "mine" and scenario.adapter.gain == 0.8
    path.write_text("map_stiffnes_error: -0.1\n")
    with pytest.raises(InvalidParameterError, match="map_stiffnes_error"):
        load_scenario(path)
    with pytest.raises(InvalidParameterError, match="no scenario"):
        load_scenario("no_such_scenario")
    with pytest.raises(InvalidParameterError, match="strides"):
        load_scenario("nominal").with_changes(strides=0)
    with pytest.raises(InvalidParameterError, match="parameter"):
        PlantChange("length", 0.1, 0, 1)
    with pytest.raises(InvalidParameterError, match="input_set"):
        load_scenario("nominal").with_changes(input_set="hips")


def test_input_set_defaults_to_traction_slip_t_and_loads_from_yaml(tmp_path) -> None:
    assert {load_scenario(name).input_set for name in PAPER} == {"traction"}
    assert load_scenario("stiffness_low_20_radial").input_set == "radial"
    assert load_scenario("stiffness_low_20_torque").input_set == "torque"
    path = tmp_path / "slip_t.yaml"
    path.write_text("input_set: torque\nplant: slip\n")
    assert load_scenario(path).input_set == "torque"


def test_contact_model_is_a_scenario_choice_that_reaches_the_plant(tmp_path) -> None:
    from pronk_ros.core.closed_loop import plant_stride
    from pronk_ros.core.states import Command

    assert {load_scenario(name).contact for name in PAPER} == {"honest"}
    assert load_scenario("stiffness_low_20_bilateral").contact == "bilateral"
    path = tmp_path / "bilateral.yaml"
    path.write_text("contact: bilateral\ninput_set: torque\n")
    bilateral = load_scenario(path)
    honest = bilateral.with_changes(contact="honest")
    assert honest.slimpod_options().unilateral and honest.slimpod_options().friction == 0.8
    assert not bilateral.slimpod_options().unilateral
    assert bilateral.slimpod_options().friction is None
    command = Command(0.457, 0.175, 0.175, 7.0)
    legs = plant_stride(honest, honest.target, command, 0).contact
    pulled = plant_stride(bilateral, honest.target, command, 0).contact
    assert min(leg.min_normal_force for leg in legs) >= 0.0
    assert min(leg.min_normal_force for leg in pulled) < 0.0
    with pytest.raises(InvalidParameterError, match="contact"):
        load_scenario("nominal").with_changes(contact="sticky")


def test_placement_pitch_bias_is_a_scenario_choice_that_reaches_the_plant(tmp_path) -> None:
    """The scenario's bias is the plant's flight placement: the front toe lands after the
    template touchdown with -0.5 degrees, with every toe at it by default."""
    import math

    from pronk_ros.core.closed_loop import plant_stride
    from pronk_ros.core.states import Command

    assert {load_scenario(name).placement_pitch_bias for name in PAPER} == {0.0}
    path = tmp_path / "biased.yaml"
    path.write_text(f"placement_pitch_bias: {math.radians(-0.5)!r}\n")
    biased = load_scenario(path)
    assert biased.embedding_settings().placement_pitch_bias == math.radians(-0.5)
    command = Command(0.44, 0.175, 0.175, 3.27, "proportional")

    def front_lands_late(scenario) -> bool:
        events = plant_stride(scenario, scenario.target, command, 0).events
        touchdowns = {e.leg: e.time for e in events if e.kind == "touchdown"}
        return touchdowns[0] > touchdowns[None]

    assert front_lands_late(biased)
    assert not front_lands_late(biased.with_changes(placement_pitch_bias=0.0))
    with pytest.raises(InvalidParameterError, match="placement_pitch_bias"):
        biased.with_changes(placement_pitch_bias=0.5)


def test_traction_split_weight_is_a_scenario_choice_that_takes_the_stance_off_the_cone(
        tmp_path) -> None:
    """The scenario's friction-aware allocation reaches the stance controller: at X*'s command
    the default holds a torque on a cone bound the whole stance, weight 3 for a small part of
    it (docs/results.md). Off by default."""
    from pronk_ros.core.closed_loop import plant_stride
    from pronk_ros.core.states import Command

    assert {load_scenario(name).traction_split_weight for name in PAPER} == {0.0}
    path = tmp_path / "split.yaml"
    path.write_text("traction_split_weight: 3.0\n")
    split = load_scenario(path)
    assert split.embedding_settings().traction_split_weight == 3.0
    command = Command(0.44, 0.175, 0.175, 3.27, "proportional")

    def on_cone(scenario) -> float:
        return plant_stride(scenario, scenario.target, command, 0).diagnostics["friction_bound"]

    assert on_cone(split.with_changes(traction_split_weight=0.0)) > 0.9
    assert on_cone(split) < 0.3
    with pytest.raises(InvalidParameterError, match="traction_split_weight"):
        split.with_changes(traction_split_weight=-1.0)


def test_stance_legs_hold_a_leg_clear_and_the_template_stays_the_robots(tmp_path) -> None:
    """With the middle leg held up the robot pronks on the front and rear legs, which the
    embedding asks for the robot's three-leg template (3 k_i, as the map plans), and the
    middle leg never touches the ground."""
    from pronk_ros.core.closed_loop import plant_stride
    from pronk_ros.core.states import Command

    assert {load_scenario(name).stance_legs for name in PAPER} == {(True, True, True)}
    path = tmp_path / "two_legs.yaml"
    path.write_text("stance_legs: [true, false, true]\n")
    two = load_scenario(path)
    leg = nominal_slimpod().leg_stiffness
    assert two.slimpod_params().template().stiffness == 3.0 * leg
    assert two.map_params().stiffness == 3.0 * leg
    result = plant_stride(two, two.target, Command(0.52, 0.175, 0.175, 2.6, "proportional"), 0)
    assert result.failure is None
    assert [c.touched for c in result.contact] == [True, False, True]
    assert {e.leg for e in result.events if e.kind == "touchdown"} == {None, 0, 2}
    with pytest.raises(InvalidParameterError, match="stance_legs"):
        two.with_changes(stance_legs=(False, False, False))
