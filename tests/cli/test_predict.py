"""`pronk predict`: the map's next apex from the command line, variants, overrides, errors."""

from __future__ import annotations

import json
import math

import pytest

from pronk_ros.cli import main
from pronk_ros.core.approximate_map import ApproximateMap
from pronk_ros.core.parameters import nominal_slimpod, nominal_slip
from pronk_ros.core.states import Apex, Command

FIXED_P6 = ["--height", "0.195", "--speed", "1.6", "--angle", str(math.radians(19.82)),
            "--r-td", str(0.9219 * 0.175), "--r-lo", "0.175"]
APEX = Apex(0.195, 1.6)
COMMAND = Command(math.radians(19.82), 0.9219 * 0.175, 0.175)


def exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse usage errors
        return int(exc.code or 0)


def predict_json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, object]:
    assert exit_code(["predict", *argv, "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    record = json.loads(out)
    assert set(record) == {"height", "speed", "pitch", "pitch_rate", "failure"}
    return record  # type: ignore[no-any-return]


@pytest.mark.parametrize("extra, fmap", [
    ([], ApproximateMap(nominal_slip())),
    (["--variant", "v1"], ApproximateMap(nominal_slip(), "v1")),
    (["--variant", "v0", "--reading", "P3"], ApproximateMap(nominal_slip("P3"), "v0")),
    (["--map-stiffness", "9600", "--map-damping", "60", "--map-mass", "9.5"],
     ApproximateMap(nominal_slip().with_changes(stiffness=9600.0, damping=60.0, mass=9.5))),
    (["--stiffness", "10000", "--rest-length", "0.18", "--map-stiffness", "11000"],
     ApproximateMap(nominal_slip().with_changes(stiffness=11000.0, rest_length=0.18))),
    (["--bias-height", "-0.00975", "--bias-speed", "-0.08"],
     ApproximateMap(nominal_slip(), bias_height=-0.00975, bias_speed=-0.08)),
    (["--plant", "slimpod"], ApproximateMap(nominal_slimpod().template())),
])
def test_json_is_the_maps_prediction(extra: list[str], fmap: ApproximateMap,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    record = predict_json([*FIXED_P6, *extra], capsys)
    expected = fmap.predict(APEX, COMMAND).next_apex
    assert expected is not None
    assert record == {"height": expected.height, "speed": expected.speed, "pitch": 0.0,
                      "pitch_rate": 0.0, "failure": None}


def test_variants_differ_and_v3_is_the_default(capsys: pytest.CaptureFixture[str]) -> None:
    heights = {v: predict_json([*FIXED_P6, "--variant", v], capsys)["height"]
               for v in ("v0", "v1", "v3")}
    assert predict_json(FIXED_P6, capsys)["height"] == heights["v3"]
    assert len(set(heights.values())) == 3


def test_a_predicted_fall_is_a_failure_kind(capsys: pytest.CaptureFixture[str]) -> None:
    record = predict_json(["--height", "0.15", "--speed", "1.6", "--angle", "0.1",
                           "--r-td", "0.175", "--r-lo", "0.175"], capsys)
    assert record == {"height": None, "speed": None, "pitch": None, "pitch_rate": None,
                      "failure": "no_touchdown"}


def test_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert exit_code(["predict", *FIXED_P6]) == 0
    assert capsys.readouterr().out.startswith("predicted next apex (v3): height 0.1934")
    assert exit_code(["predict", *FIXED_P6[:-1], "0.05"]) == 0
    assert capsys.readouterr().out == "predicted failure (v3): no_liftoff\n"


def _replace(argv: list[str], flag: str, value: str) -> list[str]:
    out = list(argv)
    out[out.index(flag) + 1] = value
    return out


@pytest.mark.parametrize("argv, fragment", [
    (_replace(FIXED_P6, "--height", "-0.2"), "Apex.height must be > 0"),
    (_replace(FIXED_P6, "--height", "1e308"), "Apex.height must lie in [0, 10]"),
    (_replace(FIXED_P6, "--speed", "nan"), "argument --speed: must be finite"),
    ([*FIXED_P6, "--torque", "1.5"], "--torque must be 0"),
    ([*FIXED_P6, "--variant", "v2"], "argument --variant: invalid choice"),
    ([*FIXED_P6, "--map-stiffness", "-5"], "SlipParams.stiffness"),
    ([*FIXED_P6, "--map-mass", "inf"], "argument --map-mass: must be finite"),
    ([*FIXED_P6, "--bias-height", "x"], "argument --bias-height: not a number"),
    (FIXED_P6[2:], "required: --height"),
])
def test_bad_arguments_give_one_line_and_exit_code_2(argv: list[str], fragment: str,
                                                     capsys: pytest.CaptureFixture[str],
                                                     ) -> None:
    assert exit_code(["predict", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and captured.err.startswith("pronk predict: error: ")
    assert fragment in captured.err
