"""Figures (analysis/figures.py): every figure kind writes a readable PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np

from pronk_ros.analysis import figures
from pronk_ros.analysis.series import StrideSeries
from pronk_ros.core.approximate_map import ApproximateMap
from pronk_ros.core.closed_loop import run_closed_loop
from pronk_ros.core.controllable_region import controllable_region
from pronk_ros.core.experiments import (
    ExperimentSettings,
    compare_scenario,
    deviation_sweeps,
    drift_tracking,
    fixed_point_grid,
    gain_stiffness_grid,
    paper_scenario,
)
from pronk_ros.core.parameters import nominal_slip
from pronk_ros.core.scenario import load_scenario

SLIP = load_scenario("nominal").with_changes(plant="slip")
SMALL = ExperimentSettings(sweep_strides=30, deviations=(-0.2, 0.0, 0.2), grid=(2, 2),
                           stiffnesses=(10000.0, 14000.0), gains=(0.5, 2.5))


def assert_png(path: Path) -> None:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    height, width, _ = matplotlib.image.imread(path).shape
    assert height > 300 and width > 500


def test_stride_response_with_a_fall_and_a_mark(tmp_path: Path) -> None:
    fine = StrideSeries.from_run(run_closed_loop(SLIP.with_changes(strides=15)))
    fallen = StrideSeries.from_run(run_closed_loop(SLIP.with_changes(map_stiffness_error=-0.8),
                                                   adaptive=False))
    path = figures.stride_response_figure([fallen, fine], tmp_path / "sub" / "r.png",
                                          title="t", marks=[(5, "step")])
    assert path == tmp_path / "sub" / "r.png"
    assert_png(path)


def test_deviation_figures(tmp_path: Path) -> None:
    without = deviation_sweeps(SLIP, adaptive=False, settings=SMALL)
    with_adaptation = deviation_sweeps(SLIP, adaptive=True, settings=SMALL)
    assert_png(figures.deviation_figure(without, tmp_path / "dev.png"))
    assert_png(figures.deviation_figure(with_adaptation, tmp_path / "addev.png",
                                        reference=without))


def test_grid_figures(tmp_path: Path) -> None:
    grid = fixed_point_grid(SLIP, settings=SMALL)
    assert_png(figures.fixed_point_figure(grid, tmp_path / "fp.png"))
    assert_png(figures.eigenvalue_figure(grid, tmp_path / "ev.png"))
    assert_png(figures.gain_stiffness_figure(gain_stiffness_grid(SLIP, settings=SMALL),
                                             tmp_path / "gs.png"))


def test_drift_figure(tmp_path: Path) -> None:
    comparison = compare_scenario(paper_scenario("drift", "slip"),
                                  settings=ExperimentSettings(endurance_strides=240))
    drift = drift_tracking(comparison, knots=4)
    series = [StrideSeries.from_run(comparison.non_adaptive_run),
              StrideSeries.from_run(comparison.adaptive_run)]
    assert_png(figures.drift_figure(drift, series, tmp_path / "drift.png"))


def test_controllable_region_figure(tmp_path: Path) -> None:
    region = controllable_region(ApproximateMap(nominal_slip()), np.linspace(0.14, 0.3, 5),
                                 np.linspace(1.0, 2.2, 4))
    out = figures.controllable_region_figure(region, tmp_path / "region.png",
                                             rest_length=0.175, title="P6 v3")
    assert out.stat().st_size > 10_000
    assert_png(out)
