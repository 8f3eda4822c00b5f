"""The recorded gait read back from a real recording, and the frame clock."""

from __future__ import annotations

from pathlib import Path

import pytest

from pronk_ros.analysis.animation import AnimationError, frame_times, read_recorded_gait


@pytest.mark.ros
def test_speed_sets_the_frames_of_a_window(recorded_run_bag: Path) -> None:
    gait = read_recorded_gait(recorded_run_bag)
    assert gait.hips.shape[1] == 1  # the SLIP's virtual leg
    times = frame_times(gait, start=1.0, duration=2.0, speed=0.5, fps=10)
    assert len(times) == 40 and times[0] == 1.0 and times[1] == pytest.approx(1.05)
    with pytest.raises(AnimationError, match="outside the recording"):
        frame_times(gait, start=gait.duration + 1.0)
