"""`pronk stride`: one stride from the command line, JSON output, usage errors."""

from __future__ import annotations

import argparse
import importlib.util
import json
import math

import pytest

from pronk_ros.cli import main
from pronk_ros.cli.model_arguments import add_stride_arguments, stride_inputs
from pronk_ros.core.parameters import SlimpodParams, SlipParams, nominal_slip
from pronk_ros.core.slip import simulate_stride
from pronk_ros.core.states import Apex, Command

FIXED_P6 = ["--height", "0.195", "--speed", "1.6", "--angle", str(math.radians(19.82)),
            "--r-td", str(0.9219 * 0.175), "--r-lo", "0.175"]
HAS_SLIMPOD = importlib.util.find_spec("pronk_ros.core.slimpod") is not None


def exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse usage errors
        return int(exc.code or 0)


def stride_json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, object]:
    assert exit_code(["stride", *argv, "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    record = json.loads(out)
    apex_fields = {"height", "speed", "pitch", "pitch_rate", "failure"}
    slimpod = "slimpod" in argv
    assert set(record) == apex_fields | ({"contact", "friction", "torque_limit"} if slimpod
                                         else set())
    return record  # type: ignore[no-any-return]


@pytest.mark.parametrize("extra, params, command", [
    ([], nominal_slip(), Command(math.radians(19.82), 0.9219 * 0.175, 0.175)),
    (["--reading", "P3", "--torque", "2.5"], nominal_slip("P3"),
     Command(math.radians(19.82), 0.9219 * 0.175, 0.175, torque=2.5)),
    (["--torque", "2.5", "--torque-law", "proportional"], nominal_slip(),
     Command(math.radians(19.82), 0.9219 * 0.175, 0.175, torque=2.5, torque_law="proportional")),
    (["--stiffness", "10000", "--damping", "50", "--mass", "8", "--rest-length", "0.18",
      "--gravity", "9.81"],
     SlipParams(mass=8.0, stiffness=10000.0, damping=50.0, rest_length=0.18, gravity=9.81),
     Command(math.radians(19.82), 0.9219 * 0.175, 0.175)),
])
def test_json_is_the_slip_plants_next_apex(extra: list[str], params: SlipParams,
                                           command: Command,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    record = stride_json([*FIXED_P6, *extra], capsys)
    expected = simulate_stride(Apex(0.195, 1.6), command, params).next_apex
    assert expected is not None
    assert record == {"height": expected.height, "speed": expected.speed, "pitch": 0.0,
                      "pitch_rate": 0.0, "failure": None}


def test_a_fall_is_reported_as_a_failure_kind(capsys: pytest.CaptureFixture[str]) -> None:
    record = stride_json(["--height", "0.15", "--speed", "1.6", "--angle", "0.1",
                          "--r-td", "0.175", "--r-lo", "0.175"], capsys)
    assert record == {"height": None, "speed": None, "pitch": None, "pitch_rate": None,
                      "failure": "no_touchdown"}


def test_text_output_names_the_apex_and_events(capsys: pytest.CaptureFixture[str]) -> None:
    assert exit_code(["stride", *FIXED_P6]) == 0
    out = capsys.readouterr().out
    assert out.startswith("next apex: height 0.1950")
    assert "touchdown" in out and "bottom" in out and "liftoff" in out and "apex" in out
    assert exit_code(["stride", *FIXED_P6[:-1], "0.05"]) == 0  # r_lo below bottom
    assert capsys.readouterr().out.startswith("failure: no_liftoff")


def _replace(argv: list[str], flag: str, value: str) -> list[str]:
    out = list(argv)
    out[out.index(flag) + 1] = value
    return out


@pytest.mark.parametrize("argv, fragment", [
    (_replace(FIXED_P6, "--height", "abc"), "argument --height: not a number: 'abc'"),
    (_replace(FIXED_P6, "--height", "-0.2"), "Apex.height must be > 0"),
    (_replace(FIXED_P6, "--height", "0"), "Apex.height must be > 0"),
    (_replace(FIXED_P6, "--height", "1e308"), "Apex.height must lie in [0, 10]"),
    (_replace(FIXED_P6, "--r-td", "1e308"), "Command.r_td must lie in"),
    (_replace(FIXED_P6, "--speed", "nan"), "argument --speed: must be finite"),
    (_replace(FIXED_P6, "--angle", "inf"), "argument --angle: must be finite"),
    (_replace(FIXED_P6, "--angle", "2.0"), "Command.angle"),
    (_replace(FIXED_P6, "--r-td", "-0.1"), "leg lengths must be > 0"),
    ([*FIXED_P6, "--stiffness", "0"], "SlipParams.stiffness"),
    ([*FIXED_P6, "--damping", "-1"], "SlipParams.damping"),
    ([*FIXED_P6, "--mass", "NaN"], "argument --mass: must be finite"),
    ([*FIXED_P6, "--reading", "P4"], "argument --reading: invalid choice"),
    ([*FIXED_P6, "--plant", "hopper"], "argument --plant: invalid choice"),
    (FIXED_P6[2:], "required: --height"),
])
def test_bad_arguments_give_one_line_and_exit_code_2(argv: list[str], fragment: str,
                                                     capsys: pytest.CaptureFixture[str],
                                                     ) -> None:
    assert exit_code(["stride", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and captured.err.startswith("pronk stride: error: ")
    assert fragment in captured.err
    assert "Traceback" not in captured.err


def test_unknown_flags_are_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert exit_code(["stride", *FIXED_P6, "--bogus"]) == 2  # reported by the `pronk` parser
    err = capsys.readouterr().err
    assert "unrecognized arguments: --bogus" in err and "Traceback" not in err


def test_stride_arguments_are_reusable_by_other_verbs() -> None:
    parser = argparse.ArgumentParser()
    add_stride_arguments(parser)
    args = parser.parse_args([*FIXED_P6, "--plant", "slimpod", "--stiffness", "3000",
                              "--damping", "20", "--mass", "10"])
    apex, command, params = stride_inputs(args)
    assert apex == Apex(0.195, 1.6)
    assert command == Command(math.radians(19.82), 0.9219 * 0.175, 0.175)
    # For the Slimpod, stiffness and damping are per planar leg.
    assert isinstance(params, SlimpodParams)
    assert (params.leg_stiffness, params.leg_damping, params.mass) == (3000.0, 20.0, 10.0)
    assert params.template().stiffness == 9000.0


@pytest.mark.skipif(not HAS_SLIMPOD, reason="pronk_ros.core.slimpod not written yet")
def test_slimpod_plant_gives_its_own_next_apex(capsys: pytest.CaptureFixture[str]) -> None:
    from pronk_ros.core.parameters import nominal_slimpod
    from pronk_ros.core.slimpod import simulate_stride as slimpod_stride

    record = stride_json([*FIXED_P6, "--plant", "slimpod"], capsys)
    result = slimpod_stride(Apex(0.195, 1.6), Command(math.radians(19.82), 0.9219 * 0.175,
                                                      0.175), nominal_slimpod())
    if result.next_apex is None:
        assert record["failure"] == result.failure.value  # type: ignore[union-attr]
    else:
        assert record["height"] == result.next_apex.height
        assert record["pitch"] == result.next_apex.pitch


TORQUE_AT_X_STAR = ["--height", "0.195", "--speed", "1.6", "--angle", str(math.radians(26.17)),
                    "--r-td", "0.175", "--r-lo", "0.175", "--torque", "7", "--plant", "slimpod"]


@pytest.mark.parametrize("extra, mu, limit", [([], 0.8, 30.0),
                                              (["--torque-limit", "15"], 0.8, 15.0),
                                              (["--friction", "1.0"], 1.0, 30.0)])
def test_slimpod_json_reports_contact_extremes_within_the_cone_and_limit(
        extra: list[str], mu: float, limit: float, capsys: pytest.CaptureFixture[str]) -> None:
    from pronk_ros.core.parameters import nominal_slimpod
    from pronk_ros.core.slimpod import SlimpodOptions
    from pronk_ros.core.slimpod import simulate_stride as slimpod_stride

    record = stride_json([*TORQUE_AT_X_STAR, *extra], capsys)
    assert (record["friction"], record["torque_limit"]) == (mu, limit)
    expected = slimpod_stride(Apex(0.195, 1.6), Command(math.radians(26.17), 0.175, 0.175, 7.0),
                              nominal_slimpod().with_changes(torque_limit=limit),
                              options=SlimpodOptions(friction=mu))
    legs = record["contact"]
    assert isinstance(legs, list) and len(legs) == 3
    for leg, want in zip(legs, expected.contact, strict=True):
        assert leg == {"touched": True, "min_normal_force": want.min_normal_force,
                       "max_friction_ratio": want.max_friction_ratio,
                       "peak_hip_torque": want.peak_hip_torque}
        assert leg["min_normal_force"] >= 0.0
        # Held up to the adaptive integrator's switch location (tests/core/test_slimpod.py).
        assert leg["max_friction_ratio"] <= mu * (1.0 + 1e-4) or record["failure"] == "slip"
        assert leg["peak_hip_torque"] <= limit * (1.0 + 1e-6)


def test_slimpod_json_bilateral_ablation_shows_legs_pulling(
        capsys: pytest.CaptureFixture[str]) -> None:
    record = stride_json([*TORQUE_AT_X_STAR, "--contact", "bilateral"], capsys)
    assert record["friction"] is None
    assert min(leg["min_normal_force"] for leg in record["contact"]) < 0.0  # type: ignore


@pytest.mark.parametrize("extra", [["--contact", "bilateral", "--friction", "0.5"],
                                   ["--friction", "-1"]])
def test_contact_arguments_that_do_not_fit_are_one_line_errors(
        extra: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert exit_code(["stride", *TORQUE_AT_X_STAR, *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


def test_torque_limit_needs_the_slimpod(capsys: pytest.CaptureFixture[str]) -> None:
    assert exit_code(["stride", *FIXED_P6, "--torque-limit", "15"]) == 2
    assert "--torque-limit needs --plant slimpod" in capsys.readouterr().err
