"""Studies beyond the seed's experiments, as tasks for a sweep engine (pure numpy/scipy).

* Region map: for every target of a fine grid over the seed's Table 2 box, the non-adaptive and
  the adaptive loop's |lambda|_max at its fixed point and the steady state of a run from the
  target (`region_tasks`, `region_task`).
* Monte Carlo miscalibration: ``samples`` joint draws of the map's (k, b, m) errors, uniform
  within +-``spread``, each run non-adaptive and adaptive; did it reach a fixed point, and its
  steady error (`miscalibration_draws`, `miscalibration_tasks`, `miscalibration_task`).
* gamma x stiffness: `experiments.gain_stiffness_grid` at a fine resolution (`gain_stiffness`).
* Plant limits: the Slimpod's hip-torque limit or its toes' friction coefficient swept, at X*
  and the Table 2 corners, non-adaptive and adaptive (`LimitedScenario`, `limit_tasks`,
  `limit_task`).

Every task is a module-level function of picklable data, deterministic, and independent of the
others, so that a sweep engine may run them anywhere in any order. Definitions (steady state,
fixed point reached) are those of `experiments`; errors are fractions of the target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from pronk_ros.core.closed_loop import ClosedLoopRun, run_closed_loop
from pronk_ros.core.controllable_region import TABLE2_HEIGHTS, TABLE2_SPEEDS
from pronk_ros.core.errors import InvalidParameterError, PronkError
from pronk_ros.core.experiments import (
    ExperimentSettings,
    GainStiffnessGrid,
    Mapper,
    RunSummary,
    gain_stiffness_grid,
    run_summary,
)
from pronk_ros.core.scenario import LimitedScenario, Scenario
from pronk_ros.core.stability import ClosedLoopMap, closed_loop_stability
from pronk_ros.core.stiffness_adapter import AdapterSettings

Array = npt.NDArray[np.float64]
#: Map parameters of the Monte Carlo draws, in draw column order -> Scenario field.
MISCALIBRATED: dict[str, str] = {"stiffness": "map_stiffness_error",
                                 "damping": "map_damping_error", "mass": "map_mass_error"}
#: What every run task returns, in order (RunSummary fields; booleans as 0.0/1.0).
RUN_FIELDS: tuple[str, ...] = ("error_height", "error_speed", "weighted_error", "spread",
                               "fixed_point", "fell", "final_stiffness", "strides")
#: What `region_task` returns per mode: the loop's |lambda|_max and attraction, then RUN_FIELDS.
REGION_FIELDS: tuple[str, ...] = ("radius", "attracting", *RUN_FIELDS)
MODES: tuple[bool, ...] = (False, True)
#: The plant limits a limit study sweeps -> LimitedScenario field.
LIMITS: tuple[str, ...] = ("torque_limit", "friction")
#: Stance diagnostics averaged over a run's last window (0 where the plant has none).
STANCE_FIELDS: tuple[str, ...] = ("torque_saturation", "friction_bound")
#: What `limit_task` returns per mode.
LIMIT_FIELDS: tuple[str, ...] = (*REGION_FIELDS, *STANCE_FIELDS)


@dataclass(frozen=True)
class StudySettings:
    """Sizes of the studies (SI; fractions as 0.3 for 30 %).

    Attributes
    ----------
    region : tuple of int
        Targets per side of the fine Table 2 map (heights, speeds).
    samples : int
        Monte Carlo draws.
    spread : float
        Each map error is drawn uniformly from [-spread, spread].
    seed : int
        Seed of the draws (numpy's default generator).
    stiffnesses : tuple of float
        True template stiffnesses of the gamma x stiffness map [N/m].
    gains : tuple of float
        Adaptive gains of the gamma x stiffness map [-].
    torque_limits : tuple of float
        Hip-torque limits per planar leg of the torque-limit study [N m].
    frictions : tuple of float
        Friction coefficients of the friction study (honest contact) [-].
    corners : bool
        The limit studies also run at the four corners of the Table 2 box (not only X*).
    """

    region: tuple[int, int] = (25, 25)
    samples: int = 200
    spread: float = 0.3
    seed: int = 17
    stiffnesses: tuple[float, ...] = tuple(float(k) for k in np.linspace(8000.0, 20000.0, 25))
    gains: tuple[float, ...] = tuple(round(float(g), 3) for g in np.linspace(0.1, 4.0, 40))
    torque_limits: tuple[float, ...] = (5.0, 7.5, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0)
    frictions: tuple[float, ...] = (0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2)
    corners: bool = True

    def __post_init__(self) -> None:
        if min(self.region) < 1 or self.samples < 1 or not self.stiffnesses or not self.gains:
            raise InvalidParameterError(f"StudySettings needs a region of >= 1 x 1, >= 1 sample, "
                                        f"stiffnesses and gains, got {self.region!r}, "
                                        f"{self.samples!r}")
        if not 0.0 < self.spread < 0.9:
            raise InvalidParameterError(f"StudySettings.spread must lie in (0, 0.9), "
                                        f"got {self.spread!r}")

    @classmethod
    def quick(cls) -> StudySettings:
        """Reduced sizes for tests and a fast look."""
        return cls(region=(3, 3), samples=6, stiffnesses=(8000.0, 12000.0, 20000.0),
                   gains=(0.5, 1.5, 2.5, 3.5), torque_limits=(10.0, 30.0),
                   frictions=(0.4, 0.8), corners=False)

    def limit_values(self, limit: str) -> tuple[float, ...]:
        """The swept values of a plant limit (`LIMITS`)."""
        if limit not in LIMITS:
            raise InvalidParameterError(f"unknown plant limit {limit!r}; known: {LIMITS}")
        return self.torque_limits if limit == "torque_limit" else self.frictions

    def region_targets(self) -> tuple[Array, Array]:
        """Target heights [m] and speeds [m/s] of the fine Table 2 map."""
        return (np.linspace(*TABLE2_HEIGHTS, self.region[0]),
                np.linspace(*TABLE2_SPEEDS, self.region[1]))


def with_gain(scenario: Scenario, gain: float) -> Scenario:
    """The scenario with the adapter's gain replaced."""
    adapter = scenario.adapter
    return scenario.with_changes(adapter=AdapterSettings(
        adapter.law, gain, adapter.literal_gain, adapter.epsilon, adapter.band,
        adapter.max_relative_error))


def _run_values(summary: RunSummary) -> tuple[float, ...]:
    return tuple(float(getattr(summary, name)) for name in RUN_FIELDS[:-2]) + (
        summary.final_stiffness, float(summary.strides))


def _run(scenario: Scenario, adaptive: bool, settings: ExperimentSettings
         ) -> tuple[tuple[float, ...], ClosedLoopRun]:
    run = run_closed_loop(scenario, adaptive=adaptive, strides=settings.sweep_strides)
    return _run_values(run_summary(run, window=settings.window, tolerance=settings.tolerance,
                                   band=settings.band)), run


def _loop(scenario: Scenario, adaptive: bool, settings: ExperimentSettings
          ) -> tuple[list[float], ClosedLoopRun]:
    """|lambda|_max and attraction of the loop's fixed point (NaN, 0 where none is found),
    then RUN_FIELDS of a run from the target; and the run. The fixed-point search takes its
    first strides from the run."""
    values, run = _run(scenario, adaptive, settings)
    try:
        stability = closed_loop_stability(ClosedLoopMap(scenario, adaptive), run=run)
        out = [stability.spectral_radius, float(stability.fixed_point.attracting)]
    except PronkError:
        out = [math.nan, 0.0]
    return out + list(values), run


RegionTask = tuple[Scenario, float, float, ExperimentSettings]


def region_tasks(base: Scenario, settings: ExperimentSettings,
                 study: StudySettings) -> list[RegionTask]:
    """One task per target of the fine map, heights outer, speeds inner (the gain is
    ``settings.gain``; every run starts from its target)."""
    base = with_gain(base, settings.gain).with_changes(initial_height=None, initial_speed=None)
    heights, speeds = study.region_targets()
    return [(base, float(z), float(v), settings) for z in heights for v in speeds]


def region_task(task: RegionTask) -> tuple[float, ...]:
    """REGION_FIELDS for the non-adaptive, then the adaptive loop at one target (NaN radius
    and no attraction where no fixed point is found)."""
    base, height, speed, settings = task
    scenario = base.with_changes(target_height=height, target_speed=speed)
    return tuple(value for adaptive in MODES for value in _loop(scenario, adaptive, settings)[0])


def miscalibration_draws(study: StudySettings) -> Array:
    """The (samples, 3) map errors of the Monte Carlo study, columns as MISCALIBRATED."""
    rng = np.random.default_rng(study.seed)
    return rng.uniform(-study.spread, study.spread, size=(study.samples, len(MISCALIBRATED)))


MiscalibrationTask = tuple[Scenario, tuple[float, ...], bool, ExperimentSettings]


def miscalibration_tasks(base: Scenario, settings: ExperimentSettings,
                         study: StudySettings) -> list[MiscalibrationTask]:
    """One task per (draw, mode), draws outer, non-adaptive before adaptive."""
    base = with_gain(base, settings.gain)
    return [(base, tuple(float(e) for e in errors), adaptive, settings)
            for errors in miscalibration_draws(study) for adaptive in MODES]


def miscalibration_task(task: MiscalibrationTask) -> tuple[float, ...]:
    """RUN_FIELDS of one miscalibrated run."""
    base, errors, adaptive, settings = task
    scenario = base.with_changes(**dict(zip(MISCALIBRATED.values(), errors, strict=True)))
    return _run(scenario, adaptive, settings)[0]


def gain_stiffness(base: Scenario, settings: ExperimentSettings, study: StudySettings, *,
                   mapper: Mapper = map) -> GainStiffnessGrid:
    """`experiments.gain_stiffness_grid` over the study's stiffnesses and gains."""
    fine = replace(settings, stiffnesses=study.stiffnesses, gains=study.gains)
    return gain_stiffness_grid(base, settings=fine, mapper=mapper)


def limit_targets(study: StudySettings, base: Scenario) -> list[tuple[float, float]]:
    """The targets of the limit studies: the base scenario's, then the Table 2 corners."""
    corners = [(z, v) for z in TABLE2_HEIGHTS for v in TABLE2_SPEEDS] if study.corners else []
    return [(base.target_height, base.target_speed), *corners]


LimitTask = tuple[Scenario, str, float, float, float, ExperimentSettings]


def limit_tasks(base: Scenario, limit: str, settings: ExperimentSettings,
                study: StudySettings) -> list[LimitTask]:
    """One task per (limit value, target), values outer; the friction study runs on the
    honest contact (the only one with friction cones)."""
    values = study.limit_values(limit)
    if limit == "friction":
        base = base.with_changes(contact="honest")
    base = with_gain(base, settings.gain).with_changes(initial_height=None, initial_speed=None)
    return [(base, limit, value, z, v, settings) for value in values
            for z, v in limit_targets(study, base)]


def limit_task(task: LimitTask) -> tuple[float, ...]:
    """LIMIT_FIELDS for the non-adaptive, then the adaptive loop of one (limit, target)."""
    base, limit, value, height, speed, settings = task
    fields: dict[str, Any] = {name: getattr(base, name) for name in base.__dataclass_fields__}
    fields.update(target_height=height, target_speed=speed, **{limit: value})
    scenario = LimitedScenario(**fields)
    out: list[float] = []
    for adaptive in MODES:
        values, run = _loop(scenario, adaptive, settings)
        out += values
        tail = run.records[-settings.window:]
        out += [float(np.mean([r.result.diagnostics.get(name, 0.0) for r in tail]))
                for name in STANCE_FIELDS]
    return tuple(out)
