"""Drawing of one stride: a filmstrip of the robot at its gait events plus z, pitch and torque.

Works for the Slimpod (rigid body, three legs, `Trajectory.leg_angle` filled) and for the SLIP
template (point mass, one leg; the fixed stance toe is reconstructed from the leg length).
Rendered with matplotlib's Agg canvas directly, so no pyplot state or display is involved.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from pronk_ros.core.errors import InvalidStateError
from pronk_ros.core.parameters import SlimpodParams, SlipParams
from pronk_ros.core.slimpod import DEFAULT_OPTIONS
from pronk_ros.core.states import Phase, StrideResult, Trajectory

#: Size of the saved image: inches at DPI (1200 x 800 pixels).
FIGURE_SIZE = (12.0, 8.0)
DPI = 100
FRAME_COLUMNS = 4
PHASE_COLOURS = {Phase.FLIGHT: "0.55", Phase.COMPRESSION: "tab:blue",
                 Phase.DECOMPRESSION: "tab:orange"}
LEG_NAMES = ("front", "middle", "rear")


def plot_stride(result: StrideResult, params: SlimpodParams | SlipParams,
                path: str | Path) -> Path:
    """Draw one stride and save it as a PNG.

    Parameters
    ----------
    result : StrideResult
        A stride simulated with ``trajectory=True`` (Slimpod or SLIP template; a failed stride
        is drawn up to its failure).
    params : SlimpodParams or SlipParams
        The plant's parameters (hip offsets, rest length, torque limit).
    path : str or Path
        Output file; its parent directory must exist.

    Returns
    -------
    Path
        The written file: a filmstrip of the robot at the stride's gait events (body, legs,
        toes, coloured by template phase) over panels of z [m], pitch [deg] and hip torques
        [N m] against time, 1200 x 800 pixels.

    References
    ----------
    physics.md B.3 (events), D.2 (Slimpod geometry).
    """
    traj = result.trajectory
    if traj is None or len(traj.time) < 2:
        raise InvalidStateError("plot_stride needs a StrideResult simulated with "
                                "trajectory=True")
    angles = _leg_angles(traj)
    offsets = (tuple(params.hip_offsets) if isinstance(params, SlimpodParams)
               else (0.0,) * traj.leg_length.shape[1])
    figure = Figure(figsize=FIGURE_SIZE, dpi=DPI)
    FigureCanvasAgg(figure)
    frames = _frame_indices(result, traj)[:2 * FRAME_COLUMNS - 1]
    grid = figure.add_gridspec(3, FRAME_COLUMNS * 3, height_ratios=(1.0, 1.0, 1.5),
                               left=0.05, right=0.98, top=0.93, bottom=0.08, hspace=0.5,
                               wspace=0.9)
    status = "ok" if result.ok else f"failed: {result.failure.value}"  # type: ignore[union-attr]
    plant = "Slimpod" if isinstance(params, SlimpodParams) else "SLIP template"
    figure.suptitle(f"{plant} stride ({status})")
    reach = 0.6 * params.rest_length + max(abs(d) for d in offsets) + 0.5 * (
        DEFAULT_OPTIONS.body_length if isinstance(params, SlimpodParams) else 0.0)
    for number, index in enumerate(frames):
        row, column = divmod(number, FRAME_COLUMNS)
        ax = figure.add_subplot(grid[row, 3 * column:3 * column + 3])
        _draw_frame(ax, traj, angles, offsets, index, params, reach)
    _summary(figure.add_subplot(grid[1, 3 * FRAME_COLUMNS - 3:]), result)
    span = FRAME_COLUMNS
    axes = [figure.add_subplot(grid[2, k * span:(k + 1) * span]) for k in range(3)]
    _time_panels(axes, traj, params)
    out = Path(path)
    figure.savefig(out, format="png")
    return out


def _frame_indices(result: StrideResult, traj: Trajectory) -> list[int]:
    """Samples at the start, the virtual-leg events (and halfway between them), the end."""
    times = [traj.time[0]]
    for event in result.events:
        if event.leg is None and event.kind in ("touchdown", "bottom", "liftoff"):
            times.append(event.time)
    times.append(traj.time[-1])
    stance = times[1:-1]
    if len(stance) >= 2:
        times += [0.5 * (a + b) for a, b in zip(stance[:-1], stance[1:], strict=True)]
    return sorted({int(np.argmin(np.abs(traj.time - t))) for t in times})


def _leg_angles(traj: Trajectory) -> npt.NDArray[np.float64]:
    """World leg angles (N, legs): recorded, or for the SLIP template reconstructed from the
    fixed stance toe (the sign that keeps the toe still) and held through flight."""
    if traj.leg_angle is not None:
        return traj.leg_angle
    r = traj.leg_length[:, 0]
    angle = np.zeros_like(r)
    stance = np.flatnonzero(traj.phase != Phase.FLIGHT)
    if len(stance) >= 2:
        i, j = stance[0], stance[-1]
        reach = np.sqrt(np.clip(r**2 - traj.z**2, 0.0, None))
        candidates = [(traj.y[i] + a * reach[i], traj.y[j] + b * reach[j])
                      for a in (1.0, -1.0) for b in (1.0, -1.0)]
        toe = min(candidates, key=lambda pair: abs(pair[0] - pair[1]))[0]
        angle[stance] = np.arctan2(toe - traj.y[stance], traj.z[stance])
        angle[: i] = angle[i]
        angle[j + 1:] = angle[j]
    return angle[:, None]


def _legs(traj: Trajectory, angles: npt.NDArray[np.float64], offsets: tuple[float, ...],
          index: int) -> tuple[npt.NDArray[np.float64], ...]:
    """Hip and toe positions (y, z) of every leg at one sample [m]."""
    d = np.asarray(offsets)
    alpha = traj.pitch[index]
    hy = traj.y[index] + d * math.cos(alpha)
    hz = traj.z[index] + d * math.sin(alpha)
    r, phi = traj.leg_length[index], angles[index]
    return hy, hz, hy + r * np.sin(phi), hz - r * np.cos(phi)


def _draw_frame(ax: Axes, traj: Trajectory, angles: npt.NDArray[np.float64],
                offsets: tuple[float, ...], index: int, params: SlimpodParams | SlipParams,
                reach: float) -> None:
    y, z, alpha = traj.y[index], traj.z[index], traj.pitch[index]
    colour = PHASE_COLOURS[Phase(int(traj.phase[index]))]
    ax.axhline(0.0, color="0.3", linewidth=1.0)
    ax.plot(traj.y, traj.z, color="0.8", linewidth=0.8)
    hy, hz, toe_y, toe_z = _legs(traj, angles, offsets, index)
    for leg in range(len(hy)):
        grounded = abs(toe_z[leg]) < 1e-5
        shade = "k" if grounded else "0.5"
        ax.plot([hy[leg], toe_y[leg]], [hz[leg], toe_z[leg]], color=shade, linewidth=1.6,
                linestyle="-" if grounded else "--")
        ax.plot(toe_y[leg], toe_z[leg], "o", color=shade, markersize=3)
    if isinstance(params, SlimpodParams):
        ax.add_patch(Polygon(_body_outline(y, z, alpha), closed=True, facecolor=colour,
                             edgecolor="k", alpha=0.8))
    else:
        ax.plot(y, z, "o", color=colour, markersize=10, markeredgecolor="k")
    ax.set_xlim(y - reach, y + reach)
    ax.set_ylim(-0.02, max(0.3, float(np.max(traj.z)) + 0.08))
    ax.set_aspect("equal")
    ax.set_title(f"t = {traj.time[index] - traj.time[0]:.3f} s", fontsize=8, color=colour)
    ax.tick_params(labelsize=6)


def _summary(ax: Axes, result: StrideResult) -> None:
    """The stride's outcome and diagnostics as text."""
    ax.axis("off")
    lines = []
    if result.next_apex is not None:
        a = result.next_apex
        lines.append(f"next apex z  {a.height:.4f} m")
        lines.append(f"next speed   {a.speed:.3f} m/s")
        lines.append(f"next pitch   {math.degrees(a.pitch):.2f} deg, {a.pitch_rate:.3f} rad/s")
    else:
        lines.append(f"failure: {result.failure.value}")  # type: ignore[union-attr]
    for key in ("max_torque", "torque_saturation", "stance_time", "motor_work"):
        if key in result.diagnostics:
            lines.append(f"{key:<18} {result.diagnostics[key]:.3g}")
    ax.text(0.0, 1.0, "\n".join(lines), va="top", ha="left", fontsize=8, family="monospace",
            transform=ax.transAxes)


def _body_outline(y: float, z: float, alpha: float) -> npt.NDArray[np.float64]:
    half_l, half_h = 0.5 * DEFAULT_OPTIONS.body_length, 0.5 * DEFAULT_OPTIONS.body_height
    corners = np.array([[half_l, half_h], [-half_l, half_h], [-half_l, -half_h],
                        [half_l, -half_h]])
    c, s = math.cos(alpha), math.sin(alpha)
    return np.column_stack([y + c * corners[:, 0] - s * corners[:, 1],
                            z + s * corners[:, 0] + c * corners[:, 1]])


def _time_panels(axes: list[Axes], traj: Trajectory, params: SlimpodParams | SlipParams
                 ) -> None:
    t = traj.time - traj.time[0]
    series = ((traj.z, "z [m]"), (np.degrees(traj.pitch), "pitch [deg]"))
    for ax, (values, label) in zip(axes[:2], series, strict=True):
        ax.plot(t, values, color="k", linewidth=1.0)
        ax.set_ylabel(label, fontsize=8)
    ax = axes[2]
    legs = traj.hip_torque.shape[1]
    for leg in range(legs):
        ax.plot(t, traj.hip_torque[:, leg], linewidth=1.0,
                label=LEG_NAMES[leg] if legs == 3 else "hip")
    if isinstance(params, SlimpodParams):
        for bound in (params.torque_limit, -params.torque_limit):
            ax.axhline(bound, color="0.6", linestyle=":", linewidth=0.8)
    ax.set_ylabel("hip torque [N m]", fontsize=8)
    ax.legend(fontsize=6, loc="upper right")
    for ax in axes:
        _shade_phases(ax, t, traj.phase)
        ax.set_xlabel("t [s]", fontsize=8)
        ax.tick_params(labelsize=7)


def _shade_phases(ax: Axes, t: npt.NDArray[np.float64], phase: npt.NDArray[np.int8]) -> None:
    """Background bands for compression and decompression."""
    change = np.flatnonzero(np.diff(phase)) + 1
    starts = np.concatenate(([0], change))
    stops = np.concatenate((change, [len(t) - 1]))
    for a, b in zip(starts, stops, strict=True):
        code = Phase(int(phase[a]))
        if code != Phase.FLIGHT:
            ax.axvspan(t[a], t[b], color=PHASE_COLOURS[code], alpha=0.15, linewidth=0)
