"""`pronk bench controller` on a few problems: its figures, cross-checks and speedup line."""

from __future__ import annotations

import re

from pronk_ros.bench import controller


def test_a_small_controller_benchmark_reports_its_figures(capsys) -> None:
    figures: dict[str, float] = {}
    assert controller.main(["--cases", "6", "--baseline-cases", "3", "--rounds", "1"],
                           figures) == 0
    out = capsys.readouterr().out
    speedup = re.findall(r"^speedup: ([0-9.]+)$", out, re.MULTILINE)
    assert len(speedup) == 1 and float(speedup[0]) == round(figures["speedup"], 1)
    assert "least_squares TRF, same map" in out and "6/6 dead-beat" in out
    assert "3/3 below 1e-8" in out  # the baseline reaches the residuals it is timed at
    for key in ("map_v0_us", "map_v1_us", "map_v3_us", "warm_median_us", "warm_p99_us",
                "cold_median_us", "warm_baseline_median_us", "cold_speedup"):
        assert figures[key] > 0.0, key
    assert figures["warm_p99_us"] >= figures["warm_median_us"]


def test_the_least_squares_baseline_solves_the_same_problem() -> None:
    from pronk_ros.core.approximate_map import ApproximateMap
    from pronk_ros.core.deadbeat import CommandBounds, deadbeat_command
    from pronk_ros.core.parameters import nominal_slip
    from pronk_ros.core.states import Apex

    fmap, bounds = ApproximateMap(nominal_slip()), CommandBounds()
    apex, target = Apex(0.2, 1.55), controller.X_STAR
    ours = deadbeat_command(apex, target, fmap, bounds=bounds)
    theirs, residual = controller.least_squares_deadbeat(apex, target, fmap, bounds, None)
    assert ours.feasible and residual < 1e-10
    assert abs(theirs.angle - ours.command.angle) < 1e-6
    assert abs(theirs.r_td - ours.command.r_td) < 1e-6
