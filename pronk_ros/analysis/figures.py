"""Figures of the experiments in the seed's style, written as PNG with matplotlib's Agg backend.

Stride responses show the dimensionless apex height z / l0 and speed y_dot / sqrt(g l0)
against stride number, non-adaptive against adaptive, with the target as a dashed line, and
the map stiffness r_s = k_hat l0 / (m g) below. Sweeps mark the runs that reached a fixed point
in red (the seed's convention); grids of |lambda|_max use a colour scale centred on 1.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import TwoSlopeNorm  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from pronk_ros.analysis.series import StrideSeries  # noqa: E402
from pronk_ros.core.controllable_region import (  # noqa: E402
    TABLE2_HEIGHTS,
    TABLE2_SPEEDS,
    ControllableRegion,
)
from pronk_ros.core.experiments import (  # noqa: E402
    DeviationSweep,
    DriftTracking,
    FixedPointGrid,
    GainStiffnessGrid,
)

#: Line styles: non-adaptive blue dashed, adaptive red solid.
STYLE: dict[bool, dict[str, Any]] = {
    False: {"color": "tab:blue", "linestyle": "--", "marker": ".", "markersize": 3},
    True: {"color": "tab:red", "linestyle": "-", "marker": ".", "markersize": 3},
}
PARAMETER_SYMBOL = {"stiffness": "k", "mass": "m", "damping": "b"}
DPI = 110


def _save(fig: Any, path: str | Path) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    # Laid out once at the saved resolution, then drawn once: savefig with a layout engine
    # draws the figure twice (once only to lay it out) and runs the layout at each draw.
    fig.set_dpi(DPI)
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
        with matplotlib.rc_context({"figure.autolayout": False,
                                    "figure.constrained_layout.use": False}):
            fig.set_layout_engine(None)  # none at all (savefig draws twice for "none")
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def stride_response_figure(series: Sequence[StrideSeries], path: str | Path, *,
                           title: str = "", marks: Sequence[tuple[int, str]] = ()) -> Path:
    """z / l0, y_dot / sqrt(g l0) and r_s against stride for each series (seed Figs. "0"...).

    Parameters
    ----------
    series : sequence of StrideSeries
        Typically the non-adaptive and the adaptive run of one scenario.
    path : str or Path
        PNG to write.
    title : str
        Figure title.
    marks : sequence of (stride, text)
        Vertical lines with a label (e.g. a payload step).

    Returns
    -------
    Path
        The written file. A run that fell ends in a black cross labelled with the failure.

    References
    ----------
    Er & Ankarali, Figs. "0", "s-2", "d-1", "s2d-2", "bc", "bc+" (dimensionless states against
    stride).
    """
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 7.6), sharex=True, constrained_layout=True)
    target = series[0].dimensionless_target()
    for s in series:
        z, v = s.dimensionless_apexes()
        r_hat, r_true = s.relative_stiffness()
        style = STYLE[s.adaptive]
        axes[0].plot(s.stride, z, label=s.label, **style)
        axes[1].plot(s.stride, v, label=s.label, **style)
        axes[2].plot(s.stride, r_hat, label=f"r_s of the map ({s.label})", **style)
        if s.fell:
            for ax, values in ((axes[0], z), (axes[1], v)):
                ax.plot(s.stride[-1], values[-1], marker="x", color="black", markersize=9,
                        linestyle="none")
            axes[0].annotate(f"{s.label}: {s.failure[-1]}", (s.stride[-1], z[-1]),
                             textcoords="offset points", xytext=(4, 4), fontsize="small")
    r_true = series[0].relative_stiffness()[1]
    axes[2].plot(series[0].stride, r_true, color="black", linestyle=":",
                 label="r_s of the plant (sum of legs)")
    axes[0].axhline(target.height, color="black", linestyle="--", linewidth=0.9,
                    label="target")
    axes[1].axhline(target.speed, color="black", linestyle="--", linewidth=0.9,
                    label="target")
    for stride, text in marks:
        for ax in axes:
            ax.axvline(stride, color="grey", linewidth=0.8)
        axes[0].annotate(text, (stride, axes[0].get_ylim()[1]), textcoords="offset points",
                         xytext=(3, -12), fontsize="small", color="grey")
    axes[0].set_ylabel("z / l0")
    axes[1].set_ylabel("y_dot / sqrt(g l0)")
    axes[2].set_ylabel("r_s = k l0 / (m g)")
    axes[2].set_xlabel("stride n")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small", loc="best")
    fig.suptitle(title)
    return _save(fig, path)


def deviation_figure(sweeps: Sequence[DeviationSweep], path: str | Path, *, title: str = "",
                     reference: Sequence[DeviationSweep] = ()) -> Path:
    """Steady-state e_z and e_ydot [%] against the map's % deviation (seed Figs. "dev", "Addev").

    Parameters
    ----------
    sweeps : sequence of DeviationSweep
        One per column (k, m, b); red filled markers reached a fixed point, open ones did not,
        black crosses fell (plotted at 0).
    path : str or Path
        PNG to write.
    title : str
        Figure title.
    reference : sequence of DeviationSweep
        Sweeps to draw faintly for comparison (the non-adaptive ones behind "Addev").

    Returns
    -------
    Path
        The written file.

    References
    ----------
    Er & Ankarali, Figs. "dev" and "Addev".
    """
    fig, axes = plt.subplots(2, len(sweeps), figsize=(4.2 * len(sweeps), 6.4),
                             squeeze=False, sharex="col", constrained_layout=True)
    behind = {s.parameter: s for s in reference}
    for column, sweep in enumerate(sweeps):
        x = 100.0 * sweep.deviations
        for row, (values, name) in enumerate(((sweep.error_height, "e_z"),
                                              (sweep.error_speed, "e_y_dot"))):
            ax = axes[row, column]
            if sweep.parameter in behind:
                other = behind[sweep.parameter]
                other_values = other.error_height if row == 0 else other.error_speed
                ax.plot(100.0 * other.deviations, 100.0 * other_values, color="grey",
                        alpha=0.5, linewidth=1.0, label="without adaptation")
            ax.plot(x, 100.0 * values, color="black", linewidth=0.8)
            fixed = sweep.fixed_point
            ax.plot(x[fixed], 100.0 * values[fixed], "o", color="red",
                    label="reaches a fixed point")
            ax.plot(x[~fixed & ~sweep.fell], 100.0 * values[~fixed & ~sweep.fell], "o",
                    markerfacecolor="none", color="black", label="no fixed point")
            if sweep.fell.any():
                ax.plot(x[sweep.fell], np.zeros(int(sweep.fell.sum())), "x", color="black",
                        label="fell")
            ax.axhline(0.0, color="grey", linewidth=0.6)
            ax.grid(alpha=0.3)
            ax.set_ylabel(f"steady-state {name} [%]")
            if row == 1:
                ax.set_xlabel(f"deviation of {PARAMETER_SYMBOL[sweep.parameter]} in the map "
                              f"[%]")
        axes[0, column].set_title(f"{sweep.parameter} ({PARAMETER_SYMBOL[sweep.parameter]})")
    axes[0, 0].legend(fontsize="small")
    fig.suptitle(title)
    return _save(fig, path)


def _table2_box(ax: Any) -> None:
    ax.add_patch(Rectangle((TABLE2_SPEEDS[0], TABLE2_HEIGHTS[0]),
                           TABLE2_SPEEDS[1] - TABLE2_SPEEDS[0],
                           TABLE2_HEIGHTS[1] - TABLE2_HEIGHTS[0], fill=False,
                           linestyle="--", edgecolor="grey"))


def fixed_point_figure(grid: FixedPointGrid, path: str | Path, *, title: str = "") -> Path:
    """The adaptive loop's fixed points over the Table 2 targets (seed Fig. "fixed_pts").

    Left: each target (grey cross) joined to its fixed point (dot coloured by the body pitch
    alpha* at apex [deg]; open squares: none found). Right: how far the fixed point lies from
    its target, |X_fp / X* - 1| [%] (one adapted parameter cannot zero both errors).

    References
    ----------
    Er & Ankarali, Table 2 and Fig. "fixed_pts" (z, y_dot and alpha of the fixed points).
    """
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.6), constrained_layout=True)
    speeds, heights = np.meshgrid(grid.speeds, grid.heights)
    found = np.isfinite(grid.height)
    ax = axes[0]
    for z_t, v_t, z_f, v_f in zip(heights[found], speeds[found], grid.height[found],
                                  grid.speed[found], strict=True):
        ax.plot([v_t, v_f], [z_t, z_f], color="grey", linewidth=0.7)
    ax.plot(speeds.ravel(), heights.ravel(), "x", color="grey", label="target X*")
    points = ax.scatter(grid.speed[found], grid.height[found],
                        c=np.degrees(grid.pitch[found]), cmap="coolwarm", zorder=3,
                        label="fixed point")
    if (~found).any():
        ax.plot(speeds[~found], heights[~found], "s", markerfacecolor="none", color="black",
                label="no fixed point")
    fig.colorbar(points, ax=ax, label="body pitch alpha* at apex [deg]")
    _table2_box(ax)
    ax.set_xlabel("apex speed [m/s]")
    ax.set_ylabel("apex height [m]")
    ax.legend(fontsize="small")
    ax.set_title("targets and fixed points")
    ax = axes[1]
    offset = 100.0 * np.hypot(grid.height / heights - 1.0, grid.speed / speeds - 1.0)
    ax.set_facecolor("0.85")
    mesh = ax.pcolormesh(grid.speeds, grid.heights, np.ma.masked_invalid(offset),
                         cmap="viridis", shading="nearest")
    fig.colorbar(mesh, ax=ax, label="|X_fp / X* - 1| [%]")
    ax.set_xlabel("target speed [m/s]")
    ax.set_ylabel("target height [m]")
    ax.set_title("distance of the fixed point from its target")
    fig.suptitle(title)
    return _save(fig, path)


def _radius_panel(fig: Any, ax: Any, x: Any, y: Any, radius: Any, label: str) -> None:
    shown = np.ma.masked_invalid(radius)
    finite = radius[np.isfinite(radius)]
    top = max(1.5, float(finite.max()) if finite.size else 1.5)
    ax.set_facecolor("0.85")
    mesh = ax.pcolormesh(x, y, shown, cmap="RdYlGn_r",
                         norm=TwoSlopeNorm(vcenter=1.0, vmin=0.0, vmax=top), shading="nearest")
    fig.colorbar(mesh, ax=ax, label=label)
    for (i, j), value in np.ndenumerate(radius):
        text = "-" if not np.isfinite(value) else f"{value:.2f}"
        ax.text(x[j], y[i], text, ha="center", va="center", fontsize=7)


def eigenvalue_figure(grid: FixedPointGrid, path: str | Path, *, title: str = "") -> Path:
    """|lambda|_max of the adaptive and the non-adaptive loop over the Table 2 targets.

    Grey cells ("-"): no fixed point found. Green < 1 (stable), red > 1.

    References
    ----------
    Er & Ankarali, Fig. "eigval".
    """
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.6), constrained_layout=True)
    for ax, radius, name in ((axes[0], grid.radius, f"adaptive (gamma = {grid.gain:g})"),
                             (axes[1], grid.radius_non_adaptive, "non-adaptive")):
        _radius_panel(fig, ax, grid.speeds, grid.heights, radius, "|lambda|_max")
        ax.set_xlabel("target speed [m/s]")
        ax.set_ylabel("target height [m]")
        ax.set_title(name)
    fig.suptitle(title)
    return _save(fig, path)


def gain_stiffness_figure(grid: GainStiffnessGrid, path: str | Path, *,
                          title: str = "") -> Path:
    """|lambda|_max over (adaptive gain, true stiffness) with the critical gain per stiffness.

    References
    ----------
    Er & Ankarali, Fig. "eigval_stiffness".
    """
    fig, ax = plt.subplots(figsize=(8.0, 5.0), constrained_layout=True)
    columns = np.arange(len(grid.gains))
    _radius_panel(fig, ax, columns, grid.stiffnesses, grid.radius, "|lambda|_max")
    crossing = np.interp(grid.critical_gain, grid.gains, columns)
    ax.plot(crossing, grid.stiffnesses, "k--", label="|lambda|_max = 1 (bisection)")
    ax.set_xticks(columns, [f"{g:g}" for g in grid.gains])
    ax.set_xlabel("adaptive gain gamma")
    ax.set_ylabel("template stiffness k (plant = map) [N/m]")
    ax.legend(fontsize="small", loc="upper left")
    fig.suptitle(title)
    return _save(fig, path)


def drift_figure(drift: DriftTracking, series: Sequence[StrideSeries], path: str | Path, *,
                 title: str = "") -> Path:
    """k_hat against the drifting plant, the tracking lag, and the tracking error (ours).

    References
    ----------
    Ours; the equilibrium k_hat is the adaptive loop's fixed point for each stride's plant.
    """
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 7.6), sharex=True, constrained_layout=True)
    adaptive = [s for s in series if s.adaptive][0]
    strides = np.arange(len(drift.true_stiffness))
    ax = axes[0]
    ax.plot(strides, drift.true_stiffness, "k:", label="plant template stiffness")
    ax.plot(strides, drift.equilibrium_stiffness, color="tab:green",
            label="equilibrium k_hat for that plant")
    ax.plot(adaptive.stride, adaptive.k_hat, color="tab:red", label="k_hat (adaptive)")
    ax.set_ylabel("stiffness [N/m]")
    ax = axes[1]
    ax.plot(strides, drift.lag, color="tab:red")
    ax.axhline(drift.mean_lag, color="grey", linestyle="--",
               label=f"mean {drift.mean_lag:.2f} strides")
    ax.set_ylabel("lag of k_hat [strides]")
    ax = axes[2]
    for s in series:
        z, v = s.height / s.target.height - 1.0, s.speed / s.target.speed - 1.0
        ax.plot(s.stride, 100.0 * np.hypot(z, v), label=s.label, **STYLE[s.adaptive])
    ax.set_ylabel("tracking error |X/X* - 1| [%]")
    ax.set_xlabel("stride n")
    for ax in axes:
        ax.axvspan(*drift.ramp, color="grey", alpha=0.08)
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle(title)
    return _save(fig, path)


def controllable_region_figure(region: ControllableRegion, path: str | Path, *,
                               rest_length: float, title: str = "") -> Path:
    """Write a PNG: touchdown angle and r_td / l0 over the controllable targets.

    Parameters
    ----------
    region : ControllableRegion
        The computed region.
    path : str or Path
        PNG to write.
    rest_length : float
        l0 [m], the unit of the r_td panel.
    title : str
        Prefix of the figure title.

    Returns
    -------
    Path
        The written file. Uncontrollable targets are grey; the seed's Table 2 region is the
        dashed box, X* the red star.

    References
    ----------
    Er & Ankarali, Table 2 and Fig. "fixed_pts"; physics.md section E.
    """
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.6), sharey=True, constrained_layout=True)
    panels = ((np.degrees(region.angle), "touchdown angle theta_td [deg]", "viridis"),
              (region.r_td / rest_length, "touchdown leg length r_td / l0", "magma"))
    for ax, (values, label, cmap) in zip(axes, panels, strict=True):
        shown = np.where(region.feasible, values, np.nan)
        ax.pcolormesh(region.speeds, region.heights, np.where(region.feasible, np.nan, 0.0),
                      cmap="Greys", vmin=-1.0, vmax=2.0, shading="nearest")
        mesh = ax.pcolormesh(region.speeds, region.heights, shown, cmap=cmap,
                             shading="nearest")
        fig.colorbar(mesh, ax=ax, label=label)
        box = Rectangle((TABLE2_SPEEDS[0], TABLE2_HEIGHTS[0]),
                        TABLE2_SPEEDS[1] - TABLE2_SPEEDS[0],
                        TABLE2_HEIGHTS[1] - TABLE2_HEIGHTS[0], fill=False, linestyle="--",
                        linewidth=1.5, edgecolor="white")
        ax.add_patch(box)
        ax.plot([1.6], [0.195], marker="*", color="red", markersize=11, linestyle="none",
                label="X* = (0.195 m, 1.6 m/s)")
        ax.set_xlabel("target apex speed [m/s]")
    axes[0].set_ylabel("target apex height [m]")
    axes[0].legend(loc="upper left", fontsize="small")
    controllable, total = region.count_within(TABLE2_HEIGHTS, TABLE2_SPEEDS)
    fig.suptitle(f"{title}  controllable {region.feasible.sum()}/{region.feasible.size} "
                 f"targets (grey: not); Table 2 box (dashed): {controllable}/{total}".strip())
    return _save(fig, path)
