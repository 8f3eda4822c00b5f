"""The paper's experiments (experiments.py): definitions, determinism, and the seed's claims.

The claims are physics.md G's suggested assertions, checked on the Slimpod plant. Where a
claim does not hold on our Slimpod the test asserts what does hold and says so; the report
(`pronk experiments all`) gives the numbers.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from pronk_ros.core.closed_loop import ClosedLoopRun, run_closed_loop
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.experiments import (
    PAPER_SCENARIOS,
    ExperimentSettings,
    ScenarioComparison,
    compare_scenario,
    deviation_sweeps,
    drift_tracking,
    fixed_point_grid,
    gain_stiffness_grid,
    matched_stiffness_scenario,
    paper_scenario,
    run_summary,
    scenario_comparisons,
    step_response,
)
from pronk_ros.core.scenario import load_scenario

#: Scenario comparisons at the seed's 60 strides; endurance equal (no longer runs here).
SIXTY = ExperimentSettings(endurance_strides=60)
SWEEP = ExperimentSettings(sweep_strides=60, deviations=(-0.3, -0.15, 0.0, 0.15, 0.3))
#: These tests pin the seed-literal radial inputs (the Slimpod's ablation; SLIP's default) on
#: the bilateral contact where their paper claims were measured (also an ablation now); the
#: default, traction SLIP-T on the honest contact, is tests/core/test_torque_input.py's.
RADIAL = ExperimentSettings(endurance_strides=60, input_set="radial", contact="bilateral")
NOMINAL = load_scenario("nominal").with_changes(input_set="radial", contact="bilateral")


@pytest.fixture(scope="module")
def slimpod() -> dict[str, ScenarioComparison]:
    return {c.label: c for c in scenario_comparisons(list(PAPER_SCENARIOS), settings=RADIAL)}


# --- Definitions -----------------------------------------------------------------------------

def test_summary_of_a_converged_run() -> None:
    run = run_closed_loop(NOMINAL.with_changes(plant="slip"))
    summary = run_summary(run)
    last = run.apexes[-1]
    assert summary.fixed_point and summary.spread < 1e-9 and not summary.fell
    assert summary.error_height == pytest.approx(last.height / 0.195 - 1.0, abs=1e-9)
    assert summary.error_speed == pytest.approx(last.speed / 1.6 - 1.0, abs=1e-9)
    assert summary.weighted_error == pytest.approx(math.hypot(summary.error_height,
                                                              summary.error_speed))
    assert summary.settling_stride == 0  # a calibrated map is within 1 % from the start
    assert summary.accepted_updates == 59 and summary.rejected_updates == 0
    assert summary.true_stiffness == 12000.0


def test_summary_of_a_run_that_falls() -> None:
    run = run_closed_loop(NOMINAL.with_changes(plant="slip", map_stiffness_error=-0.8))
    summary = run_summary(run)
    assert summary.fell and summary.failure == run.failure.value  # type: ignore[union-attr]
    assert summary.strides == len(run.records) - 1
    assert math.isnan(summary.weighted_error) and not summary.fixed_point
    assert summary.settling_stride is None


def test_oscillating_run_has_no_fixed_point_and_never_settles_within_a_tight_band() -> None:
    """Non-adaptive s-2 on the Slimpod ends on a period-2 orbit (pitch and speed flip)."""
    run = run_closed_loop(load_scenario("stiffness_low_20_radial").with_changes(
        contact="bilateral"), adaptive=False)
    summary = run_summary(run)
    assert not summary.fixed_point and summary.spread > 1e-2
    assert summary.settling_stride is None
    assert run_summary(run, band=0.2).settling_stride is not None


def test_same_scenario_gives_identical_records_on_the_slimpod() -> None:
    scenario = load_scenario("stiffness_low_20").with_changes(strides=30)
    assert run_closed_loop(scenario).records == run_closed_loop(scenario).records


def test_comparison_runs_are_the_first_strides_of_the_endurance_runs() -> None:
    settings = ExperimentSettings(endurance_strides=90)
    comparison = compare_scenario(paper_scenario("s-2", "slip"), settings=settings)
    assert len(comparison.adaptive_run.records) == 60
    assert comparison.adaptive_endurance.strides == 90
    long = run_closed_loop(paper_scenario("s-2", "slip"), strides=90)
    assert comparison.adaptive_run.records == long.records[:60]


def test_process_pool_gives_the_same_results_in_the_same_order() -> None:
    serial = deviation_sweeps(NOMINAL, adaptive=True, settings=SWEEP,
                              parameters=("stiffness", "damping"))
    with ProcessPoolExecutor(max_workers=2) as executor:
        pooled = deviation_sweeps(NOMINAL, adaptive=True, settings=SWEEP,
                                  parameters=("stiffness", "damping"), mapper=executor.map)
    for a, b in zip(serial, pooled, strict=True):
        assert a.parameter == b.parameter
        np.testing.assert_array_equal(a.error_height, b.error_height)
        np.testing.assert_array_equal(a.error_speed, b.error_speed)
        np.testing.assert_array_equal(a.fixed_point, b.fixed_point)


def test_matched_stiffness_scenario_sets_plant_and_map() -> None:
    scenario = matched_stiffness_scenario(NOMINAL, 9000.0)
    assert scenario.map_params().stiffness == pytest.approx(9000.0)
    for stride in (0, 100):
        assert scenario.slimpod_params(stride).template().stiffness == pytest.approx(9000.0)


@pytest.mark.parametrize("changes", [{"window": 1}, {"tolerance": 0.0}, {"sweep_strides": 5},
                                     {"endurance_strides": 10}, {"grid": (0, 3)},
                                     {"gains": ()}, {"gains": (0.5, -1.0)}, {"gain": 0.0},
                                     {"input_set": "cpg"}, {"contact": "sticky"}])
def test_settings_reject_bad_values(changes: dict[str, object]) -> None:
    with pytest.raises(InvalidParameterError):
        ExperimentSettings(**changes)  # type: ignore[arg-type]


def test_unknown_names_are_errors() -> None:
    with pytest.raises(InvalidParameterError, match="known"):
        paper_scenario("s-3")
    with pytest.raises(InvalidParameterError, match="unknown swept"):
        deviation_sweeps(NOMINAL, adaptive=False, parameters=("inertia",))


# --- The seed's claims on the Slimpod (physics.md G) -----------------------------------------

@pytest.mark.parametrize("label", list(PAPER_SCENARIOS))
def test_adaptive_steady_state_error_is_no_larger(slimpod: dict[str, ScenarioComparison],
                                                  label: str) -> None:
    """G assertion 2, Figs. 0, s-2, d-1, s2d-2, bc, bc+."""
    comparison = slimpod[label]
    assert not comparison.adaptive.fell and not comparison.non_adaptive.fell
    assert comparison.adaptive.weighted_error <= comparison.non_adaptive.weighted_error


def test_twenty_percent_soft_map(slimpod: dict[str, ScenarioComparison]) -> None:
    """G assertion 3 (Fig. s-2): non-adaptive e_z > 10 %, adaptive |e_z| < 2 %.

    The adaptive y_dot error stays near -4 % (one adapted parameter cannot zero both
    components; the Slimpod settles at k_hat ~ 1.4 k), so only the height claim is asserted."""
    comparison = slimpod["s-2"]
    assert comparison.non_adaptive.error_height > 0.10
    assert abs(comparison.adaptive.error_height) < 0.02
    assert comparison.adaptive.fixed_point


def test_soft_map_slimpod_is_unstable_but_does_not_fall() -> None:
    """G assertion 6 does NOT reproduce: the seed's non-adaptive s-2 robot turns over; ours is
    unstable at its fixed point (|lambda|max ~ 1.57, a period-2 flip) but stays on a bounded
    period-2 orbit for 600 strides, while the adaptive loop is stable and converges."""
    comparison = compare_scenario(paper_scenario("s-2", input_set="radial", contact="bilateral"),
                                  settings=ExperimentSettings(endurance_strides=600,
                                                              input_set="radial",
                                                              contact="bilateral"))
    assert comparison.radius_non_adaptive > 1.0 > comparison.radius_adaptive
    assert not comparison.non_adaptive_endurance.fell
    assert not comparison.non_adaptive_endurance.fixed_point
    assert comparison.adaptive_endurance.fixed_point


def test_stiffness_and_mass_deviations_are_monotone_with_opposite_signs() -> None:
    """G assertion 5 (Fig. dev), non-adaptive, on the Slimpod."""
    k, m = deviation_sweeps(NOMINAL, adaptive=False, parameters=("stiffness", "mass"),
                            settings=SWEEP)
    assert not k.fell.any() and not m.fell.any()
    assert np.all(np.diff(k.error_height) < 0) and np.all(np.diff(m.error_height) > 0)
    assert np.all(np.diff(k.error_speed) > 0) and np.all(np.diff(m.error_speed) < 0)


def test_damping_deviation_is_not_quadratic_on_the_slimpod() -> None:
    """Fig. dev's quadratic damping effect does NOT reproduce: e_y_dot is negative for every
    deviation (as the seed says) only because the whole curve sits near -14 %; over
    -30 %...+30 % it rises monotonically instead of peaking at zero deviation."""
    (b,) = deviation_sweeps(NOMINAL, adaptive=False, parameters=("damping",), settings=SWEEP)
    assert np.all(b.error_speed < 0.0)
    assert np.all(np.diff(b.error_speed) > 0.0)


def test_adaptation_widens_the_fixed_point_range_and_shrinks_errors() -> None:
    """Fig. Addev against Fig. dev (the seed's claim holds on the Slimpod)."""
    without = deviation_sweeps(NOMINAL, adaptive=False, settings=SWEEP)
    with_adaptation = deviation_sweeps(NOMINAL, adaptive=True, settings=SWEEP)
    for a, n in zip(with_adaptation, without, strict=True):
        assert a.fixed_point.sum() >= n.fixed_point.sum()
        assert np.all(np.hypot(a.error_height, a.error_speed)
                      < np.hypot(n.error_height, n.error_speed))


def test_table2_grid_is_stable_on_slip_but_not_everywhere_on_the_slimpod() -> None:
    """G assertion 4 / Fig. eigval at gamma = 0.5. SLIP: stable over the 3 x 3 grid
    (physics.md F: 0.49-0.54). Slimpod: stable at the low, slow corner, but NOT at the high
    corner (0.275 m, 1.31 m/s), |lambda|max ~ 1.4: the seed's "all inside the unit circle" does
    not hold on our Slimpod over the whole Table 2 region."""
    settings = ExperimentSettings(grid=(3, 3))
    slip = fixed_point_grid(NOMINAL.with_changes(plant="slip"), settings=settings)
    assert np.all(slip.radius < 0.6) and np.all(slip.radius > 0.45)
    assert np.all(np.isfinite(slip.height)) and np.all(slip.saturation == 0.0)
    assert slip.radius_by_gain.shape == (3, 3, 3) and tuple(slip.gains) == (0.5, 1.5, 2.5)
    np.testing.assert_allclose(slip.radius_by_gain[0], slip.radius, rtol=1e-9)
    assert np.all(slip.radius_by_gain[2] > 1.0)  # gamma = 2.5 is beyond SLIP's band
    # Only two corners on the Slimpod (the rest is the slow full grid below).
    corners = ExperimentSettings(grid=(2, 1))
    grid = fixed_point_grid(NOMINAL, settings=corners)
    low, high = grid.radius[:, 0]
    assert low < 1.0 < high
    assert np.all(grid.radius_by_gain[:, 1, 0] > 1.0)  # no gain in the band rescues it
    # Radial inputs, bilateral contact: doubling the torque limit (the one constraint it has)
    # lowers |lambda|_max (1.42 -> 1.29, measured) but does not make it stable.
    assert np.all(np.isnan(grid.lifted_radius[:, 0, 0]))  # a stable target is not tested
    assert 1.0 < grid.lifted_radius[0, 1, 0] < high
    assert np.all(np.isnan(grid.lifted_radius[1:, 1, 0]))  # no cones, legs already pull
    assert grid.binding(1, 0) == "none" and grid.binding(0, 0) == ""
    assert np.all(np.abs(grid.pitch) < 0.01)  # body pitch at apex stays below 0.6 deg


def test_gain_band_of_both_plants() -> None:
    """Fig. eigval_stiffness at k = 12000 N/m: SLIP stable for gamma < ~2.05 (physics.md F:
    ~2.1); the Slimpod's band is wider, up to ~3.1."""
    settings = ExperimentSettings(stiffnesses=(12000.0,), gains=(0.1, 1.0, 1.9, 2.5, 3.5))
    slip = gain_stiffness_grid(NOMINAL.with_changes(plant="slip"), settings=settings)
    slimpod = gain_stiffness_grid(NOMINAL, settings=settings)
    assert np.all(slip.radius[0, :3] < 1.0) and np.all(slip.radius[0, 3:] > 1.0)
    assert slip.critical_gain[0] == pytest.approx(2.05, abs=0.05)
    assert np.all(slimpod.radius[0, :4] < 1.0) and slimpod.radius[0, 4] > 1.0
    assert 2.5 < slimpod.critical_gain[0] < 3.5


@pytest.mark.parametrize("plant", ["slip", "slimpod"])
def test_drift_is_tracked_with_a_bounded_lag(plant: str) -> None:
    comparison = compare_scenario(paper_scenario("drift", plant),
                                  settings=ExperimentSettings(endurance_strides=240))
    drift = drift_tracking(comparison)  # 13 knots: stride 203 has an unstable equilibrium
    assert 1.0 < drift.mean_lag <= drift.max_lag < 4.0
    assert drift.final_gap < 0.01
    assert comparison.adaptive.weighted_error <= comparison.non_adaptive.weighted_error
    assert drift.true_stiffness[-1] == pytest.approx(0.7 * 12000.0)


@pytest.mark.parametrize("plant", ["slip", "slimpod"])
def test_payload_step_scales_k_hat_with_the_mass(plant: str) -> None:
    """The map depends on k/m: +20 % mass is absorbed by k_hat / 1.2."""
    comparison = compare_scenario(paper_scenario("payload", plant, "radial", "bilateral"),
                                  settings=ExperimentSettings(endurance_strides=100,
                                                              input_set="radial",
                                                              contact="bilateral"))
    response = step_response(comparison)
    assert response.step == 40
    assert response.stiffness_after / response.stiffness_before == pytest.approx(1 / 1.2,
                                                                                 abs=0.03)
    assert comparison.adaptive.weighted_error < comparison.non_adaptive.weighted_error
    assert response.recovery_adaptive is not None and response.recovery_adaptive < 15


def test_drift_and_step_need_their_changes() -> None:
    comparison = compare_scenario(paper_scenario("0", "slip"), settings=SIXTY)
    with pytest.raises(InvalidParameterError, match="ramp"):
        drift_tracking(comparison)
    with pytest.raises(InvalidParameterError, match="step"):
        step_response(comparison)


def test_truncated_run_is_a_plain_closed_loop_run(slimpod: dict[str, ScenarioComparison]) -> None:
    run = slimpod["0"].adaptive_run
    assert isinstance(run, ClosedLoopRun) and len(run.records) == 60


# --- Full sweeps (slow) ----------------------------------------------------------------------

@pytest.mark.slow
def test_full_table2_grid() -> None:
    """The full 7 x 7 grid: SLIP stable everywhere (0.49-0.54); the Slimpod stable in the
    low, slow part only."""
    slip = fixed_point_grid(NOMINAL.with_changes(plant="slip"))
    assert np.all(slip.radius < 0.6)
    grid = fixed_point_grid(NOMINAL)
    assert np.nanmin(grid.radius) < 0.7 and grid.radius[0, 0] < 1.0
    assert np.nanmax(grid.radius) > 1.0


@pytest.mark.slow
def test_full_deviation_sweeps_keep_k_and_m_monotone() -> None:
    """21 deviations, radial inputs on the bilateral contact (measured 2026-12-18: passes,
    27 s alone)."""
    k, m = deviation_sweeps(NOMINAL, adaptive=False, parameters=("stiffness", "mass"))
    assert np.all(np.diff(k.error_height) < 0) and np.all(np.diff(m.error_height) > 0)


@pytest.mark.slow
def test_full_gain_stiffness_grid_band() -> None:
    """Radial inputs on the bilateral contact, 8-20 kN/m: the Slimpod's critical gain measured
    2.83-3.13 on 2026-12-18 (|lambda|_max first above 1 between gamma 2.5 and 3.0 at every
    stiffness), inside the band; the 1.95-2.06 noted in session 4 does not come out on this
    pinned scenario."""
    slip = gain_stiffness_grid(NOMINAL.with_changes(plant="slip"))
    assert np.all((slip.critical_gain > 1.9) & (slip.critical_gain < 2.3))
    slimpod = gain_stiffness_grid(NOMINAL)
    assert np.all((slimpod.critical_gain > 2.5) & (slimpod.critical_gain < 3.5))
