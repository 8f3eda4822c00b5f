"""What an experiment suite computes: the experiments' names and the results per plant.

Below both the suite that computes them and the report that reads them.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.experiments import (
    DeviationSweep,
    DriftTracking,
    ExperimentSettings,
    FixedPointGrid,
    GainStiffnessGrid,
    RunSummary,
    ScenarioComparison,
    StepResponse,
)
from pronk_ros.core.studies import StudySettings
from pronk_ros.sweep.studies import STUDIES

#: Experiment name -> one-line description, in report order.
EXPERIMENTS: dict[str, str] = {
    "0": "Fig 0: calibrated map, adaptive vs non-adaptive",
    "s-2": "Fig s-2: map stiffness 20 % below the plant",
    "d-1": "Fig d-1: map damping 10 % below the plant",
    "s2d-2": "Fig s2d-2: map stiffness +20 %, damping -20 %",
    "bc": "Fig bc: map output offset by -5 % of X*",
    "bc+": "Fig bc+: map output offset by +5 % of X*",
    "dev": "Fig dev: steady-state errors vs % deviation of k, m, b in the map, non-adaptive",
    "Addev": "Fig Addev: the dev sweeps with stiffness adaptation",
    "fixed_pts": "Fig fixed_pts: adaptive fixed points (z, y_dot, pitch) over the Table 2 targets",
    "eigval": "Fig eigval: |lambda|_max of the linearised closed loop over the Table 2 targets",
    "eigval_stiffness": "Fig eigval_stiffness: |lambda|_max over true stiffness x adaptive gain",
    "drift": "Ours: plant stiffness -30 % over 200 strides; lag of k_hat",
    "payload": "Ours: +20 % body mass at stride 40",
    **STUDIES,
}


@dataclass(frozen=True)
class PlantResults:
    """Everything computed for one plant; absent experiments are empty or None. ``lifts``:
    per seed scenario, its (non-adaptive, adaptive) runs with one constraint lifted
    (`core.experiments.constraint_lifts`; Slimpod only)."""

    plant: str
    comparisons: dict[str, ScenarioComparison] = field(default_factory=dict)
    deviation: tuple[DeviationSweep, ...] = ()
    adaptive_deviation: tuple[DeviationSweep, ...] = ()
    grid: FixedPointGrid | None = None
    gains: GainStiffnessGrid | None = None
    drift: DriftTracking | None = None
    payload: StepResponse | None = None
    studies: dict[str, Path] = field(default_factory=dict)
    figures: dict[str, Path] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)
    lifts: dict[str, dict[str, tuple[RunSummary, RunSummary]]] = field(default_factory=dict)


@dataclass(frozen=True)
class SuiteResults:
    """The suite's results per plant, where they were written and how long it took [s]."""

    names: tuple[str, ...]
    plants: dict[str, PlantResults]
    settings: ExperimentSettings
    quick: bool
    out: Path
    seconds: float
    report: Path | None = None
    study: StudySettings = field(default_factory=StudySettings)


def experiment_names(names: Iterable[str]) -> tuple[str, ...]:
    """The names in report order; an unknown name is an error listing the known ones."""
    wanted = set(names)
    unknown = sorted(wanted - set(EXPERIMENTS))
    if unknown:
        raise InvalidParameterError(f"unknown experiments {unknown}; known: "
                                    f"{list(EXPERIMENTS)}")
    return tuple(name for name in EXPERIMENTS if name in wanted)
