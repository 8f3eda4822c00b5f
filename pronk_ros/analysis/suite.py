"""The experiment suite: compute the named experiments per plant, write figures, JSON, report.

Output layout under ``out``: ``<plant>/<experiment>.png`` and ``<plant>/<experiment>.json``
for the seed's experiments and ours, ``<plant>/<study>.nc`` (a NetCDF sweep file, `sweep.datasets`)
and its PNG for the studies, and ``report.md`` on top. Independent runs of a sweep are spread
over an optional sweep engine (`sweep.engine`); results come back in task order, so the output
does not depend on the engine or the number of workers. Finished chunks of every sweep are kept
under ``<out>/.sweeps/`` until it completes: an interrupted suite resumes where it stopped.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from pronk_ros.analysis import figures
from pronk_ros.analysis.report import write_report
from pronk_ros.analysis.results import EXPERIMENTS, PlantResults, SuiteResults, experiment_names
from pronk_ros.analysis.series import COLUMNS, StrideSeries
from pronk_ros.analysis.study_figures import study_figure
from pronk_ros.core.closed_loop import ClosedLoopRun
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.experiments import (
    OUR_SCENARIOS,
    PAPER_SCENARIOS,
    ExperimentSettings,
    Mapper,
    ScenarioComparison,
    constraint_lifts,
    deviation_sweeps,
    drift_tracking,
    fixed_point_grid,
    gain_stiffness_grid,
    scenario_comparisons,
    step_response,
)
from pronk_ros.core.scenario import PLANTS, load_scenario
from pronk_ros.core.studies import StudySettings
from pronk_ros.sweep.engine import SweepEngine
from pronk_ros.sweep.studies import SLIMPOD_STUDIES, STUDIES, run_study

SCENARIO_EXPERIMENTS: tuple[str, ...] = (*PAPER_SCENARIOS, *OUR_SCENARIOS)
#: Where the suite keeps finished chunks of interrupted sweeps, under its output directory.
CHECKPOINTS = ".sweeps"


def engine_mapper(engine: SweepEngine | None, description: str,
                  checkpoint: Path | None = None) -> Mapper:
    """An order-preserving map on the engine (or in process, without progress or checkpoint)."""
    if engine is None:
        return lambda function, items: list(map(function, items))
    return engine.mapper(description, checkpoint)


def run_suite(names: Iterable[str], out: str | Path, *, plants: Sequence[str] = PLANTS,
              settings: ExperimentSettings | None = None, quick: bool = False,
              study: StudySettings | None = None, engine: SweepEngine | None = None,
              report: bool = True, command: str = "") -> SuiteResults:
    """Compute the named experiments on each plant, write PNG + JSON each, and the report.

    Parameters
    ----------
    names : iterable of str
        Experiment names (`EXPERIMENTS`).
    out : str or Path
        Output directory (created).
    plants : sequence of {"slimpod", "slip"}
        Plants to run every experiment on.
    settings : ExperimentSettings, optional
        Sizes (default: the full ones, or `ExperimentSettings.quick()` with ``quick``).
    quick : bool
        Reduced grids and strides.
    study : StudySettings, optional
        Sizes of the studies (default: the full ones, or `StudySettings.quick()` with
        ``quick``).
    engine : SweepEngine, optional
        Where the independent runs of each sweep go, with its progress bars (None: in
        process).
    report : bool
        Also write ``report.md``.
    command : str
        The command line, quoted in the report.

    Returns
    -------
    SuiteResults
        The results, the files written and the wall time.
    """
    settings = settings or (ExperimentSettings.quick() if quick else ExperimentSettings())
    study = study or (StudySettings.quick() if quick else StudySettings())
    selected = experiment_names(names)
    unknown = sorted(set(plants) - set(PLANTS))
    if unknown or not plants:
        raise InvalidParameterError(f"plants must be some of {PLANTS}, got {list(plants)}")
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    for plant in plants:
        (root / plant).mkdir(exist_ok=True)
    results = {plant: _plant_results(plant, selected, settings, study, engine, root, command)
               for plant in plants}
    jobs = [(plant, name, _figure_job(results[plant], name, root / plant / f"{name}.png"))
            for plant in plants for name in selected
            if name not in STUDIES or name in results[plant].studies]
    # Figures are files of this machine: drawn on the engine only when its workers are local.
    drawer = engine if engine is not None and engine.local else None
    paths = engine_mapper(drawer, "figures")(_draw, [job for _, _, job in jobs])
    for plant in plants:
        drawn = {name: path for (owner, name, _), path in zip(jobs, paths, strict=True)
                 if owner == plant}
        files = {name: results[plant].studies[name] if name in STUDIES else
                 _write_json(_payload(results[plant], name), root / plant / f"{name}.json")
                 for name in selected if name not in STUDIES or name in results[plant].studies}
        results[plant] = replace(results[plant], figures=drawn, files=files)
    suite = SuiteResults(selected, results, settings, quick, root,
                         time.perf_counter() - start, study=study)
    if report:
        suite = replace(suite, report=write_report(suite, command=command))
    return suite


def _plant_results(plant: str, names: tuple[str, ...], settings: ExperimentSettings,
                   study: StudySettings, engine: SweepEngine | None, root: Path,
                   command: str) -> PlantResults:
    base = settings.on_plant(load_scenario("nominal"), plant)
    checkpoint = root / CHECKPOINTS

    def mapper(what: str) -> Mapper:
        return engine_mapper(engine, f"{plant} {what}", checkpoint)

    labels = [name for name in names if name in SCENARIO_EXPERIMENTS]
    comparisons = {c.label: c for c in scenario_comparisons(
        labels, plant, settings=settings, mapper=mapper("scenarios"))}
    lifts = constraint_lifts([c for label, c in comparisons.items() if label in PAPER_SCENARIOS],
                             settings=settings, mapper=mapper("constraint lifts"))
    drift = drift_tracking(comparisons["drift"]) if "drift" in comparisons else None
    payload = step_response(comparisons["payload"]) if "payload" in comparisons else None
    deviation = (deviation_sweeps(base, adaptive=False, settings=settings, mapper=mapper("dev"))
                 if "dev" in names else ())
    adaptive_deviation = (deviation_sweeps(base, adaptive=True, settings=settings,
                                           mapper=mapper("Addev"))
                          if "Addev" in names else ())
    grid = (fixed_point_grid(base, settings=settings, mapper=mapper("Table 2 grid"))
            if {"fixed_pts", "eigval"} & set(names) else None)
    gains = (gain_stiffness_grid(base, settings=settings, mapper=mapper("stiffness x gain"))
             if "eigval_stiffness" in names else None)
    studies = {name: run_study(name, engine or SweepEngine("serial", 1), base,
                               root / plant / f"{name}.nc", settings=settings, study=study,
                               checkpoint=checkpoint, command=command)
               for name in names
               if name in STUDIES and (plant == "slimpod" or name not in SLIMPOD_STUDIES)}
    return PlantResults(plant, comparisons, deviation, adaptive_deviation, grid, gains, drift,
                        payload, studies, lifts=lifts)


#: A figure to draw: a function of `figures`, its arguments and keyword arguments.
FigureJob = tuple[Callable[..., Path], tuple[Any, ...], dict[str, Any]]


def _draw(job: FigureJob) -> Path:
    function, args, kwargs = job
    return function(*args, **kwargs)


def _figure_job(results: PlantResults, name: str, path: Path) -> FigureJob:
    title = {"title": f"{results.plant}: {EXPERIMENTS[name]}"}
    if name in STUDIES:
        return study_figure, (results.studies[name], path), title
    if name in results.comparisons:
        series = _series(results.comparisons[name])
        if name == "drift" and results.drift is not None:
            return figures.drift_figure, (results.drift, series, path), title
        marks = ([(results.payload.step, "payload step")]
                 if name == "payload" and results.payload is not None else [])
        return figures.stride_response_figure, (series, path), {**title, "marks": marks}
    if name == "dev":
        return figures.deviation_figure, (results.deviation, path), title
    if name == "Addev":
        return (figures.deviation_figure, (results.adaptive_deviation, path),
                {**title, "reference": results.deviation})
    if name == "fixed_pts" and results.grid is not None:
        return figures.fixed_point_figure, (results.grid, path), title
    if name == "eigval" and results.grid is not None:
        return figures.eigenvalue_figure, (results.grid, path), title
    assert name == "eigval_stiffness" and results.gains is not None
    return figures.gain_stiffness_figure, (results.gains, path), title


def _series(comparison: ScenarioComparison) -> list[StrideSeries]:
    return [StrideSeries.from_run(comparison.non_adaptive_run),
            StrideSeries.from_run(comparison.adaptive_run)]


def _payload(results: PlantResults, name: str) -> dict[str, Any]:
    data: dict[str, Any] = {"experiment": name, "plant": results.plant,
                            "description": EXPERIMENTS[name]}
    if name in results.comparisons:
        comparison = results.comparisons[name]
        data["comparison"] = comparison
        data["series"] = {s.label: {c: getattr(s, c) for c in COLUMNS}
                          for s in _series(comparison)}
        if name == "drift":
            data["drift"] = results.drift
        if name == "payload":
            data["payload"] = results.payload
    elif name == "dev":
        data["sweeps"] = results.deviation
    elif name == "Addev":
        data["sweeps"] = results.adaptive_deviation
    elif name in ("fixed_pts", "eigval"):
        data["grid"] = results.grid
    else:
        data["grid"] = results.gains
    return data


def json_ready(value: Any) -> Any:
    """A JSON-ready copy: dataclasses to dicts, arrays to lists, complex to [re, im] and
    non-finite floats to None. Runs, and comparisons nested in other results, are left out
    (the comparison is written on its own, the runs as series)."""
    if hasattr(value, "__dataclass_fields__"):
        return {name: json_ready(item) for name in value.__dataclass_fields__
                if not name.startswith("_")
                and not isinstance(item := getattr(value, name),
                                   (ClosedLoopRun, ScenarioComparison))}
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return json_ready(value.item())
    if isinstance(value, complex):
        return [value.real, value.imag]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def _write_json(data: dict[str, Any], path: Path) -> Path:
    path.write_text(json.dumps(json_ready(data), indent=1, allow_nan=False) + "\n")
    return path
