"""The stride drawing (stride_plot.py): PNGs of Slimpod and SLIP strides that read back."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from pronk_ros.analysis.stride_plot import DPI, FIGURE_SIZE, _leg_angles, plot_stride
from pronk_ros.core import slimpod, slip
from pronk_ros.core.errors import InvalidStateError
from pronk_ros.core.parameters import nominal_slimpod, nominal_slip
from pronk_ros.core.states import Apex, Command, Phase

L0 = nominal_slip().rest_length
SWITCH = Command(math.radians(19.82), 0.9219 * L0, L0)
EXPECTED_SHAPE = (round(FIGURE_SIZE[1] * DPI), round(FIGURE_SIZE[0] * DPI), 4)


def _read_back(path: Path) -> np.ndarray:
    assert path.stat().st_size > 10_000
    image = imread(path)
    assert image.shape == EXPECTED_SHAPE
    assert np.ptp(image[..., :3]) > 0.5  # something was drawn, not a blank canvas
    return image


def test_slimpod_stride_png(tmp_path: Path) -> None:
    params = nominal_slimpod()
    result = slimpod.simulate_stride(Apex(0.195, 1.6, pitch=0.03), SWITCH, params,
                                     trajectory=True)
    written = plot_stride(result, params, tmp_path / "slimpod.png")
    assert written == tmp_path / "slimpod.png"
    _read_back(written)


def test_slip_stride_png(tmp_path: Path) -> None:
    params = nominal_slip()
    result = slip.simulate_stride(Apex(0.195, 1.6), SWITCH, params, trajectory=True)
    _read_back(plot_stride(result, params, str(tmp_path / "slip.png")))


def test_failed_stride_is_drawn_up_to_the_failure(tmp_path: Path) -> None:
    params = nominal_slimpod()
    result = slimpod.simulate_stride(Apex(0.195, 1.6, pitch_rate=8.0), SWITCH, params,
                                     trajectory=True)
    assert not result.ok
    _read_back(plot_stride(result, params, tmp_path / "fall.png"))


def test_stride_without_trajectory_is_refused(tmp_path: Path) -> None:
    params = nominal_slimpod()
    result = slimpod.simulate_stride(Apex(0.195, 1.6), SWITCH, params)
    with pytest.raises(InvalidStateError, match="trajectory=True"):
        plot_stride(result, params, tmp_path / "none.png")


def test_slip_toe_is_reconstructed_at_the_touchdown_angle() -> None:
    result = slip.simulate_stride(Apex(0.195, 1.6), SWITCH, nominal_slip(), trajectory=True)
    traj = result.trajectory
    assert traj is not None
    angles = _leg_angles(traj)[:, 0]
    stance = np.flatnonzero(traj.phase != Phase.FLIGHT)
    assert angles[stance[0]] == pytest.approx(SWITCH.angle, abs=1e-6)
    assert angles[0] == angles[stance[0]]  # held through the flight before touchdown
    toe = traj.y[stance] + traj.leg_length[stance, 0] * np.sin(angles[stance])
    assert np.ptp(toe) < 1e-9
