"""The recorded gait read back from a real recording, and the frame clock."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pronk_ros.analysis.animation import AnimationError, frame_times, read_recorded_gait


@pytest.mark.ros
def test_speed_sets_the_frames_of_a_window(recorded_run_bag: Path) -> None:
    gait = read_recorded_gait(recorded_run_bag)
    assert gait.hips.shape[1] == 1  # the SLIP's virtual leg
    # Lockstep records a stride's markers in one array: every 100 Hz sample is an instant.
    assert len(gait.time) > 100 and np.allclose(np.diff(gait.time), 0.01, rtol=0, atol=1e-9)
    times = frame_times(gait, start=1.0, duration=2.0, speed=0.5, fps=10)
    assert len(times) == 40 and times[0] == 1.0 and times[1] == pytest.approx(1.05)
    with pytest.raises(AnimationError, match="outside the recording"):
        frame_times(gait, start=gait.duration + 1.0)
