"""`pronk bench controller` on a few problems: its figures, cross-checks and speedup line."""

from __future__ import annotations

import re
import time

import pytest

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
                "cold_median_us", "warm_baseline_median_us", "cold_speedup",
                "warm_speedup_round_min"):
        assert figures[key] > 0.0, key
    assert figures["warm_p99_us"] >= figures["warm_median_us"]
    assert figures["warm_speedup_round_max"] >= figures["warm_speedup_round_min"]


def test_interleaved_rounds_keep_each_calls_fastest_round() -> None:
    costs = iter([3, 1, 2, 9, 9, 9] * 2)  # per call, one per round and side
    spent = [0.0]

    def call() -> None:  # spends CPU time as the next cost says, in 1 ms units
        end = time.thread_time() + 1e-3 * next(costs)
        while time.thread_time() < end:
            pass
        spent[0] += 1.0

    ours, theirs, ratios = controller.interleaved_cpu_times([call] * 3, [call] * 3, 2)
    assert spent[0] == 12.0 and len(ratios) == 2
    # Round 0: ours 3, 1, 2 then theirs 9, 9, 9; round 1 swaps the order: theirs 3, 1, 2.
    # Interrupts served while a call runs are charged to its thread: ~0.05 ms on a loaded
    # machine (the CI rehearsal measured 2 as 3 in 0.1 ms units), so the units are 1 ms.
    assert [t * 1e3 for t in ours] == pytest.approx([3, 1, 2], abs=0.3)
    assert [t * 1e3 for t in theirs] == pytest.approx([3, 1, 2], abs=0.3)
    assert ratios == pytest.approx([27 / 6, 6 / 27], rel=0.05)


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
