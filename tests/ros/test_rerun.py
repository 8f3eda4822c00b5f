"""Replay a recorded plant into a new controller/adapter pair: same parameters, same commands."""

from __future__ import annotations

import time

import pytest

from pronk_ros.analysis.recorded_run import read_recorded_run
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


def test_an_existing_output_or_a_bag_path_is_refused_at_once(recorded_run_bag, tmp_path,
                                                             capsys) -> None:
    """Before: the recorder refused the directory and died; the re-run waited ~100 s for it,
    then raised a traceback."""
    (tmp_path / "taken").mkdir()
    for output in (tmp_path / "taken", recorded_run_bag):
        started = time.monotonic()
        assert main(["bag", "rerun", str(recorded_run_bag), "-o", str(output)]) == 1
        assert time.monotonic() - started < 15.0  # was ~100 s
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("pronk bag") and "error:" in err, err


@pytest.mark.parametrize(("param", "says"), [
    ("pronk_adapter:gain:=.nan", "the value must be finite"),
    ("pronk_adapter:gain:=nan", "the value must be finite"),
    ("pronk_sim:plant:=slip", "unknown node pronk_sim"),
])
def test_bad_overrides_are_refused_before_anything_starts(recorded_run_bag, tmp_path, param,
                                                          says, capsys) -> None:
    started = time.monotonic()
    assert main(["bag", "rerun", str(recorded_run_bag), "-o", str(tmp_path / "new"),
                 "--param", param]) == 1
    assert time.monotonic() - started < 15.0  # was ~100 s
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err, err
    assert not (tmp_path / "new").exists()


def test_a_node_that_refuses_its_parameters_ends_the_rerun_at_once(recorded_run_bag, tmp_path,
                                                                   ros_domain, capsys) -> None:
    """An out-of-range gain: the adapter exits with its reason, the re-run says so (it used to
    wait 60 s for the dead node's subscription, then raise)."""
    started = time.monotonic()
    assert main(["bag", "rerun", str(recorded_run_bag), "-o", str(tmp_path / "new"),
                 "--param", "pronk_adapter:gain:=-5.0"]) == 1
    assert time.monotonic() - started < 45.0
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("pronk bag: error: pronk_adapter exited with 1 before the "
                              "re-run started: pronk_adapter: error: "), err
    assert "gain" in err[-1]
