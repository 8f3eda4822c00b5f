"""The suite and its report (analysis/suite.py, analysis/report.py), on the fast SLIP plant."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pronk_ros.analysis.report import (
    NOT_MEASURED,
    NOT_REPRODUCED,
    REPRODUCED,
    binding_table,
    plant_claims,
)
from pronk_ros.analysis.results import EXPERIMENTS, PlantResults, SuiteResults, experiment_names
from pronk_ros.analysis.suite import json_ready, run_suite
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.experiments import (
    LIFTS,
    ExperimentSettings,
    FixedPointGrid,
    ScenarioComparison,
    compare_scenario,
    constraint_lifts,
    paper_scenario,
)
from pronk_ros.core.studies import StudySettings
from pronk_ros.sweep.studies import SLIMPOD_STUDIES, STUDIES


@pytest.fixture(scope="module")
def suite(tmp_path_factory: pytest.TempPathFactory) -> SuiteResults:
    settings = ExperimentSettings(strides=40, endurance_strides=80, sweep_strides=40,
                                  deviations=(-0.4, -0.2, 0.0, 0.2, 0.4), grid=(2, 2),
                                  stiffnesses=(10000.0, 14000.0), gains=(0.5, 2.5))
    study = StudySettings(region=(2, 2), samples=2, stiffnesses=(10000.0, 14000.0),
                          gains=(0.5, 2.5))
    return run_suite(EXPERIMENTS, tmp_path_factory.mktemp("results"), plants=("slip",),
                     settings=settings, study=study, quick=True,
                     command="pronk experiments all --quick")


#: A short s-2 on the default Slimpod: k_hat still moving after 15 strides, fixed points exist.
SHORT = ExperimentSettings(endurance_strides=15)


@pytest.fixture(scope="module")
def short_s2() -> ScenarioComparison:
    return compare_scenario(paper_scenario("s-2"), "s-2", strides=15, settings=SHORT)


def test_every_experiment_writes_a_png_and_json_or_a_sweep_file(suite: SuiteResults) -> None:
    results = suite.plants["slip"]
    assert suite.names == tuple(EXPERIMENTS)
    for name in SLIMPOD_STUDIES:  # a Slimpod property: not on SLIP
        assert name not in results.files and not (suite.out / "slip" / f"{name}.nc").exists()
    for name in (n for n in EXPERIMENTS if n not in SLIMPOD_STUDIES):
        assert results.figures[name] == suite.out / "slip" / f"{name}.png"
        assert results.figures[name].read_bytes()[:4] == b"\x89PNG"
        if name in STUDIES:
            assert results.files[name] == suite.out / "slip" / f"{name}.nc"
            with xr.open_dataset(results.files[name]) as dataset:
                assert dataset.attrs["study"] == name and dataset.attrs["plant"] == "slip"
            continue
        data = json.loads(results.files[name].read_text())
        assert data["experiment"] == name and data["plant"] == "slip"


def test_scenario_json_holds_summaries_and_series(suite: SuiteResults) -> None:
    data = json.loads((suite.out / "slip" / "s-2.json").read_text())
    comparison = suite.plants["slip"].comparisons["s-2"]
    assert data["comparison"]["adaptive"]["weighted_error"] == comparison.adaptive.weighted_error
    assert data["comparison"]["scenario"]["map_stiffness_error"] == -0.2
    heights = data["series"]["adaptive"]["height"]
    assert heights == [a.height for a in comparison.adaptive_run.apexes]
    assert data["series"]["adaptive"]["k_hat"][-1] is None  # the last apex has no stride


def test_grid_json_keeps_missing_values_as_null(suite: SuiteResults) -> None:
    data = json.loads((suite.out / "slip" / "eigval_stiffness.json").read_text())
    assert data["grid"]["gains"] == [0.5, 2.5]
    radius = np.array(data["grid"]["radius"], dtype=float)
    assert radius.shape == (2, 2) and np.all(radius[:, 0] < 1.0) and np.all(radius[:, 1] > 1.0)


def test_report_has_tables_verdicts_and_every_figure(suite: SuiteResults) -> None:
    assert suite.report == suite.out / "report.md"
    text = suite.report.read_text()
    assert "`pronk experiments all --quick`" in text
    for name in (n for n in EXPERIMENTS if n not in SLIMPOD_STUDIES):
        assert f"](slip/{name}.png)" in text
        assert f"](slip/{name}.{'nc' if name in STUDIES else 'json'})" in text
    studies = text.split("## Studies (ours, from their sweep files)")[1].split("## Figures")[0]
    assert "- **monte_carlo, slip** (`slip/monte_carlo.nc`): non-adaptive: fixed point in" in (
        studies)
    for label in ("0", "s-2", "d-1", "s2d-2", "bc", "bc+", "drift", "payload"):
        assert f"\n| {label} | slip | " in text
    gaps = text.split("## What does not reproduce")[1].split("## Scenarios")[0]
    # physics.md G: at SLIP level the s-2 fall and the quadratic damping effect do not show.
    assert "**s-2, slip** -- non-adaptive: unstable, the robot eventually turns over" in gaps
    assert "**dev, slip** -- b deviation: quadratic" in gaps
    assert "## Stability band of the adaptive gain" in text


def test_claim_verdicts_on_slip(suite: SuiteResults) -> None:
    claims = {(c.experiment, c.statement): c
              for c in plant_claims(suite.plants["slip"], suite.names)}
    assert claims[("0", "adaptation lowers the error with a calibrated map")].verdict == REPRODUCED
    fall = claims[("s-2", "non-adaptive: unstable, the robot eventually turns over")]
    assert fall.verdict == NOT_REPRODUCED and "no fall in 80 strides" in fall.evidence
    eigval = [c for (e, _), c in claims.items() if e == "eigval"]
    assert len(eigval) == 1 and eigval[0].verdict == REPRODUCED
    assert claims[("dev", "k and m deviations: monotone errors with opposite signs")
                  ].verdict == REPRODUCED


def test_names_are_checked_and_ordered() -> None:
    assert experiment_names(["eigval", "0", "dev"]) == ("0", "dev", "eigval")
    with pytest.raises(InvalidParameterError, match="unknown experiments"):
        experiment_names(["0", "fig9"])
    with pytest.raises(InvalidParameterError, match="plants"):
        run_suite(["0"], Path("/nonexistent"), plants=("quadruped",))


def test_json_ready_converts_numpy_complex_and_non_finite() -> None:
    data = json_ready({"a": np.array([1.0, np.nan]), "b": complex(1.0, -2.0),
                       "c": np.float64(math.inf), "d": (np.int64(3), np.bool_(True)),
                       "e": Path("x/y")})
    assert data == {"a": [1.0, None], "b": [1.0, -2.0], "c": None, "d": [3, True], "e": "x/y"}
    json.dumps(data, allow_nan=False)


def test_oscillation_counts_only_swings_beyond_the_amplitude_threshold() -> None:
    from pronk_ros.analysis.report import OSCILLATION_AMPLITUDE, _reversals

    k = 12000.0
    small = k * (1.0 + 1e-4 * np.array([0.0, 1.0, -1.0, 1.0, -1.0, 0.5]))  # below 1e-3 k
    large = k * (1.0 + 5e-3 * np.array([0.0, 1.0, -1.0, 1.0, 0.0]))
    assert OSCILLATION_AMPLITUDE == 1e-3
    assert _reversals(small, k) == 0
    assert _reversals(large, k) == 3
    assert _reversals(small, k, amplitude=1e-5) == 4


def test_zero_crossings_of_an_error_curve_are_interpolated() -> None:
    from pronk_ros.analysis.report import zero_crossings

    deviations = np.array([-0.5, -0.25, 0.0, 0.25, 0.5])
    assert zero_crossings(deviations, np.array([0.3, 0.2, 0.1, -0.1, -0.3])) == [0.125]
    assert zero_crossings(deviations, np.array([0.3, 0.2, 0.1, 0.05, 0.01])) == []
    assert zero_crossings(deviations, np.array([-1.0, np.nan, 0.0, 1.0, 2.0])) == [0.0]


def test_binding_table_names_the_lift_that_stabilises_each_target() -> None:
    """Values of a 1 x 4 grid as `fixed_point_grid` stores them (NaN: no fixed point)."""
    nan = math.nan
    shape = np.ones((1, 4))
    radius = np.array([[0.6, nan, 1.3, nan]])
    lifted = np.array([[[nan, 0.8, nan, nan]],    # torque doubled
                       [[nan, 0.4, 1.1, nan]],    # cones opened
                       [[nan, 0.5, 0.7, 1.2]]])   # bilateral
    grid = FixedPointGrid("slimpod", 0.5, np.array([0.2]), np.linspace(1.3, 1.9, 4),
                          shape, shape, shape, shape, radius, radius < 1.0, radius,
                          radius < 1.0, np.array([0.5]), radius[None], 0.1 * shape,
                          0.9 * shape, lifted)
    assert [grid.binding(0, j) for j in range(4)] == [
        "", "torque or friction", "friction+unilateral", "none"]
    table = binding_table(grid, 10)
    rows = [line for line in table if line.startswith("| 0.200")]
    assert len(rows) == 3
    assert rows[0].endswith("| none | 0.800 | 0.400 | 0.500 | torque or friction | 10 % | 90 % |")
    assert rows[2].endswith("| none | none | none | 1.200 | none | 10 % | 90 % |")
    assert binding_table(replace(grid, lifted_radius=np.full((3, 1, 4), nan)), 10) == []


def test_a_run_that_has_not_settled_is_not_called_fixed_point_free(
        short_s2: ScenarioComparison) -> None:
    from pronk_ros.analysis.report import _fixed_point

    c = short_s2
    assert not c.adaptive.fixed_point and c.adaptive.spread > SHORT.tolerance
    assert c.radius_adaptive < 1.0  # the search finds a stable fixed point: a slow loop
    assert _fixed_point(c.adaptive, c.radius_adaptive) == "not settled in 15 strides (one exists)"
    assert _fixed_point(c.adaptive, math.nan) == "none found"
    claims = {claim.statement: claim for claim in plant_claims(
        PlantResults("slimpod", {"s-2": c}), ("s-2",))}
    turnover = claims["non-adaptive: unstable, the robot eventually turns over"]
    assert "reached a fixed point: not settled in 15 strides (one exists)" in turnover.evidence
    assert turnover.verdict == NOT_REPRODUCED  # slow, with |lambda|_max < 1: not unstable
    assert turnover.evidence.endswith(NOT_MEASURED)  # no lifts computed here


def test_an_unmet_slimpod_claim_names_the_constraint_that_binds(
        short_s2: ScenarioComparison) -> None:
    lifts = constraint_lifts([short_s2], settings=SHORT)
    assert list(lifts) == ["s-2"] and list(lifts["s-2"]) == list(LIFTS)
    opened = lifts["s-2"]["friction"][1]
    assert opened.weighted_error < short_s2.adaptive.weighted_error / 10  # friction binds
    claims = {claim.statement: claim for claim in plant_claims(
        PlantResults("slimpod", {"s-2": short_s2}, lifts=lifts), ("s-2",))}
    small = claims["adaptive: much smaller error (|e_z| < 2 %)"]
    assert small.verdict == NOT_REPRODUCED
    assert "; binds: friction (the lift that lowers the adaptive norm most" in small.evidence
    assert "cones opened to mu = 100 (legs unilateral) " in small.evidence
    assert "on a cone bound" in small.evidence and NOT_MEASURED not in small.evidence
    met = claims["non-adaptive: large steady-state error (e_z > 10 %)"]
    assert met.verdict == REPRODUCED and "binds" not in met.evidence


def test_slip_has_no_constraint_to_lift(suite: SuiteResults) -> None:
    assert suite.plants["slip"].lifts == {}
    evidence = [c.evidence for c in plant_claims(suite.plants["slip"], suite.names)]
    assert not any("binds:" in e or NOT_MEASURED in e for e in evidence)


def test_fixed_point_claim_counts_the_binding_constraint_where_none_was_found() -> None:
    from pronk_ros.analysis.report import _binding_counts

    nan = math.nan
    shape = np.ones((1, 3))
    radius = np.array([[nan, nan, 1.3]])
    lifted = np.array([[[nan, nan, nan]], [[0.4, nan, 0.9]], [[0.5, 0.7, 0.8]]])
    grid = FixedPointGrid("slimpod", 0.5, np.array([0.2]), np.linspace(1.3, 1.9, 3),
                          np.array([[nan, nan, 0.2]]), shape, shape, shape, radius,
                          radius < 1.0, radius, radius < 1.0, np.array([0.5]), radius[None],
                          0.1 * shape, 0.9 * shape, lifted)
    assert _binding_counts(grid, only_missing=True) == (
        "; binding constraint where none was found (the one whose lifting makes it stable): "
        "friction at 1, friction+unilateral at 1")
    assert _binding_counts(grid).endswith("friction at 2, friction+unilateral at 1")
