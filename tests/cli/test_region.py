"""`pronk region`: the controllable region to a PNG, with a summary on stdout."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pronk_ros.cli import main
from pronk_ros.core.approximate_map import ApproximateMap
from pronk_ros.core.controllable_region import controllable_region
from pronk_ros.core.parameters import nominal_slip

GRID = ["--heights", "0.14", "0.30", "5", "--speeds", "1.0", "2.6", "5"]


def exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse usage errors
        return int(exc.code or 0)


@pytest.mark.parametrize("reading", ["P6", "P3"])
def test_summary_matches_the_core_region_and_writes_the_png(
        reading: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "region.png"
    assert exit_code(["region", *GRID, "--reading", reading, "-o", str(out), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    region = controllable_region(ApproximateMap(nominal_slip(reading)),
                                 np.linspace(0.14, 0.30, 5), np.linspace(1.0, 2.6, 5))
    assert record == {"controllable": int(region.feasible.sum()), "targets": 25,
                      "table2_controllable": 4, "table2_targets": 4, "output": str(out)}
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_oracle_uses_the_plant(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "plant.png"
    argv = ["region", "--heights", "0.19", "0.25", "2", "--speeds", "1.4", "1.8", "2",
            "--oracle", "-o", str(out)]
    assert exit_code(argv) == 0
    text = capsys.readouterr().out
    assert text == ("controllable (plant (oracle)): 4/4 targets; Table 2 region: 4/4; "
                    f"wrote {out}\n")


@pytest.mark.parametrize("argv, fragment", [
    (["--heights", "0.3", "0.2", "5"], "finite LO < HI and N >= 2"),
    (["--speeds", "1", "2", "x"], "invalid literal"),
    (["--heights", "0.1", "0.2"], "expected 3 arguments"),
    (["--stiffness", "-1"], "SlipParams.stiffness"),
])
def test_bad_arguments_give_one_line_and_exit_code_2(argv: list[str], fragment: str,
                                                     tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert exit_code(["region", *argv, "-o", str(tmp_path / "x.png")]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert fragment in captured.err
    assert not (tmp_path / "x.png").exists()
