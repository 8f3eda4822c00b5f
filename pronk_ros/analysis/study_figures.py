"""Figures of the studies, drawn from their sweep files only (NetCDF, `sweep.datasets`).

Heat maps of |lambda|_max use the experiments' colour scale centred on 1 (grey: no fixed
point); steady-error maps show the weighted error [%] of runs that did not fall; the Monte Carlo
figure shows the steady-error histograms and the fraction of draws that reach a fixed point,
non-adaptive against adaptive.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib.colors import TwoSlopeNorm  # noqa: E402

from pronk_ros.analysis.figures import _save  # noqa: E402
from pronk_ros.sweep.datasets import read_dataset  # noqa: E402
from pronk_ros.sweep.studies import MODE_NAMES  # noqa: E402

LABEL = {"non_adaptive": "non-adaptive", "adaptive": "adaptive"}
COLOUR = {"non_adaptive": "tab:blue", "adaptive": "tab:red"}


def _radius_mesh(fig: plt.Figure, ax: plt.Axes, x: np.ndarray, y: np.ndarray,
                 radius: np.ndarray) -> None:
    finite = radius[np.isfinite(radius)]
    top = max(1.5, float(finite.max()) if finite.size else 1.5)
    ax.set_facecolor("0.85")
    mesh = ax.pcolormesh(x, y, np.ma.masked_invalid(radius), cmap="RdYlGn_r",
                         norm=TwoSlopeNorm(vcenter=1.0, vmin=0.0, vmax=top), shading="nearest")
    fig.colorbar(mesh, ax=ax, label="|lambda|_max")


def region_figure(dataset: xr.Dataset, path: str | Path, title: str) -> Path:
    fig, axes = plt.subplots(2, 2, figsize=(11.0, 8.6), constrained_layout=True)
    speeds, heights = dataset.speed.values, dataset.height.values
    for column, mode in enumerate(MODE_NAMES):
        at = dataset.sel(mode=mode)
        ax = axes[0, column]
        _radius_mesh(fig, ax, speeds, heights, at.radius.values)
        ax.contour(speeds, heights, at.radius.values, levels=[1.0], colors="black",
                   linewidths=0.8)
        ax.set_title(f"{LABEL[mode]}: |lambda|_max (black: 1)")
        ax = axes[1, column]
        ax.set_facecolor("0.85")
        error = 100.0 * at.weighted_error.values
        mesh = ax.pcolormesh(speeds, heights, np.ma.masked_invalid(error), cmap="viridis",
                             shading="nearest")
        fig.colorbar(mesh, ax=ax, label="steady weighted error [%] (grey: fell)")
        ax.set_title(f"{LABEL[mode]}: steady error after {dataset.attrs['strides_per_run']} "
                     f"strides")
    for ax in axes.ravel():
        ax.set_xlabel(f"target speed [{dataset.speed.attrs['units']}]")
        ax.set_ylabel(f"target height [{dataset.height.attrs['units']}]")
    fig.suptitle(title)
    return _save(fig, path)


def monte_carlo_figure(dataset: xr.Dataset, path: str | Path, title: str) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.6), constrained_layout=True,
                             gridspec_kw={"width_ratios": [2.2, 1.0]})
    ax = axes[0]
    reached = {mode: 100.0 * dataset.weighted_error.sel(mode=mode).where(
        dataset.fixed_point.sel(mode=mode)).values for mode in MODE_NAMES}
    finite = np.concatenate([v[np.isfinite(v)] for v in reached.values()])
    bins = np.linspace(0.0, float(finite.max()) if finite.size else 1.0, 31)
    for mode, values in reached.items():
        ax.hist(values[np.isfinite(values)], bins=bins, histtype="step", linewidth=1.5,
                color=COLOUR[mode], label=LABEL[mode])
    ax.set_xlabel("steady weighted error of the runs that reached a fixed point [%]")
    ax.set_ylabel("draws")
    ax.legend(fontsize="small")
    ax.set_title(f"{dataset.sample.size} draws, each of k, b, m within "
                 f"+-{100 * dataset.attrs['spread']:.0f} %")
    ax = axes[1]
    fractions = [(100.0 * float(dataset.fixed_point.sel(mode=m).mean()),
                  100.0 * float(dataset.fell.sel(mode=m).mean())) for m in MODE_NAMES]
    positions = np.arange(len(MODE_NAMES))
    ax.bar(positions - 0.2, [f[0] for f in fractions], 0.4, color="tab:green",
           label="fixed point reached")
    ax.bar(positions + 0.2, [f[1] for f in fractions], 0.4, color="tab:grey", label="fell")
    ax.set_xticks(positions, [LABEL[m] for m in MODE_NAMES])
    ax.set_ylabel("draws [%]")
    ax.set_ylim(0.0, 100.0)
    ax.legend(fontsize="small")
    fig.suptitle(title)
    return _save(fig, path)


def gain_stiffness_map_figure(dataset: xr.Dataset, path: str | Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(8.0, 5.0), constrained_layout=True)
    _radius_mesh(fig, ax, dataset.gain.values, dataset.stiffness.values,
                 dataset.radius.values)
    ax.plot(dataset.critical_gain.values, dataset.stiffness.values, "k--",
            label="|lambda|_max = 1 (bisection)")
    ax.set_xlabel("adaptive gain gamma")
    ax.set_ylabel(f"template stiffness k (plant = map) [{dataset.stiffness.attrs['units']}]")
    ax.legend(fontsize="small", loc="upper right")
    fig.suptitle(title)
    return _save(fig, path)


def limit_figure(dataset: xr.Dataset, path: str | Path, title: str) -> Path:
    limit = dataset.attrs["study"]
    values = dataset[limit].values
    fig, axes = plt.subplots(1, 3, figsize=(14.0, 4.4), constrained_layout=True)
    for mode in MODE_NAMES:
        at = dataset.sel(mode=mode)
        for target in dataset.target.values:
            error = 100.0 * at.weighted_error.sel(target=target).values
            axes[0].plot(values, error, color=COLOUR[mode], marker="o" if target == 0 else ".",
                         linewidth=2.0 if target == 0 else 0.6,
                         label=LABEL[mode] if target == 0 else None)
        axes[1].plot(values, at.radius.isel(target=0).values, color=COLOUR[mode], marker="o",
                     label=LABEL[mode])
        for name, style in (("torque_saturation", "-"), ("friction_bound", ":")):
            axes[2].plot(values, 100.0 * at[name].isel(target=0).values, color=COLOUR[mode],
                         linestyle=style, marker="o",
                         label=f"{LABEL[mode]}: {name.replace('_', ' ')}")
    axes[0].set_ylabel("steady weighted error [%] (thick: X*, thin: Table 2 corners)")
    axes[1].axhline(1.0, color="grey", linestyle="--")
    axes[1].set_ylabel("|lambda|_max at X*")
    axes[2].set_ylabel("stance fraction at the bound, X* [%]")
    unit = dataset[limit].attrs["units"]
    for ax in axes:
        ax.set_xlabel(f"{dataset[limit].attrs['long_name']}"
                      + (f" [{unit}]" if unit != "1" else ""))
        ax.legend(fontsize="small")
    fig.suptitle(f"{title} ({dataset.attrs['contact']} contact)")
    return _save(fig, path)


FIGURES = {"region_map": region_figure, "monte_carlo": monte_carlo_figure,
           "gain_stiffness_map": gain_stiffness_map_figure, "torque_limit": limit_figure,
           "friction": limit_figure}


def study_figure(source: str | Path, path: str | Path, *, title: str = "") -> Path:
    """Draw the figure of the sweep file ``source`` (its ``study`` attribute) to ``path``."""
    dataset = read_dataset(source)
    study = dataset.attrs["study"]
    return FIGURES[study](dataset, path, title or dataset.attrs["title"])
