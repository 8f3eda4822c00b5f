"""The two-parameter comparison (ours): its runs and its stability count, reduced."""

from __future__ import annotations

import math

import pytest

from pronk_ros.analysis.two_parameter import (
    binding_counts,
    main,
    outcome,
    stability_count,
    with_loop,
)
from pronk_ros.core.scenario import load_scenario

BIAS = load_scenario("bias_minus_5")


def test_the_loops_differ_only_in_the_adapter_law() -> None:
    assert not with_loop(BIAS, "none").adaptive
    assert with_loop(BIAS, "mit2").adapter.law == "mit2" and with_loop(BIAS, "mit2").adaptive
    paper, ours = outcome(with_loop(BIAS, "mit"), 30), outcome(with_loop(BIAS, "mit2"), 30)
    assert paper.output_bias == -0.05 and ours.output_bias > -0.05
    assert ours.error < paper.error and not ours.failure


def test_the_stability_count_covers_every_target() -> None:
    stable, found, radii = stability_count("torque", "mit2", grid=2)
    assert len(radii) == 4 and found == sum(not math.isnan(r) for r in radii)
    assert 0 <= stable <= found


def test_the_command_prints_the_count(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--input-set", "traction", "--contact", "honest", "--grid", "1",
                 "--no-scenarios", "--bindings"]) == 0
    out = capsys.readouterr().out
    assert "traction mit: " in out and "traction mit2: " in out and "of 1 targets" in out
    assert ("traction mit2, seeded from a run: 1 stable, 1 with a fixed point; binding "
            "elsewhere: none") in out


def test_the_binding_count_names_a_constraint_at_every_target_not_held() -> None:
    held, found, bindings = binding_counts("traction", "mit2", grid=2)
    assert held <= found <= 4 and held + sum(bindings.values()) == 4
    assert held < 4 and "friction" in bindings  # the honest cones bind (docs page)
