"""pronk bag animate on a real recording: frame count, frames that show the robot, refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib import animation
from PIL import Image

from pronk_ros.cli import main as pronk


@pytest.mark.ros
def test_a_gif_of_the_recorded_run_has_duration_times_fps_frames(
        recorded_run_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run.gif"
    assert pronk(["bag", "animate", str(recorded_run_bag), "-o", str(out), "--start", "0.5",
                  "--duration", "1.5", "--fps", "10"]) == 0
    assert "15 frames at 10 fps" in capsys.readouterr().out
    with Image.open(out) as gif:
        assert gif.n_frames == 15
        gif.seek(7)
        frame = np.asarray(gif.convert("RGB"), dtype=int)
    # The body box (blue), a toe (grey, green or red) and the ground (brown) are drawn.
    blue = (frame[..., 2] > 150) & (frame[..., 0] < 120) & (frame[..., 1] < 140)
    assert blue.sum() > 200
    brown = (np.abs(frame[..., 0] - 0x8c) < 40) & (np.abs(frame[..., 1] - 0x6d) < 40) & (
        frame[..., 2] < 130)
    assert brown.sum() > 1000


@pytest.mark.ros
def test_no_output_among_the_bag_files_and_no_unknown_format(
        recorded_run_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = sorted(p.name for p in recorded_run_bag.iterdir())
    for output in (recorded_run_bag / "run.gif", recorded_run_bag / "metadata.yaml",
                   tmp_path / "run.avi"):
        assert pronk(["bag", "animate", str(recorded_run_bag), "-o", str(output)]) == 1
        error = capsys.readouterr().err
        assert error.count("\n") == 1 and "error" in error
    assert sorted(p.name for p in recorded_run_bag.iterdir()) == before
    if not animation.writers.is_available("ffmpeg"):
        assert pronk(["bag", "animate", str(recorded_run_bag), "-o",
                      str(tmp_path / "run.mp4")]) == 1
        assert "MP4 needs ffmpeg" in capsys.readouterr().err
