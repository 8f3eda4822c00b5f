"""The studies of `core.studies` run on a sweep engine and written as NetCDF sweep files.

Each study's file holds its grid as labelled arrays (dimensions, coordinates with units) and the
base scenario and settings as attributes (`datasets`); `study_summary` states its headline
numbers from the file alone, and the figures are drawn from the file too (never recomputed).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np
import xarray as xr

from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.experiments import ExperimentSettings
from pronk_ros.core.scenario import Scenario
from pronk_ros.core.studies import (
    LIMIT_FIELDS,
    MISCALIBRATED,
    MODES,
    REGION_FIELDS,
    RUN_FIELDS,
    StudySettings,
    gain_stiffness,
    limit_targets,
    limit_task,
    limit_tasks,
    miscalibration_draws,
    miscalibration_task,
    miscalibration_tasks,
    region_task,
    region_tasks,
)
from pronk_ros.sweep.datasets import describe, settings_json, write_dataset
from pronk_ros.sweep.engine import SweepEngine

#: Study name -> one-line description (ours, beyond the paper).
STUDIES: dict[str, str] = {
    "region_map": "Ours: |lambda|_max and steady error over a fine Table 2 grid, "
                  "non-adaptive and adaptive",
    "monte_carlo": "Ours: Monte Carlo joint miscalibration of the map's k, b, m: fixed points "
                   "reached and steady error, adaptive vs non-adaptive",
    "gain_stiffness_map": "Ours: |lambda|_max over adaptive gain x true stiffness, fine grid",
    "torque_limit": "Ours: sensitivity to the Slimpod's hip-torque limit, adaptive vs "
                    "non-adaptive",
    "friction": "Ours: sensitivity to the toes' friction coefficient (honest contact), adaptive "
                "vs non-adaptive",
}
#: Studies of a Slimpod property, not run on other plants.
SLIMPOD_STUDIES: tuple[str, ...] = ("torque_limit", "friction")
MODE_NAMES: tuple[str, ...] = tuple("adaptive" if mode else "non_adaptive" for mode in MODES)
#: Variable -> (units, long name); CF "1" for dimensionless.
VARIABLES: dict[str, tuple[str, str]] = {
    "radius": ("1", "|lambda|_max of the linearised closed loop at its fixed point"),
    "attracting": ("1", "plain iteration converges to the fixed point"),
    "error_height": ("1", "steady apex height error (z_ss - z*)/z*"),
    "error_speed": ("1", "steady apex speed error (ydot_ss - ydot*)/ydot*"),
    "weighted_error": ("1", "hypot(error_height, error_speed)"),
    "spread": ("1", "peak-to-peak variation over the steady-state window"),
    "fixed_point": ("1", "the run reached a fixed point"),
    "fell": ("1", "the run fell"),
    "final_stiffness": ("N/m", "k_hat at the end of the run"),
    "strides": ("1", "strides completed"),
    "critical_gain": ("1", "gain above which |lambda|_max first reaches 1"),
    "torque_saturation": ("1", "fraction of stance with a hip torque at its limit (last "
                               "window)"),
    "friction_bound": ("1", "fraction of stance with a hip torque at a friction-cone bound "
                            "(last window)"),
}
LIMIT_COORDINATES: dict[str, tuple[str, str]] = {
    "torque_limit": ("N m", "hip-torque limit per planar leg"),
    "friction": ("1", "Coulomb friction coefficient mu of every toe"),
}
BOOLEANS = ("attracting", "fixed_point", "fell")


def _variable(name: str, dims: tuple[str, ...], values: np.ndarray) -> xr.Variable:
    units, long_name = VARIABLES[name]
    data = values.astype(bool) if name in BOOLEANS else values
    attrs = {"long_name": long_name} if name in BOOLEANS else {"units": units,
                                                                 "long_name": long_name}
    return xr.Variable(dims, data, attrs)


def _coordinate(dim: str, values: object, units: str, long_name: str) -> xr.Variable:
    return xr.Variable((dim,), np.asarray(values), {"units": units, "long_name": long_name})


def region_dataset(engine: SweepEngine, base: Scenario, settings: ExperimentSettings,
                   study: StudySettings, checkpoint: Path | None = None) -> xr.Dataset:
    """The fine Table 2 map (dims mode x height x speed)."""
    heights, speeds = study.region_targets()
    rows = np.array(engine.map(region_task, region_tasks(base, settings, study),
                               description=f"{base.plant} region_map", checkpoint=checkpoint))
    per_mode = rows.reshape(len(heights), len(speeds), len(MODES), len(REGION_FIELDS))
    dims = ("mode", "height", "speed")
    return xr.Dataset(
        {name: _variable(name, dims, np.moveaxis(per_mode[..., k], -1, 0))
         for k, name in enumerate(REGION_FIELDS)},
        coords={"mode": _coordinate("mode", list(MODE_NAMES), "1", "adaptation"),
                "height": _coordinate("height", heights, "m", "target apex height z*"),
                "speed": _coordinate("speed", speeds, "m/s", "target apex speed ydot*")},
        attrs={"gain": settings.gain, "strides_per_run": settings.sweep_strides})


def monte_carlo_dataset(engine: SweepEngine, base: Scenario, settings: ExperimentSettings,
                        study: StudySettings, checkpoint: Path | None = None) -> xr.Dataset:
    """The Monte Carlo miscalibration runs (dims sample x mode; the draws per sample)."""
    draws = miscalibration_draws(study)
    rows = np.array(engine.map(miscalibration_task, miscalibration_tasks(base, settings, study),
                               description=f"{base.plant} monte_carlo", checkpoint=checkpoint))
    per_mode = rows.reshape(study.samples, len(MODES), len(RUN_FIELDS))
    variables = {name: _variable(name, ("sample", "mode"), per_mode[..., k])
                 for k, name in enumerate(RUN_FIELDS)}
    for column, parameter in enumerate(MISCALIBRATED):
        variables[f"map_{parameter}_error"] = xr.Variable(
            ("sample",), draws[:, column],
            {"units": "1", "long_name": f"relative error of the map's {parameter}"})
    return xr.Dataset(
        variables,
        coords={"sample": _coordinate("sample", np.arange(study.samples), "1", "draw"),
                "mode": _coordinate("mode", list(MODE_NAMES), "1", "adaptation")},
        attrs={"gain": settings.gain, "strides_per_run": settings.sweep_strides,
               "seed": study.seed, "spread": study.spread,
               "distribution": "independent uniform on [-spread, spread] per parameter"})


def gain_stiffness_dataset(engine: SweepEngine, base: Scenario, settings: ExperimentSettings,
                           study: StudySettings, checkpoint: Path | None = None) -> xr.Dataset:
    """|lambda|_max over (true stiffness, gain) and the critical gain per stiffness."""
    grid = gain_stiffness(base, settings, study,
                          mapper=engine.mapper(f"{base.plant} gain_stiffness_map", checkpoint))
    return xr.Dataset(
        {"radius": _variable("radius", ("stiffness", "gain"), grid.radius),
         "critical_gain": _variable("critical_gain", ("stiffness",), grid.critical_gain)},
        coords={"stiffness": _coordinate("stiffness", grid.stiffnesses, "N/m",
                                         "true template stiffness (map matched)"),
                "gain": _coordinate("gain", grid.gains, "1", "adaptive gain gamma")},
        attrs={"fixed_point_gain": settings.gain})


def limit_dataset(limit: str, engine: SweepEngine, base: Scenario,
                  settings: ExperimentSettings, study: StudySettings,
                  checkpoint: Path | None = None) -> xr.Dataset:
    """A plant-limit sweep (dims limit value x target x mode)."""
    values = study.limit_values(limit)
    targets = limit_targets(study, base)
    tasks = limit_tasks(base, limit, settings, study)
    rows = np.array(engine.map(limit_task, tasks, description=f"{base.plant} {limit}",
                               checkpoint=checkpoint))
    per_mode = rows.reshape(len(values), len(targets), len(MODES), len(LIMIT_FIELDS))
    dims = (limit, "target", "mode")
    units, long_name = LIMIT_COORDINATES[limit]
    return xr.Dataset(
        {name: _variable(name, dims, per_mode[..., k]) for k, name in enumerate(LIMIT_FIELDS)},
        coords={limit: _coordinate(limit, values, units, long_name),
                "target": _coordinate("target", np.arange(len(targets)), "1",
                                      "target index (0: the scenario's X*, then the Table 2 "
                                      "corners)"),
                "target_height": _coordinate("target", [z for z, _ in targets], "m",
                                             "target apex height z*"),
                "target_speed": _coordinate("target", [v for _, v in targets], "m/s",
                                            "target apex speed ydot*"),
                "mode": _coordinate("mode", list(MODE_NAMES), "1", "adaptation")},
        attrs={"gain": settings.gain, "strides_per_run": settings.sweep_strides,
               "contact": tasks[0][0].contact})


Builder = Callable[[SweepEngine, Scenario, ExperimentSettings, StudySettings, Path | None],
                   xr.Dataset]
BUILDERS: dict[str, Builder] = {"region_map": region_dataset,
                                "monte_carlo": monte_carlo_dataset,
                                "gain_stiffness_map": gain_stiffness_dataset,
                                "torque_limit": partial(limit_dataset, "torque_limit"),
                                "friction": partial(limit_dataset, "friction")}


def run_study(name: str, engine: SweepEngine, base: Scenario, path: str | Path, *,
              settings: ExperimentSettings, study: StudySettings,
              checkpoint: Path | None = None, command: str = "") -> Path:
    """Compute a study on the engine and write its sweep file to ``path``.

    Parameters
    ----------
    name : str
        A `STUDIES` name.
    engine : SweepEngine
        Where the tasks run.
    base : Scenario
        The plant, map and adapter every task starts from.
    path : str or Path
        The NetCDF file to write (replaced only once the new one is complete).
    settings, study : ExperimentSettings, StudySettings
        Run lengths, window, gain and input set; the study's sizes.
    checkpoint : Path, optional
        Where finished chunks are kept until the study completes (resume after Ctrl-C).
    command : str
        The command line, stored in the file.

    Returns
    -------
    Path
        ``path``.
    """
    if name not in BUILDERS:
        raise InvalidParameterError(f"unknown study {name!r}; known: {list(STUDIES)}")
    dataset = BUILDERS[name](engine, base, settings, study, checkpoint)
    dataset = describe(dataset, study=name, title=STUDIES[name], scenario=base,
                       settings=settings_json(settings, study), command=command)
    return write_dataset(dataset, path)


def study_summary(dataset: xr.Dataset) -> str:
    """The headline numbers of a sweep file, from the file alone."""
    study = dataset.attrs["study"]
    if study == "region_map":
        parts = []
        for mode in MODE_NAMES:
            at = dataset.sel(mode=mode)
            stable = int((at.radius < 1.0).sum())
            parts.append(f"{mode.replace('_', '-')}: |lambda|_max < 1 at {stable} of "
                         f"{at.radius.size} targets, fixed point reached at "
                         f"{int(at.fixed_point.sum())}, median steady error "
                         f"{100 * float(np.nanmedian(at.weighted_error)):.2f} %")
        return "; ".join(parts)
    if study == "monte_carlo":
        parts = []
        for mode in MODE_NAMES:
            at = dataset.sel(mode=mode)
            reached = at.weighted_error.where(at.fixed_point)
            parts.append(f"{mode.replace('_', '-')}: fixed point in "
                         f"{100 * float(at.fixed_point.mean()):.0f} % of "
                         f"{at.sample.size} draws, fell in {100 * float(at.fell.mean()):.0f} %, "
                         f"steady error median {100 * float(reached.median()):.2f} % / "
                         f"95th percentile {100 * float(reached.quantile(0.95)):.2f} %")
        return "; ".join(parts)
    if study in SLIMPOD_STUDIES:
        at = dataset.isel(target=0)
        unit = dataset[study].attrs["units"].replace("1", "").strip()
        parts = [f"{float(value):g}{' ' + unit if unit else ''}: "
                 + " -> ".join(_error(at.sel({study: value, "mode": mode})) for mode in MODE_NAMES)
                 for value in dataset[study].values]
        return (f"steady error at X* non-adaptive -> adaptive by {study.replace('_', ' ')}: "
                + "; ".join(parts))
    stable = dataset.radius < 1.0
    return (f"|lambda|_max < 1 at {int(stable.sum())} of {dataset.radius.size} (k, gamma) "
            f"pairs; critical gain {float(dataset.critical_gain.min()):.2f}-"
            f"{float(dataset.critical_gain.max()):.2f}")


def _error(run: xr.Dataset) -> str:
    return "fell" if bool(run.fell) else f"{100 * float(run.weighted_error):.1f} %"
