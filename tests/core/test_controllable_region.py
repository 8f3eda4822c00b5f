"""The controllable region: Table 2 is inside it and it has edges."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pronk_ros.core.approximate_map import ApproximateMap
from pronk_ros.core.controllable_region import (
    TABLE2_HEIGHTS,
    TABLE2_SPEEDS,
    controllable_region,
)
from pronk_ros.core.deadbeat import plant_return_map
from pronk_ros.core.parameters import nominal_slip

L0 = 0.175
TABLE2_GRID = (np.linspace(*TABLE2_HEIGHTS, 5), np.linspace(*TABLE2_SPEEDS, 5))


@pytest.mark.parametrize("reading", ["P6", "P3"])
@pytest.mark.parametrize("variant", ["v3", "v1"])
def test_table_2_region_is_controllable_with_the_map(reading: str, variant: str) -> None:
    fmap = ApproximateMap(nominal_slip(reading), variant)  # type: ignore[arg-type]
    region = controllable_region(fmap, *TABLE2_GRID)
    assert region.feasible.all() and region.fraction == 1.0
    assert (region.residual <= 1e-8).all()
    assert np.allclose(region.r_lo, L0)


@pytest.mark.parametrize(("reading", "angles", "lengths"), [
    ("P6", (17.0, 24.0), (0.87, 0.94)), ("P3", (24.0, 34.0), (0.86, 0.93))])
def test_plant_fixed_points_span_the_verified_inputs(reading: str, angles: tuple[float, float],
                                                     lengths: tuple[float, float]) -> None:
    # physics.md E: fixed-point inputs over Table 2 (theta_td and r_td / l0 ranges).
    region = controllable_region(plant_return_map(nominal_slip(reading)), *TABLE2_GRID)
    assert region.feasible.all()
    degrees = np.degrees(region.angle)
    assert degrees.min() == pytest.approx(angles[0], abs=0.6)
    assert degrees.max() == pytest.approx(angles[1], abs=0.6)
    assert (region.r_td / L0).min() == pytest.approx(lengths[0], abs=0.006)
    assert (region.r_td / L0).max() == pytest.approx(lengths[1], abs=0.006)


def test_region_has_a_low_edge_and_a_fast_edge_beyond_table_2() -> None:
    heights = np.array([0.12, 0.2, 0.35])
    speeds = np.array([1.0, 1.6, 2.6])
    region = controllable_region(ApproximateMap(nominal_slip("P3")), heights, speeds)
    assert not region.feasible[0].any()  # too low to touch down and rebound at any speed
    assert region.feasible[1].all()
    assert region.feasible[2, 0] and not region.feasible[2, 2]  # tall and fast: out of bounds
    assert np.isfinite(region.residual[2, 2]) and region.residual[2, 2] > 1e-3
    assert region.count_within((0.19, 0.21), (1.0, 3.0)) == (3, 3)
    assert region.count_within(TABLE2_HEIGHTS, TABLE2_SPEEDS) == (1, 1)


def test_meaningless_targets_are_marked_not_controllable() -> None:
    region = controllable_region(ApproximateMap(nominal_slip()), [0.05, 0.195], [-1.0, 1.6])
    assert region.feasible.tolist() == [[False, False], [False, True]]
    assert math.isinf(region.residual[0, 0]) and math.isinf(region.residual[1, 0])
    assert np.isnan(region.angle[0, 1]) and np.isfinite(region.angle[1, 1])
