"""The closed-loop return map G, its fixed points and |lambda|_max (stability.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pronk_ros.core.closed_loop import ClosedLoopRun, run_closed_loop
from pronk_ros.core.errors import InvalidParameterError, InvalidStateError
from pronk_ros.core.scenario import PlantChange, Scenario, load_scenario
from pronk_ros.core.stability import (
    ClosedLoopMap,
    ClosedLoopStep,
    Stability,
    closed_loop_fixed_point,
    closed_loop_stability,
    derived_linearisation,
)
from pronk_ros.core.states import Command
from pronk_ros.core.stiffness_adapter import AdapterSettings

#: Pinned to the seed-literal radial inputs (the Slimpod's ablation, SLIP's default) on the
#: bilateral contact (an ablation too), where the stability these tests document was measured;
#: the default's (traction SLIP-T, honest contact) is in tests/core/test_torque_input.py.
NOMINAL = load_scenario("nominal").with_changes(input_set="radial", contact="bilateral")
SLIP = NOMINAL.with_changes(plant="slip")
S2 = load_scenario("stiffness_low_20_radial").with_changes(contact="bilateral")


def with_gain(scenario: Scenario, gain: float) -> Scenario:
    return scenario.with_changes(adapter=AdapterSettings(gain=gain))


@pytest.mark.parametrize("plant", ["slip", "slimpod"])
@pytest.mark.parametrize("adaptive", [False, True])
def test_iterating_g_reproduces_the_runner_exactly(plant: str, adaptive: bool) -> None:
    scenario = S2.with_changes(plant=plant, strides=25)
    run = run_closed_loop(scenario, adaptive=adaptive)
    loop = ClosedLoopMap(scenario, adaptive)
    state, warm = loop.state(scenario.initial), None
    for record in run.records:
        # Bitwise: G drops only position and time, which no stride depends on.
        assert np.array_equal(state, loop.state(record.apex, record.stiffness))
        step = loop.step(state, warm)
        assert step.solution == record.solution
        measured = record.result.next_apex
        assert measured is not None
        assert (step.next_state[0], step.next_state[1]) == (measured.height, measured.speed)
        state, warm = step.next_state, step.solution.command
    if adaptive:
        assert loop.stiffness(state) != run.records[0].stiffness


class CountingLoop(ClosedLoopMap):
    """The loop, counting its evaluations of G."""

    evaluations: list[int] = []

    def step(self, state: np.ndarray, warm: Command | None = None) -> ClosedLoopStep:
        self.evaluations.append(1)
        return super().step(state, warm)


def _stability_and_strides(scenario: Scenario, adaptive: bool, run: ClosedLoopRun | None
                           ) -> tuple[Stability, int]:
    CountingLoop.evaluations.clear()
    stability = closed_loop_stability(CountingLoop(scenario, adaptive), run=run)
    return stability, len(CountingLoop.evaluations)


@pytest.mark.parametrize("plant", ["slip", "slimpod"])
@pytest.mark.parametrize("adaptive", [False, True])
@pytest.mark.parametrize("strides", [6, 200])
def test_a_shared_run_gives_the_same_stability_with_fewer_strides(
        plant: str, adaptive: bool, strides: int) -> None:
    scenario = S2.with_changes(plant=plant)
    alone, strides_alone = _stability_and_strides(scenario, adaptive, None)
    run = run_closed_loop(scenario, adaptive=adaptive, strides=strides)
    shared, strides_shared = _stability_and_strides(scenario, adaptive, run)
    assert np.array_equal(shared.jacobian, alone.jacobian)
    assert np.array_equal(shared.fixed_point.state, alone.fixed_point.state)
    assert (shared.fixed_point.iterations, shared.fixed_point.attracting,
            shared.fixed_point.command) == (alone.fixed_point.iterations,
                                            alone.fixed_point.attracting,
                                            alone.fixed_point.command)
    # All the run's strides but its last are not rerun (the search takes fewer than 200).
    reused = min(strides - 1, alone.fixed_point.iterations)
    assert alone.fixed_point.iterations > 6
    assert strides_shared == strides_alone - reused


def test_a_run_is_shared_only_while_the_plant_is_the_loops() -> None:
    change = PlantChange("stiffness", -0.2, 3, 3)
    scenario = SLIP.with_changes(plant_changes=(change,))
    alone, strides_alone = _stability_and_strides(scenario, True, None)
    shared, strides_shared = _stability_and_strides(scenario, True,
                                                    run_closed_loop(scenario, strides=50))
    assert np.array_equal(shared.jacobian, alone.jacobian)
    assert strides_shared == strides_alone - 3


def test_a_run_of_another_loop_is_refused() -> None:
    run = run_closed_loop(SLIP, adaptive=False, strides=5)
    for loop, start in [(ClosedLoopMap(SLIP), None),
                        (ClosedLoopMap(SLIP.with_changes(target_speed=1.1), False), None),
                        (ClosedLoopMap(SLIP, False), np.array([0.3, 1.0]))]:
        with pytest.raises(InvalidParameterError):
            closed_loop_fixed_point(loop, start, run=run)
    loop = ClosedLoopMap(SLIP, False)
    with pytest.raises(InvalidParameterError):
        closed_loop_stability(loop, closed_loop_fixed_point(loop), run=run)


@pytest.mark.parametrize("scenario", [SLIP, NOMINAL], ids=["slip", "slimpod"])
def test_loops_of_other_gains_share_their_strides_and_give_the_same_stability(
        scenario: Scenario) -> None:
    loop = ClosedLoopMap(scenario)
    point = closed_loop_fixed_point(loop)
    strides = []
    for gain in (0.5, 2.5, 0.5):
        shared = closed_loop_stability(loop.with_gain(gain), point)
        other = scenario.with_changes(adapter=replace(scenario.adapter, gain=gain))
        alone = closed_loop_stability(ClosedLoopMap(other), point)
        assert np.array_equal(shared.jacobian, alone.jacobian)
        assert np.array_equal(shared.fixed_point.state, alone.fixed_point.state)
        assert shared.fixed_point.command == alone.fixed_point.command
        assert loop._strides is not None
        strides.append(len(loop._strides))
    # One stride at the fixed point and 2 per coordinate; a gain seen before runs none.
    assert strides[0] == 1 + 2 * len(loop.coordinates)
    assert strides[2] == strides[1]


def test_coordinates_follow_plant_and_adaptation() -> None:
    assert ClosedLoopMap(SLIP).coordinates == ("height", "speed", "stiffness")
    assert ClosedLoopMap(SLIP, False).coordinates == ("height", "speed")
    assert ClosedLoopMap(NOMINAL).coordinates == ("height", "speed", "stiffness", "pitch",
                                                  "pitch_rate")
    assert ClosedLoopMap(NOMINAL, False).stiffness(np.zeros(4)) == 12000.0


@pytest.mark.parametrize("scenario", [SLIP, NOMINAL], ids=["slip", "slimpod"])
def test_fixed_point_is_one(scenario: Scenario) -> None:
    loop = ClosedLoopMap(scenario)
    point = closed_loop_fixed_point(loop)
    step = loop.step(point.state, point.command)
    assert np.max(np.abs(step.next_state - point.state) / loop.scales) < 1e-10
    assert point.residual < 1e-10 and point.attracting


@pytest.mark.parametrize("gain, expected", [(0.1, 0.90), (0.5, 0.49), (1.5, 0.44),
                                            (1.9, 0.85)])
def test_slip_adaptive_radius_is_one_minus_gamma(gain: float, expected: float) -> None:
    """physics.md F: |lambda|max ~ |1 - gamma|, measured 0.90, 0.49, 0.44, 0.85 at P6."""
    point = closed_loop_fixed_point(ClosedLoopMap(SLIP))
    radius = closed_loop_stability(ClosedLoopMap(with_gain(SLIP, gain)), point).spectral_radius
    assert radius == pytest.approx(expected, abs=0.02)


def test_slip_loop_is_unstable_beyond_gamma_two() -> None:
    """physics.md F: at gamma = 2.2 the loop diverges; the fixed point itself still exists."""
    point = closed_loop_fixed_point(ClosedLoopMap(SLIP))
    stability = closed_loop_stability(ClosedLoopMap(with_gain(SLIP, 2.2)), point)
    assert stability.spectral_radius > 1.1 and not stability.stable
    # The unstable eigenvalue is the k_hat mode flipping sign every stride.
    assert stability.eigenvalues[0].real < -1.0


def test_slip_non_adaptive_radius_matches_the_design_note() -> None:
    """physics.md F: 0.04 with a matched map, 0.15 with k_hat = 0.8 k."""
    assert closed_loop_stability(ClosedLoopMap(SLIP, False)).spectral_radius == pytest.approx(
        0.04, abs=0.005)
    s2 = S2.with_changes(plant="slip")
    assert closed_loop_stability(ClosedLoopMap(s2, False)).spectral_radius == pytest.approx(
        0.15, abs=0.01)


def test_newton_finds_the_unstable_slimpod_fixed_point_iteration_misses() -> None:
    """The non-adaptive Slimpod loop at X* flips (a period-2 pitch/speed mode, |lambda| > 1):
    iterating never converges, Newton still finds the fixed point, and a 1e-6 kick grows."""
    loop = ClosedLoopMap(NOMINAL, False)
    stability = closed_loop_stability(loop)
    point = stability.fixed_point
    assert not point.attracting and point.residual < 1e-10
    assert stability.spectral_radius > 1.0 and stability.eigenvalues[0].real < -1.0
    state = point.state + 1e-6 * loop.scales * np.array([1.0, 0.0, 0.0, 0.0])
    warm = point.command
    for _ in range(300):
        step = loop.step(state, warm)
        state, warm = step.next_state, step.solution.command
    assert np.max(np.abs(state - point.state) / loop.scales) > 1e-4


def test_adaptation_stabilises_the_slimpod_at_the_nominal_target() -> None:
    adaptive = closed_loop_stability(ClosedLoopMap(NOMINAL))
    assert adaptive.stable and 0.8 < adaptive.spectral_radius < 0.9


def test_slimpod_gain_band_ends_between_2_5_and_3_5() -> None:
    point = closed_loop_fixed_point(ClosedLoopMap(NOMINAL))
    radius = {g: closed_loop_stability(ClosedLoopMap(with_gain(NOMINAL, g)),
                                       point).spectral_radius for g in (0.1, 2.5, 3.5)}
    assert radius[0.1] < 1.0 and radius[2.5] < 1.0 < radius[3.5]


def test_jacobian_does_not_depend_on_the_difference_step() -> None:
    loop = ClosedLoopMap(NOMINAL)
    point = closed_loop_fixed_point(loop)
    fine = closed_loop_stability(loop, point, relative_step=1e-6)
    coarse = closed_loop_stability(loop, point, relative_step=1e-5)
    assert np.abs(fine.eigenvalues) == pytest.approx(np.abs(coarse.eigenvalues), abs=1e-3)


def test_a_falling_stride_raises() -> None:
    loop = ClosedLoopMap(SLIP.with_changes(map_stiffness_error=-0.8))
    state = loop.state(SLIP.initial)
    with pytest.raises(InvalidStateError, match="falls"):
        for _ in range(3):
            state = loop(state)


def test_no_fixed_point_raises() -> None:
    with pytest.raises(InvalidStateError):
        closed_loop_fixed_point(ClosedLoopMap(SLIP.with_changes(map_stiffness_error=-0.8)))


def test_bad_arguments_raise() -> None:
    loop = ClosedLoopMap(SLIP)
    with pytest.raises(InvalidParameterError):
        closed_loop_fixed_point(loop, iterations=0)
    with pytest.raises(InvalidParameterError):
        closed_loop_stability(loop, relative_step=0.0)
    point = closed_loop_fixed_point(ClosedLoopMap(SLIP, False))
    with pytest.raises(InvalidParameterError, match="coordinates"):
        closed_loop_stability(loop, point)


def two_parameter(scenario: Scenario, gain: float = 0.5) -> Scenario:
    return scenario.with_changes(adapter=AdapterSettings(law="mit2", gain=gain))


@pytest.mark.parametrize("scenario", [SLIP, NOMINAL.with_changes(input_set="torque")],
                         ids=["slip", "slimpod"])
def test_the_two_parameter_derivation_is_the_finite_difference_jacobian(
        scenario: Scenario) -> None:
    """At the two-parameter rest point e = 0, so J = [[dX/dxi], [[0 I] + K dE/dxi]] is exact:
    its parameter rows, assembled from the law's gain K, equal G's differenced ones."""
    loop = ClosedLoopMap(two_parameter(scenario))
    assert loop.coordinates[2:4] == ("stiffness", "output_bias")
    stability = closed_loop_stability(loop)
    derived = derived_linearisation(loop, stability.fixed_point)
    assert np.max(np.abs(derived.jacobian - stability.jacobian)) < 1e-6
    assert np.max(np.abs(derived.jacobian[2:4] - np.eye(len(loop.coordinates))[2:4])) > 0.01
    assert stability.stable and stability.fixed_point.attracting


def test_the_one_parameter_derivation_omits_the_residual_term() -> None:
    """At the one-parameter rest point e is orthogonal to S, not zero: (dK/dxi) e is missing
    from the derived rows (a visible difference), and the ideal eigenvalue is 1 - gamma."""
    loop = ClosedLoopMap(SLIP)
    stability = closed_loop_stability(loop)
    derived = derived_linearisation(loop, stability.fixed_point)
    assert 1e-4 < np.max(np.abs(derived.jacobian - stability.jacobian)) < 0.02
    assert derived.ideal_eigenvalues == pytest.approx([0.5])


def test_the_two_parameter_slip_eigenvalues_are_one_minus_gamma_mu() -> None:
    """The SLIP map is close to its plant: at gamma = 0.5 the adaptive modes sit at
    1 - gamma mu_i with mu_1 + mu_2 = 1 (measured 0.929 / 0.568 against 0.930 / 0.570; the
    ideal map's approximation degrades with gamma: -0.449 against -0.291 at 1.5)."""
    gain = 0.5
    loop = ClosedLoopMap(two_parameter(SLIP, gain))
    stability = closed_loop_stability(loop)
    derived = derived_linearisation(loop, stability.fixed_point)
    mu = (1.0 - derived.ideal_eigenvalues) / gain
    assert mu.sum() == pytest.approx(1.0)
    leading = sorted(stability.eigenvalues.real[np.abs(stability.eigenvalues) > 0.2])
    assert leading == pytest.approx(sorted(derived.ideal_eigenvalues), abs=0.01)


def test_the_derivation_needs_an_mit_rule_loop() -> None:
    point = closed_loop_fixed_point(ClosedLoopMap(SLIP))
    with pytest.raises(InvalidParameterError, match="MIT-rule"):
        derived_linearisation(ClosedLoopMap(SLIP, False), point)
