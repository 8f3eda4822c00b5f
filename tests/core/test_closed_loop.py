"""The in-process closed loop: determinism, bookkeeping, and adaptation at the SLIP level."""

from __future__ import annotations

import pytest

from pronk_ros.core.closed_loop import run_closed_loop, weighted_error
from pronk_ros.core.scenario import load_scenario

SLIP_S2 = load_scenario("stiffness_low_20_radial").with_changes(plant="slip", strides=40)


def test_same_scenario_gives_identical_records() -> None:
    assert run_closed_loop(SLIP_S2).records == run_closed_loop(SLIP_S2).records


def test_records_chain_apexes_predictions_and_updates() -> None:
    run = run_closed_loop(SLIP_S2)
    assert [r.stride for r in run.records] == list(range(40))
    for previous, record in zip(run.records, run.records[1:], strict=False):
        assert record.apex == previous.result.next_apex
        assert record.update is not None and record.update.accepted
        assert record.update.previous_stiffness == previous.stiffness
        assert record.stiffness == record.update.stiffness
        e_z, e_v = previous.error
        assert (record.update.error_height, record.update.error_speed) == (e_z, e_v)
    assert run.records[0].update is None
    assert run.records[0].stiffness == pytest.approx(0.8 * 12000.0)


def test_non_adaptive_run_keeps_the_miscalibrated_stiffness() -> None:
    run = run_closed_loop(SLIP_S2, adaptive=False)
    assert {r.stiffness for r in run.records} == {0.8 * 12000.0}
    assert all(r.update is None for r in run.records)


def test_adaptation_removes_the_stiffness_miscalibration_on_slip() -> None:
    """physics.md G: 20 % low map stiffness, non-adaptive e_z ~ 21 %, adaptive ~ 0.3 %."""
    target = SLIP_S2.target
    fixed = run_closed_loop(SLIP_S2, adaptive=False).apexes[-1]
    adapted_run = run_closed_loop(SLIP_S2, adaptive=True)
    adapted = adapted_run.apexes[-1]
    assert abs(fixed.height - target.height) / target.height > 0.10
    assert abs(adapted.height - target.height) / target.height < 0.02
    assert weighted_error(adapted, target) < 0.1 * weighted_error(fixed, target)
    assert adapted_run.records[-1].stiffness == pytest.approx(12000.0, rel=0.02)
