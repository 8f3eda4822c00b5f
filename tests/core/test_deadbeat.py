"""The dead-beat controller: solver properties, closed loop on the SLIP plant, oracle map."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pronk_ros.core.approximate_map import ApproximateMap
from pronk_ros.core.deadbeat import (
    MODES,
    CommandBounds,
    DeadbeatController,
    SolverOptions,
    deadbeat_command,
    plant_return_map,
)
from pronk_ros.core.errors import (
    InfeasibleTargetError,
    InvalidParameterError,
    InvalidStateError,
    PronkError,
)
from pronk_ros.core.parameters import nominal_slip
from pronk_ros.core.slip import simulate_stride
from pronk_ros.core.states import Apex, Command, FailureKind
from tests.core.kernel_cases import evaluate, relative_difference

L0 = 0.175
P6 = nominal_slip("P6")
P3 = nominal_slip("P3")
X_STAR = Apex(height=0.195, speed=1.6)
BOUNDS = CommandBounds()
PERTURBATIONS = [(dz, dv) for dz in (-0.1, 0.0, 0.1) for dv in (-0.1, 0.0, 0.1)
                 if (dz, dv) != (0.0, 0.0)]


def _relative_error(apex: Apex, target: Apex) -> tuple[float, float]:
    return apex.height / target.height - 1.0, apex.speed / target.speed - 1.0


def _within_bounds(command: Command, bounds: CommandBounds = BOUNDS) -> bool:
    eps = 1e-12
    return (bounds.angle_min - eps <= command.angle <= bounds.angle_max + eps
            and bounds.r_td_min - eps <= command.r_td <= bounds.r_td_max + eps
            and bounds.r_lo_min - eps <= command.r_lo <= bounds.r_lo_max + eps)


def _plant_next(apex: Apex, command: Command, params=P6) -> Apex:
    nxt = simulate_stride(apex, command, params).next_apex
    assert nxt is not None
    return nxt


@pytest.mark.parametrize(("params", "bound"), [(P6, (0.0095, 0.0133)), (P3, (0.027, 0.0472))])
def test_one_stride_from_the_target_lands_within_the_map_error(params, bound) -> None:
    # The residual plant error is the map's own prediction error at (X*, u): at most the
    # near-periodic maximum of the accuracy table (physics.md H: P6 0.95 %/1.33 %, P3
    # 2.70 %/4.72 %); physics.md E quotes (+0.8 %, +0.6 %) for P6 and (+0.7 %, +3.0 %) for P3.
    fmap = ApproximateMap(params)
    solution = deadbeat_command(X_STAR, X_STAR, fmap)
    assert solution.feasible and solution.residual < 1e-10
    assert solution.command.r_lo == L0
    nxt = _plant_next(X_STAR, solution.command, params)
    ez, ev = _relative_error(nxt, X_STAR)
    assert abs(ez) <= bound[0] and abs(ev) <= bound[1]
    assert ez > 0.0 and ev > 0.0


@pytest.mark.parametrize(("dz", "dv"), PERTURBATIONS)
def test_perturbed_apex_returns_within_two_percent_in_three_strides(dz: float, dv: float) -> None:
    controller = DeadbeatController(ApproximateMap(P6), X_STAR)
    apex = Apex(X_STAR.height * (1.0 + dz), X_STAR.speed * (1.0 + dv))
    errors = []
    for _ in range(3):
        solution = controller.command(apex)
        assert solution.feasible
        apex = _plant_next(apex, solution.command)
        errors.append(max(map(abs, _relative_error(apex, X_STAR))))
    assert min(errors) < 0.02 and errors[-1] < 0.02


@pytest.mark.parametrize(("dz", "dv"), [(0.1, -0.1), (-0.1, 0.1)])
def test_p3_closed_loop_settles_at_the_map_error(dz: float, dv: float) -> None:
    controller = DeadbeatController(ApproximateMap(P3), X_STAR)
    apex = Apex(X_STAR.height * (1.0 + dz), X_STAR.speed * (1.0 + dv))
    for _ in range(4):
        apex = _plant_next(apex, controller.command(apex).command, P3)
    ez, ev = _relative_error(apex, X_STAR)
    assert abs(ez) < 0.015 and abs(ev) < 0.035


@pytest.mark.parametrize(("dz", "dv"), [(0.0, 0.0), (0.1, -0.1), (-0.1, 0.1)])
def test_oracle_map_lands_on_the_target_in_one_stride(dz: float, dv: float) -> None:
    oracle = plant_return_map(P6)
    apex = Apex(X_STAR.height * (1.0 + dz), X_STAR.speed * (1.0 + dv))
    solution = deadbeat_command(apex, X_STAR, oracle)
    assert solution.feasible
    ez, ev = _relative_error(_plant_next(apex, solution.command), X_STAR)
    assert abs(ez) < 1e-6 and abs(ev) < 1e-6


def test_oracle_fixed_point_command_matches_the_verified_value() -> None:
    # physics.md E, P6 with r_lo > r_td: theta = 19.82 deg, r_td = 0.9219 l0.
    solution = deadbeat_command(X_STAR, X_STAR, plant_return_map(P6))
    assert math.degrees(solution.command.angle) == pytest.approx(19.82, abs=0.01)
    assert solution.command.r_td / L0 == pytest.approx(0.9219, abs=1e-4)


def test_warm_start_needs_fewer_evaluations_than_a_cold_solve() -> None:
    fmap = ApproximateMap(P6)
    cold = deadbeat_command(Apex(0.2, 1.55), X_STAR, fmap)
    previous = deadbeat_command(X_STAR, X_STAR, fmap).command
    warm = deadbeat_command(Apex(0.2, 1.55), X_STAR, fmap, initial=previous)
    assert cold.feasible and warm.feasible
    assert warm.evaluations < cold.evaluations
    assert warm.command.angle == pytest.approx(cold.command.angle, abs=1e-9)
    assert warm.command.r_td == pytest.approx(cold.command.r_td, abs=1e-11)


def test_controller_keeps_the_warm_start_and_forgets_it_on_reset() -> None:
    controller = DeadbeatController(ApproximateMap(P6), X_STAR)
    first = controller.command(X_STAR)
    assert controller.last is first
    second = controller.command(Apex(0.2, 1.55))
    assert second.evaluations < first.evaluations
    controller.reset()
    assert controller.last is None


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(height=st.floats(0.185, 0.275), speed=st.floats(1.3096, 1.9644),
       dz=st.floats(-0.1, 0.1), dv=st.floats(-0.1, 0.1), reading=st.sampled_from(["P6", "P3"]))
def test_random_targets_in_the_table_2_region_are_reached(height: float, speed: float,
                                                          dz: float, dv: float,
                                                          reading: str) -> None:
    target = Apex(height, speed)
    apex = Apex(height * (1.0 + dz), speed * (1.0 + dv))
    solution = deadbeat_command(apex, target, ApproximateMap(nominal_slip(reading)))
    assert solution.feasible, solution
    assert solution.residual <= 1e-8 and _within_bounds(solution.command)
    assert solution.predicted_apex is not None
    assert solution.predicted_apex.height == pytest.approx(height, rel=1e-8)


@settings(max_examples=25, deadline=None)
@given(height=st.floats(0.09, 1.0), speed=st.floats(0.05, 6.0))
def test_any_meaningful_target_gives_a_bounded_finite_answer(height: float,
                                                             speed: float) -> None:
    solution = deadbeat_command(X_STAR, Apex(height, speed), ApproximateMap(P6))
    assert _within_bounds(solution.command)
    assert math.isfinite(solution.residual)
    assert solution.feasible == (solution.residual <= 1e-8)


@pytest.mark.parametrize("target", [Apex(0.195, 6.0), Apex(0.6, 1.6), Apex(0.195, 0.2),
                                    Apex(0.16, 1.0)])
def test_unreachable_target_returns_a_flagged_best_effort(target: Apex) -> None:
    fmap = ApproximateMap(P6)
    solution = deadbeat_command(X_STAR, target, fmap)
    assert not solution.feasible
    assert math.isfinite(solution.residual) and solution.residual > 1e-3
    assert _within_bounds(solution.command) and solution.failure is None
    assert solution.predicted_apex is not None
    # The best effort is a local minimum: small moves of the free inputs do not improve it.
    for d_angle, d_rtd in ((1e-3, 0.0), (-1e-3, 0.0), (0.0, 1e-3 * L0), (0.0, -1e-3 * L0)):
        c = solution.command
        angle = min(max(c.angle + d_angle, BOUNDS.angle_min), BOUNDS.angle_max)
        r_td = min(max(c.r_td + d_rtd, BOUNDS.r_td_min), BOUNDS.r_td_max)
        z, yd, failure = fmap(X_STAR.height, X_STAR.speed, angle, r_td, c.r_lo)
        if failure is None:
            moved = math.hypot(z / target.height - 1.0, yd / target.speed - 1.0)
            assert moved >= solution.residual * (1.0 - 1e-9)


@pytest.mark.parametrize("mode", MODES)
def test_state_from_which_no_stride_completes_reports_the_failure(mode: str) -> None:
    solution = deadbeat_command(Apex(0.08, 1.6), X_STAR, ApproximateMap(P6), mode=mode)
    assert not solution.feasible and solution.predicted_apex is None
    assert solution.failure is FailureKind.NO_TOUCHDOWN and solution.residual == math.inf
    # The fallback: the shallowest, longest leg of the box.
    assert solution.command == Command(math.radians(2.0), L0, L0)


def test_nan_and_negative_inputs_raise_typed_errors() -> None:
    with pytest.raises(InvalidStateError):
        deadbeat_command(Apex(math.nan, 1.6), X_STAR, ApproximateMap(P6))
    with pytest.raises(InvalidStateError):
        deadbeat_command(X_STAR, Apex(0.195, math.nan), ApproximateMap(P6))
    with pytest.raises(InvalidStateError):
        Apex(-0.1, 1.6)


@pytest.mark.parametrize("target", [Apex(0.195, 0.0), Apex(0.195, -1.0), Apex(0.05, 1.6)])
def test_meaningless_targets_raise_infeasible_target(target: Apex) -> None:
    with pytest.raises(InfeasibleTargetError) as info:
        deadbeat_command(X_STAR, target, ApproximateMap(P6))
    assert isinstance(info.value, PronkError) and isinstance(info.value, ValueError)


@pytest.mark.parametrize("changes", [
    {"angle_min": 0.0}, {"angle_min": 0.5, "angle_max": 0.4}, {"angle_max": math.pi / 2},
    {"r_td_min": 0.2}, {"rest_length": 0.2}, {"r_lo_max": math.nan},
])
def test_bad_bounds_are_rejected(changes: dict[str, float]) -> None:
    with pytest.raises(InvalidParameterError):
        CommandBounds(**changes)


def test_bad_mode_and_options_are_rejected() -> None:
    with pytest.raises(InvalidParameterError, match="mode"):
        deadbeat_command(X_STAR, X_STAR, ApproximateMap(P6), mode="free")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError):
        SolverOptions(step=0.0)


def test_bounds_for_another_leg_scale_with_the_rest_length() -> None:
    bounds = CommandBounds.for_leg(0.35, r_lo=(0.7, 1.05))
    assert bounds.r_td_max == pytest.approx(0.35) and bounds.r_lo_max == pytest.approx(0.3675)
    assert bounds.rest_length == 0.35
    assert bounds.lowest_touchdown_height == pytest.approx(0.7 * 0.35 * math.cos(math.pi / 4))


def test_regularised_mode_reaches_the_target_near_its_reference() -> None:
    fmap = ApproximateMap(P6)
    bounds = CommandBounds.for_leg(L0, r_lo=(0.7, 1.05))
    pinned = deadbeat_command(X_STAR, X_STAR, fmap, bounds=bounds)
    free = deadbeat_command(X_STAR, X_STAR, fmap, bounds=bounds, mode="regularised")
    assert free.feasible and _within_bounds(free.command, bounds)
    # Started from (and regularised towards) the pinned solution, it stays there.
    assert free.command.r_lo == pytest.approx(L0, abs=1e-6)
    assert free.command.angle == pytest.approx(pinned.command.angle, abs=1e-5)
    # A reference with a longer lift-off leg pulls the solution along the solution family.
    reference = Command(pinned.command.angle, pinned.command.r_td, 1.03 * L0)
    moved = deadbeat_command(X_STAR, X_STAR, fmap, bounds=bounds, mode="regularised",
                             reference=reference, initial=reference)
    assert moved.feasible
    assert 1.01 * L0 < moved.command.r_lo <= 1.05 * L0
    assert moved.command.r_td > pinned.command.r_td


def test_output_bias_shifts_the_landing_point_by_the_bias() -> None:
    # The seed's "bc" experiment: a map whose output reads 5 % low makes the controller aim
    # 5 % high, so the plant lands about 5 % above the target.
    fmap = ApproximateMap(P6).with_output_bias(-0.05, X_STAR)
    solution = deadbeat_command(X_STAR, X_STAR, fmap)
    assert solution.feasible
    ez, ev = _relative_error(_plant_next(X_STAR, solution.command), X_STAR)
    assert 0.03 < ez < 0.08 and 0.03 < ev < 0.08


# The torque (SLIP-T) input set: u = (theta_td, tau), r_td = r_lo = l0.
TORQUE = CommandBounds(input_set="torque")


def _torque_command_in_bounds(command: Command, bounds: CommandBounds = TORQUE) -> bool:
    eps = 1e-12
    return (command.r_td == command.r_lo == bounds.rest_length
            and bounds.angle_min - eps <= command.angle <= bounds.angle_max + eps
            and bounds.torque_min - eps <= command.torque <= bounds.torque_max + eps)


def test_oracle_torque_command_matches_the_verified_slip_t_fixed_point() -> None:
    # physics.md D.1 and E: at X* with r_td = r_lo = l0, theta = 26.17 deg, tau = 7.00 N m (P6).
    solution = deadbeat_command(X_STAR, X_STAR, plant_return_map(P6), bounds=TORQUE)
    assert solution.feasible and _torque_command_in_bounds(solution.command)
    assert math.degrees(solution.command.angle) == pytest.approx(26.17, abs=0.01)
    assert solution.command.torque == pytest.approx(7.00, abs=0.01)


@pytest.mark.parametrize(("params", "bound"), [(P6, 0.012), (P3, 0.03)])
def test_torque_inputs_land_within_the_map_error(params, bound: float) -> None:
    # The one-stride plant error from X* is the map's own error at the SLIP-T command (its
    # near-periodic maxima on the SLIP-T grid are 1.5 % (P6) and 3.2 % (P3)).
    solution = deadbeat_command(X_STAR, X_STAR, ApproximateMap(params), bounds=TORQUE)
    assert solution.feasible and solution.residual < 1e-10
    assert _torque_command_in_bounds(solution.command) and solution.command.torque > 0.0
    ez, ev = _relative_error(_plant_next(X_STAR, solution.command, params), X_STAR)
    assert max(abs(ez), abs(ev)) < bound


@pytest.mark.parametrize(("dz", "dv"), PERTURBATIONS)
def test_torque_controller_returns_a_perturbed_apex_to_the_map_error(dz: float,
                                                                     dv: float) -> None:
    controller = DeadbeatController(ApproximateMap(P6), X_STAR, bounds=TORQUE)
    apex = Apex(X_STAR.height * (1.0 + dz), X_STAR.speed * (1.0 + dv))
    for _ in range(3):
        solution = controller.command(apex)
        assert solution.feasible and _torque_command_in_bounds(solution.command)
        apex = _plant_next(apex, solution.command)
    assert max(map(abs, _relative_error(apex, X_STAR))) < 0.015


def test_torque_warm_start_needs_fewer_evaluations_than_a_cold_solve() -> None:
    fmap = ApproximateMap(P6)
    cold = deadbeat_command(Apex(0.2, 1.55), X_STAR, fmap, bounds=TORQUE)
    previous = deadbeat_command(X_STAR, X_STAR, fmap, bounds=TORQUE).command
    warm = deadbeat_command(Apex(0.2, 1.55), X_STAR, fmap, bounds=TORQUE, initial=previous)
    assert cold.feasible and warm.feasible
    assert warm.evaluations < cold.evaluations
    assert warm.command.angle == pytest.approx(cold.command.angle, abs=1e-9)
    assert warm.command.torque == pytest.approx(cold.command.torque, abs=1e-8)
    # A radial command is a valid warm start too (its angle and zero torque).
    radial = deadbeat_command(X_STAR, X_STAR, fmap).command
    assert deadbeat_command(Apex(0.2, 1.55), X_STAR, fmap, bounds=TORQUE,
                            initial=radial).feasible


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(height=st.floats(0.185, 0.275), speed=st.floats(1.3096, 1.9644),
       dz=st.floats(-0.1, 0.1), dv=st.floats(-0.1, 0.1), reading=st.sampled_from(["P6", "P3"]))
@example(height=0.2734375, speed=1.5, dz=-0.0625, dv=-0.0625, reading="P6")
def test_torque_inputs_reach_random_table_2_targets(height: float, speed: float, dz: float,
                                                    dv: float, reading: str) -> None:
    """Reached, or out of reach only by the torque bound: then the best effort sits on it and a
    wider bound reaches the target (e.g. z* = 0.273 m from 6 % below needs 20.1 N m)."""
    target = Apex(height, speed)
    apex = Apex(height * (1.0 + dz), speed * (1.0 + dv))
    fmap = ApproximateMap(nominal_slip(reading))
    solution = deadbeat_command(apex, target, fmap, bounds=TORQUE)
    assert _torque_command_in_bounds(solution.command)
    if not solution.feasible:
        assert abs(solution.command.torque) == TORQUE.torque_max, solution
        wide = replace(TORQUE, torque_min=-3.0 * TORQUE.torque_max,
                       torque_max=3.0 * TORQUE.torque_max)
        assert deadbeat_command(apex, target, fmap, bounds=wide).feasible, solution


def test_torque_bounds_saturate_into_a_flagged_best_effort() -> None:
    # X* needs about 7 N m; with |tau| <= 2 N m the best effort sits on the torque bound.
    bounds = CommandBounds(input_set="torque", torque_min=-2.0, torque_max=2.0)
    fmap = ApproximateMap(P6)
    solution = deadbeat_command(X_STAR, X_STAR, fmap, bounds=bounds)
    assert not solution.feasible and solution.residual > 1e-3
    assert _torque_command_in_bounds(solution.command, bounds)
    assert solution.command.torque == pytest.approx(2.0, abs=1e-12)


def test_torque_solve_below_the_rest_length_steepens_the_touchdown_angle() -> None:
    # From an apex below l0 the pinned leg touches down only at a steep enough angle.
    apex = Apex(0.172, 1.6)
    solution = deadbeat_command(apex, X_STAR, ApproximateMap(P6), bounds=TORQUE)
    assert solution.predicted_apex is not None
    assert L0 * math.cos(solution.command.angle) < apex.height
    assert _torque_command_in_bounds(solution.command)


def test_torque_input_set_bounds_and_modes() -> None:
    assert CommandBounds().input_set == "radial" and not CommandBounds().torque_inputs
    bounds = CommandBounds.for_leg(0.35, torque=(-5.0, 15.0), input_set="torque")
    assert bounds.torque_inputs and (bounds.torque_min, bounds.torque_max) == (-5.0, 15.0)
    assert bounds.lowest_touchdown_height == pytest.approx(0.35 * math.cos(math.pi / 4))
    # The radial default solves with zero torque, as before.
    assert deadbeat_command(X_STAR, X_STAR, ApproximateMap(P6)).command.torque == 0.0
    with pytest.raises(InvalidParameterError, match="regularised|pinned"):
        deadbeat_command(X_STAR, X_STAR, ApproximateMap(P6), bounds=TORQUE, mode="regularised")
    with pytest.raises(InvalidParameterError, match="input_set"):
        CommandBounds(input_set="hips")  # type: ignore[arg-type]
    for low, high in ((1.0, 1.0), (2.0, -2.0), (math.nan, 1.0)):
        with pytest.raises(InvalidParameterError):
            CommandBounds(torque_min=low, torque_max=high)


def test_oracle_return_map_runs_the_slip_t_plant() -> None:
    oracle = plant_return_map(P6)
    command = Command(math.radians(26.17), L0, L0, 7.0)
    z, yd, failure = oracle(X_STAR.height, X_STAR.speed, command.angle, L0, L0, 7.0)
    nxt = _plant_next(X_STAR, command)
    assert failure is None and (z, yd) == (nxt.height, nxt.speed)
    assert oracle(X_STAR.height, X_STAR.speed, command.angle, L0, L0)[1] < yd


def test_compiled_map_and_solver_match_their_source_interpreted() -> None:
    """The numba kernels (map, stiffness sensitivity, stance passes, dead-beat solve on the map
    and on the plant) against the same source run by Python (NUMBA_DISABLE_JIT=1)."""
    root = Path(__file__).resolve().parents[2]
    done = subprocess.run([sys.executable, "-m", "tests.core.kernel_cases"], cwd=root,
                          env=dict(os.environ, NUMBA_DISABLE_JIT="1"), capture_output=True,
                          text=True, check=True, timeout=600)
    interpreted = json.loads(done.stdout)
    compiled = evaluate()
    assert sum(row[2] is None for row in compiled["map"]) > 20  # completed strides
    assert len({row[2] for row in compiled["map"]}) >= 4  # and several failure kinds
    assert sum(row[5] for row in compiled["solve"]) > 20  # dead-beat solves
    for key in compiled:
        assert relative_difference(compiled[key], interpreted[key]) <= 1e-12, key


def test_the_solver_rejects_a_predictor_it_cannot_compile() -> None:
    fmap = ApproximateMap(P6)
    with pytest.raises(InvalidParameterError, match="inverts an ApproximateMap"):
        deadbeat_command(X_STAR, X_STAR, lambda *x: fmap(*x))


# --- The traction input set (SLIP-T with the proportional torque law) -----------------------

def test_traction_solve_returns_proportional_commands_within_the_friction_bound() -> None:
    from pronk_ros.core.deadbeat import TRACTION_RATIO

    bound = TRACTION_RATIO * P6.mass * P6.gravity * L0
    bounds = CommandBounds.for_leg(L0, torque=(-bound, bound), input_set="traction")
    assert bounds.torque_inputs and bounds.torque_law == "proportional"
    fmap = ApproximateMap(P6, torque_law="proportional")
    solution = deadbeat_command(X_STAR, X_STAR, fmap, bounds=bounds)
    command = solution.command
    assert solution.feasible and command.torque_law == "proportional"
    assert command.r_td == command.r_lo == L0
    assert 0.0 < command.torque < bound
    predicted = fmap.predict(X_STAR, command).next_apex
    assert solution.predicted_apex is not None and predicted is not None
    assert solution.predicted_apex.speed == pytest.approx(predicted.speed, rel=1e-12)
    oracle = deadbeat_command(X_STAR, X_STAR, plant_return_map(P6, "proportional"),
                              bounds=bounds)
    assert oracle.feasible
    nxt = _plant_next(X_STAR, oracle.command)
    assert max(map(abs, _relative_error(nxt, X_STAR))) < 1e-8


def test_a_predictor_of_the_other_torque_law_is_refused() -> None:
    traction = CommandBounds.for_leg(L0, input_set="traction")
    with pytest.raises(InvalidParameterError, match="proportional torques"):
        deadbeat_command(X_STAR, X_STAR, ApproximateMap(P6), bounds=traction)
    with pytest.raises(InvalidParameterError, match="constant torques"):
        deadbeat_command(X_STAR, X_STAR, ApproximateMap(P6, torque_law="proportional"),
                         bounds=CommandBounds.for_leg(L0, input_set="torque"))
