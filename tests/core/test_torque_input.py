"""The SLIP-T input sets in the closed loop: Slimpod and SLIP, adaptive or not, |lambda|.

With the radial inputs the Slimpod's passive legs touch down 9-15 degrees steeper than theta
(the touchdown geometry), the non-adaptive loop settles ~25 % off target and is unstable, and
the adapter drives k_hat to ~1.4 k. With (theta_td, tau) and r_td = r_lo = l0 the anchor
follows the template closely. The constant-torque tests run on the earlier sessions' bilateral
contact, where they were measured (the constant torque is an ablation now; on the honest
contact it asks for tangential force at touchdown, below); the default, traction inputs on the
honest contact, is tested at the end (numbers measured at P6, V3, gamma 0.5).
"""

from __future__ import annotations

import numpy as np
import pytest

from pronk_ros.core.closed_loop import run_closed_loop
from pronk_ros.core.experiments import RunSummary, run_summary
from pronk_ros.core.scenario import Scenario, load_scenario
from pronk_ros.core.stability import ClosedLoopMap, closed_loop_stability

PAPER = ["nominal", "stiffness_low_20", "damping_low_10", "stiffness_high_20_damping_low_20",
         "bias_minus_5", "bias_plus_5"]
NOMINAL = load_scenario("nominal_torque").with_changes(contact="bilateral")
S2 = load_scenario("stiffness_low_20_torque").with_changes(contact="bilateral")
DEFAULT = load_scenario("nominal")
L0 = 0.175


def _summary(scenario: Scenario, adaptive: bool) -> RunSummary:
    return run_summary(run_closed_loop(scenario, adaptive=adaptive))


def _radius(scenario: Scenario, adaptive: bool) -> float:
    return closed_loop_stability(ClosedLoopMap(scenario, adaptive)).spectral_radius


def test_shipped_torque_scenarios_are_the_paper_ones_with_constant_torque_pinned() -> None:
    """The paper's scenarios take the Slimpod's default, the traction inputs; the ablations
    pin the constant torque and change nothing else."""
    for name in ("nominal", "stiffness_low_20"):
        paper = load_scenario(name)
        ablation = load_scenario(f"{name}_torque")
        assert (paper.input_set, ablation.input_set) == ("traction", "torque")
        assert ablation.with_changes(name=name, description=paper.description,
                                     input_set="traction") == paper
        assert paper.command_bounds().torque_inputs
        assert not paper.with_changes(input_set="radial").command_bounds().torque_inputs


@pytest.mark.parametrize("plant", ["slimpod", "slip"])
def test_every_command_is_a_slip_t_command_and_g_reproduces_the_runner(plant: str) -> None:
    scenario = S2.with_changes(plant=plant, strides=15)
    run = run_closed_loop(scenario)
    bounds = scenario.command_bounds()
    loop = ClosedLoopMap(scenario)
    state, warm = loop.state(scenario.initial), None
    for record in run.records:
        command = record.solution.command
        assert record.solution.feasible
        assert command.r_td == command.r_lo == L0
        assert bounds.torque_min <= command.torque <= bounds.torque_max
        assert command.torque > 0.0  # energy goes in through the hips
        step = loop.step(state, warm)
        assert step.solution == record.solution
        state, warm = step.next_state, step.solution.command


def test_slimpod_non_adaptive_loop_is_near_the_target_and_stable_with_torque_inputs() -> None:
    """Radial inputs: 24.8 % steady error, |lambda| 1.03; torque inputs: 3.5 %, 0.58."""
    radial = _summary(NOMINAL.with_changes(input_set="radial"), False)
    torque = _summary(NOMINAL, False)
    assert not torque.fell and torque.fixed_point
    assert torque.weighted_error < 0.05 < 0.2 < radial.weighted_error
    assert _radius(NOMINAL, False) < 0.7
    assert _radius(NOMINAL.with_changes(input_set="radial"), False) > 1.0


def test_slimpod_adaptation_needs_only_a_small_stiffness_correction_with_torque_inputs() -> None:
    """Radial inputs: 4.3 % error with k_hat = 1.40 k; torque inputs: 1.0 % with 1.05 k."""
    torque = _summary(NOMINAL, True)
    radial = _summary(NOMINAL.with_changes(input_set="radial"), True)
    assert torque.weighted_error < 0.015 and torque.weighted_error < radial.weighted_error
    assert torque.final_stiffness / torque.true_stiffness == pytest.approx(1.05, abs=0.03)
    assert radial.final_stiffness / radial.true_stiffness > 1.3
    assert _radius(NOMINAL, True) < 0.6


def test_slimpod_adaptation_removes_a_20_percent_stiffness_error_with_torque_inputs() -> None:
    fixed, adapted = _summary(S2, False), _summary(S2, True)
    assert fixed.weighted_error > 0.1 and not fixed.fell
    assert adapted.weighted_error < 0.015
    # The MIT rule's rest point does not depend on where k_hat started.
    nominal = _summary(NOMINAL, True)
    assert adapted.final_stiffness == pytest.approx(nominal.final_stiffness, rel=1e-6)


@pytest.mark.parametrize("plant", ["slimpod", "slip"])
@pytest.mark.parametrize("name", PAPER)
def test_paper_scenarios_with_torque_inputs_adaptive_no_worse_and_stable(plant: str,
                                                                        name: str) -> None:
    scenario = load_scenario(name).with_changes(plant=plant, input_set="torque",
                                                contact="bilateral")
    fixed, adapted = _summary(scenario, False), _summary(scenario, True)
    assert not fixed.fell and not adapted.fell
    assert fixed.fixed_point and adapted.fixed_point
    assert adapted.weighted_error <= fixed.weighted_error
    assert adapted.final_stiffness / adapted.true_stiffness == pytest.approx(1.0, abs=0.1)
    radii = np.array([_radius(scenario, False), _radius(scenario, True)])
    assert np.all(radii < 1.0)


def test_slip_torque_loop_tracks_to_the_map_error() -> None:
    scenario = NOMINAL.with_changes(plant="slip")
    fixed, adapted = _summary(scenario, False), _summary(scenario, True)
    assert fixed.weighted_error < 0.02 and adapted.weighted_error < 0.005


def test_on_honest_contact_the_traction_inputs_track_where_a_constant_torque_does_not() -> None:
    """Unilateral legs, mu = 0.8, 30 N m (measured): constant SLIP-T torque 39.4 % / 15.7 %
    (non-adaptive / adaptive), traction (torque proportional to the leg force) 11.3 % / 5.4 %.
    What is left is the pitch moment of the hip torque (see docs/results.md)."""
    assert (DEFAULT.input_set, DEFAULT.contact) == ("traction", "honest")
    constant = _summary(DEFAULT.with_changes(input_set="torque"), False)
    traction = [_summary(DEFAULT, mode) for mode in (False, True)]
    assert not constant.fell and constant.weighted_error > 0.3
    assert not any(run.fell for run in traction)
    assert traction[0].weighted_error < 0.13 and traction[1].weighted_error < 0.06
    assert traction[1].weighted_error < traction[0].weighted_error


def test_friction_is_what_binds_the_traction_loop_on_the_honest_contact() -> None:
    """The same loop with mu = 2 (no other change): 4.1 % / 0.6 % (measured), against
    11.3 % / 5.4 % at mu = 0.8: the cone bounds the opposed torques that hold the pitch."""
    from pronk_ros.core.studies import LimitedScenario

    rough = LimitedScenario(name="nominal", contact="honest", input_set="traction", friction=2.0)
    runs = [_summary(rough, mode) for mode in (False, True)]
    assert runs[0].weighted_error < 0.05 and runs[1].weighted_error < 0.01
