"""Replay a recorded plant into a new controller/adapter pair: same parameters, same commands."""

from __future__ import annotations

import pytest

from pronk_ros.bag.recorded_run import read_recorded_run
from pronk_ros.cli import main
from pronk_ros.ros.rerun import rerun
from tests.conftest import RECORDED_SCENARIO

pytestmark = pytest.mark.ros


def test_same_parameters_reproduce_the_recorded_commands(recorded_run_bag, tmp_path,
                                                         ros_domain) -> None:
    result = rerun(recorded_run_bag, tmp_path / "same", RECORDED_SCENARIO, {},
                   domain_id=ros_domain)
    assert all(r.clean for r in result.reports), [r.describe() for r in result.reports]
    assert result.answered == 16
    assert result.difference.strides == 16 and result.difference.identical
    replayed = read_recorded_run(tmp_path / "same")
    assert [s.stride for s in replayed.strides] == list(range(16))
    assert all(s.estimate is not None for s in replayed.strides[1:])


def test_another_gain_changes_the_commands_from_the_first_adapted_stride(
        recorded_run_bag, tmp_path, ros_domain, capsys) -> None:
    result = rerun(recorded_run_bag, tmp_path / "gain", RECORDED_SCENARIO,
                   {"pronk_adapter": {"gain": 1.2}}, domain_id=ros_domain)
    assert result.difference.first_differing == 1  # stride 0 is solved before any update
    assert result.difference.map_stiffness > 0.0
    code = main(["bag", "rerun", str(recorded_run_bag), "-o", str(tmp_path / "cli"),
                 "--scenario", RECORDED_SCENARIO, "--param", "pronk_adapter:gain:=1.2"])
    assert code == 0
    assert "commands differ from stride 1" in capsys.readouterr().out
