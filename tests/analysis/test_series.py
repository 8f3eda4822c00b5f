"""StrideSeries (analysis/series.py): row layout from a run, CSV round trip, conversions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pronk_ros.analysis.series import COLUMNS, StrideSeries
from pronk_ros.core.closed_loop import run_closed_loop
from pronk_ros.core.dimensionless import Scales, apex_to_dimensionless
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.parameters import nominal_slip
from pronk_ros.core.scenario import load_scenario

S2 = load_scenario("stiffness_low_20").with_changes(strides=20)


@pytest.fixture(scope="module")
def adaptive() -> StrideSeries:
    return StrideSeries.from_run(run_closed_loop(S2))


def test_rows_follow_the_records(adaptive: StrideSeries) -> None:
    run = run_closed_loop(S2)
    assert len(adaptive) == len(run.records) + 1 == 21
    assert adaptive.label == "adaptive" and adaptive.adaptive
    for i, record in enumerate(run.records):
        assert adaptive.stride[i] == record.stride
        assert adaptive.height[i] == record.apex.height
        assert adaptive.pitch_rate[i] == record.apex.pitch_rate
        assert adaptive.k_hat[i] == record.stiffness
        assert record.solution.predicted_apex is not None
        assert adaptive.predicted_speed[i] == record.solution.predicted_apex.speed
        assert adaptive.feasible[i] == record.solution.feasible
        assert adaptive.failure[i] == ""
    final = run.apexes[-1]
    assert (adaptive.height[-1], adaptive.speed[-1]) == (final.height, final.speed)
    assert math.isnan(adaptive.k_hat[-1]) and math.isnan(adaptive.predicted_height[-1])
    assert not adaptive.feasible[-1] and not adaptive.fell
    assert np.all(adaptive.true_stiffness == 12000.0)


def test_prediction_error_is_the_records_error(adaptive: StrideSeries) -> None:
    run = run_closed_loop(S2)
    e_z, e_v = adaptive.prediction_error
    assert len(e_z) == len(run.records)
    for i, record in enumerate(run.records):
        assert record.error is not None
        assert (e_z[i], e_v[i]) == pytest.approx(record.error, abs=1e-15)


def test_a_run_that_falls_ends_on_its_failed_stride() -> None:
    scenario = load_scenario("nominal").with_changes(plant="slip", map_stiffness_error=-0.8)
    run = run_closed_loop(scenario)
    series = StrideSeries.from_run(run, label="soft")
    assert len(series) == len(run.records) and series.fell and series.label == "soft"
    assert run.failure is not None and series.failure[-1] == run.failure.value
    assert all(f == "" for f in series.failure[:-1])


def test_dimensionless_values_use_the_dimensionless_module(adaptive: StrideSeries) -> None:
    scales = Scales.of(nominal_slip())
    z, v = adaptive.dimensionless_apexes()
    first = apex_to_dimensionless(S2.initial, scales)
    assert (z[0], v[0]) == (first.height, first.speed)
    assert adaptive.dimensionless_target() == apex_to_dimensionless(S2.target, scales)
    r_hat, r_true = adaptive.relative_stiffness()
    assert r_hat[0] == pytest.approx(0.8 * 12000.0 * 0.175 / (9.0 * 9.8))
    assert r_true[0] == pytest.approx(12000.0 * 0.175 / (9.0 * 9.8))


def test_plant_changes_show_in_the_true_stiffness() -> None:
    run = run_closed_loop(load_scenario("stiffness_drift").with_changes(plant="slip"))
    series = StrideSeries.from_run(run)
    assert series.true_stiffness[0] == 12000.0
    assert series.true_stiffness[120] == pytest.approx(12000.0 * 0.85)
    assert series.true_stiffness[-1] == pytest.approx(12000.0 * 0.7)


def test_csv_round_trip(adaptive: StrideSeries, tmp_path: Path) -> None:
    path = adaptive.write_csv(tmp_path / "s2.csv")
    assert path.read_text().splitlines()[1] == ",".join(COLUMNS)
    back = StrideSeries.read_csv(path)
    assert (back.label, back.adaptive, back.target, back.scales) == (
        adaptive.label, adaptive.adaptive, adaptive.target, adaptive.scales)
    for name in COLUMNS:
        np.testing.assert_array_equal(np.asarray(getattr(back, name)),
                                      np.asarray(getattr(adaptive, name)))


def test_csv_without_metadata_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(",".join(COLUMNS) + "\n")
    with pytest.raises(InvalidParameterError, match="metadata"):
        StrideSeries.read_csv(path)


def test_columns_must_have_one_length(adaptive: StrideSeries) -> None:
    with pytest.raises(InvalidParameterError, match="length"):
        StrideSeries(adaptive.label, adaptive.adaptive, adaptive.target, adaptive.scales,
                     adaptive.stride[:-1], adaptive.height, adaptive.speed, adaptive.pitch,
                     adaptive.pitch_rate, adaptive.k_hat, adaptive.predicted_height,
                     adaptive.predicted_speed, adaptive.feasible, adaptive.failure,
                     adaptive.true_stiffness)
