"""`pronk deadbeat`: the dead-beat command from the command line, JSON, overrides, errors.

Named ``test_deadbeat_verb`` because pytest's default import mode needs test basenames to be
unique and tests/core/test_deadbeat.py exists.
"""

from __future__ import annotations

import json
import math

import pytest

from pronk_ros.cli import main
from pronk_ros.core.approximate_map import ApproximateMap
from pronk_ros.core.deadbeat import CommandBounds, deadbeat_command
from pronk_ros.core.parameters import nominal_slip
from pronk_ros.core.states import Apex

STATE = ["--height", "0.2", "--speed", "1.55", "--target-height", "0.195",
         "--target-speed", "1.6"]
KEYS = {"angle", "r_td", "r_lo", "feasible", "residual", "predicted_height",
        "predicted_speed", "failure"}


def exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse usage errors
        return int(exc.code or 0)


def deadbeat_json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, object]:
    assert exit_code(["deadbeat", *argv, "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    record = json.loads(out)
    assert set(record) == KEYS
    return record  # type: ignore[no-any-return]


@pytest.mark.parametrize("extra, fmap, mode", [
    ([], ApproximateMap(nominal_slip()), "pinned"),
    (["--reading", "P3", "--variant", "v1"], ApproximateMap(nominal_slip("P3"), "v1"), "pinned"),
    (["--stiffness", "10000", "--damping", "60", "--mass", "9.5", "--gravity", "9.81"],
     ApproximateMap(nominal_slip().with_changes(stiffness=10000.0, damping=60.0, mass=9.5,
                                                gravity=9.81)), "pinned"),
    (["--bias-height", "-0.00975"], ApproximateMap(nominal_slip(), bias_height=-0.00975),
     "pinned"),
    (["--mode", "regularised"], ApproximateMap(nominal_slip()), "regularised"),
])
def test_json_is_the_dead_beat_solution(extra: list[str], fmap: ApproximateMap, mode: str,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    record = deadbeat_json([*STATE, *extra], capsys)
    expected = deadbeat_command(Apex(0.2, 1.55), Apex(0.195, 1.6), fmap,
                                mode=mode)  # type: ignore[arg-type]
    assert expected.feasible and expected.predicted_apex is not None
    assert record == {"angle": expected.command.angle, "r_td": expected.command.r_td,
                      "r_lo": expected.command.r_lo, "feasible": True,
                      "residual": expected.residual,
                      "predicted_height": expected.predicted_apex.height,
                      "predicted_speed": expected.predicted_apex.speed, "failure": None}
    assert record["predicted_height"] == pytest.approx(0.195, rel=1e-8)


def test_rest_length_override_scales_the_bounds(capsys: pytest.CaptureFixture[str]) -> None:
    record = deadbeat_json(["--height", "0.4", "--speed", "2.2", "--target-height", "0.4",
                            "--target-speed", "2.2", "--rest-length", "0.35"], capsys)
    bounds = CommandBounds.for_leg(0.35)
    assert record["feasible"] is True and record["r_lo"] == pytest.approx(0.35)
    assert bounds.r_td_min <= record["r_td"] <= bounds.r_td_max  # type: ignore[operator]


def test_unreachable_target_is_flagged_not_an_error(capsys: pytest.CaptureFixture[str]) -> None:
    record = deadbeat_json(["--height", "0.195", "--speed", "1.6", "--target-height", "0.6",
                            "--target-speed", "1.6"], capsys)
    assert record["feasible"] is False and record["failure"] is None
    assert isinstance(record["residual"], float) and record["residual"] > 0.1
    assert math.radians(2.0) <= record["angle"] <= math.radians(45.0)  # type: ignore[operator]


def test_state_without_any_stride_reports_the_failure(capsys: pytest.CaptureFixture[str]) -> None:
    record = deadbeat_json(["--height", "0.08", "--speed", "1.6", "--target-height", "0.195",
                            "--target-speed", "1.6"], capsys)
    assert record["failure"] == "no_touchdown" and record["residual"] is None
    assert record["feasible"] is False and record["predicted_height"] is None


def test_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert exit_code(["deadbeat", *STATE]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("command: angle ") and "r_lo 0.175000 m (1.0000 l0)" in lines[0]
    assert lines[1].startswith("predicted next apex (v3): height 0.195000 m, speed 1.600000")
    assert lines[1].endswith("(dead-beat)")


def _replace(argv: list[str], flag: str, value: str) -> list[str]:
    out = list(argv)
    out[out.index(flag) + 1] = value
    return out


@pytest.mark.parametrize("argv, fragment", [
    (_replace(STATE, "--height", "nan"), "argument --height: must be finite"),
    (_replace(STATE, "--height", "-1"), "Apex.height must be > 0"),
    (_replace(STATE, "--height", "1e308"), "Apex.height must lie in [0, 10]"),
    (_replace(STATE, "--target-speed", "0"), "target speed must be > 0"),
    (_replace(STATE, "--target-height", "0.05"), "lowest touchdown height"),
    ([*STATE, "--mode", "free"], "argument --mode: invalid choice"),
    ([*STATE, "--stiffness", "0"], "SlipParams.stiffness"),
    (STATE[:-2], "required: --target-speed"),
])
def test_bad_arguments_give_one_line_and_exit_code_2(argv: list[str], fragment: str,
                                                     capsys: pytest.CaptureFixture[str],
                                                     ) -> None:
    assert exit_code(["deadbeat", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1
    assert fragment in captured.err and "Traceback" not in captured.err


def test_map_overrides_are_not_flags_of_deadbeat(capsys: pytest.CaptureFixture[str]) -> None:
    # The robot flags (--stiffness, ...) are the model; reported by the `pronk` parser.
    assert exit_code(["deadbeat", *STATE, "--map-stiffness", "1000"]) == 2
    assert "unrecognized arguments: --map-stiffness" in capsys.readouterr().err
