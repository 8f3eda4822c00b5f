"""`pronk bench plants` on a short run: the DOP853 baseline's stride and the figures."""

from __future__ import annotations

import re

import pytest

from pronk_ros.bench import plants
from pronk_ros.core import slimpod, slip
from pronk_ros.core.parameters import nominal_slip


def test_the_closed_form_flight_baseline_reproduces_the_kernel_stride() -> None:
    params = nominal_slip()
    for apex, command in plants.cases():
        ours = slip.simulate_stride(apex, command, params).next_apex
        theirs = plants.baseline_stride(apex, command, params, rtol=1e-12)
        assert ours is not None and theirs is not None
        for a, b in ((ours.height, theirs.height), (ours.speed, theirs.speed),
                     (ours.position, theirs.position), (ours.time, theirs.time)):
            assert abs(a - b) <= 1e-9 * abs(b)


def test_a_short_plants_benchmark_reports_its_figures(capsys) -> None:
    figures: dict[str, float] = {}
    assert plants.main(["--min-time", "0.01", "--rounds", "1", "--skip-without-numba",
                        "--skip-slimpod"], figures) == 0
    out = capsys.readouterr().out
    speedup = re.findall(r"^speedup: ([0-9.]+)$", out, re.MULTILINE)
    assert len(speedup) == 1 and float(speedup[0]) == round(figures["speedup"], 1)
    assert figures["slip_error"] < 1e-10 and figures["slip_baseline_error"] < 1e-8
    assert 0.0 < figures["slip_kernel_us"] and 0.0 < figures["slip_stride_us"]
    assert figures["slip_baseline_us"] > figures["slip_stride_us"]
    assert figures["slip_baseline_at_our_accuracy_error"] <= figures["slip_error"]
    assert "baseline at our accuracy (DOP853 rtol" in out


def test_the_slimpod_is_timed_on_every_contact_model(capsys) -> None:
    figures: dict[str, float] = {}
    assert plants.main(["--min-time", "0.001", "--rounds", "1", "--skip-without-numba"],
                       figures) == 0
    out = capsys.readouterr().out
    for name in slimpod.CONTACT_MODELS:
        for integrator in (name, f"{name}+rk4"):  # the adaptive default, the RK4 ablation
            assert figures[f"slimpod_{integrator.replace('+', '_')}_stride_us"] > 0.0
            assert re.search(rf"^  {re.escape(integrator)} .* right-hand sides per stride, "
                             r"0 of 8 fail\)$", out, re.MULTILINE)
    assert figures["slimpod_stride_us"] == figures["slimpod_honest_stride_us"]
    assert figures["slimpod_rk4_over_default"] == pytest.approx(
        figures["slimpod_honest_rk4_stride_us"] / figures["slimpod_honest_stride_us"], rel=1e-12)
    assert re.search(r"Slimpod stride \(honest\) <= 100 us: (met|NOT met)", out)
