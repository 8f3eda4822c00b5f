"""The studies' tasks (core/studies.py): draws, task order, and what each task returns."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pronk_ros.core.closed_loop import run_closed_loop
from pronk_ros.core.controllable_region import TABLE2_HEIGHTS, TABLE2_SPEEDS
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.experiments import ExperimentSettings
from pronk_ros.core.scenario import load_scenario
from pronk_ros.core.stability import ClosedLoopMap, closed_loop_stability
from pronk_ros.core.studies import (
    MISCALIBRATED,
    REGION_FIELDS,
    RUN_FIELDS,
    StudySettings,
    miscalibration_draws,
    miscalibration_task,
    miscalibration_tasks,
    region_task,
    region_tasks,
)

SLIP = load_scenario("nominal").with_changes(plant="slip")
SHORT = ExperimentSettings(sweep_strides=30)


def test_draws_are_repeatable_joint_and_within_the_spread() -> None:
    study = StudySettings(samples=500)
    draws = miscalibration_draws(study)
    assert draws.shape == (500, len(MISCALIBRATED))
    assert np.array_equal(draws, miscalibration_draws(study))
    assert np.abs(draws).max() <= 0.3 and np.abs(draws).max() > 0.29
    assert abs(np.corrcoef(draws.T)[0, 1]) < 0.15  # independent parameters
    assert not np.array_equal(draws, miscalibration_draws(StudySettings(samples=500, seed=1)))


def test_a_miscalibration_task_is_the_run_of_its_scenario() -> None:
    tasks = miscalibration_tasks(SLIP, SHORT, StudySettings(samples=2))
    assert [t[2] for t in tasks] == [False, True, False, True]
    base, errors, adaptive, settings = tasks[1]
    values = miscalibration_task(tasks[1])
    scenario = base.with_changes(map_stiffness_error=errors[0], map_damping_error=errors[1],
                                 map_mass_error=errors[2])
    run = run_closed_loop(scenario, adaptive=True, strides=30)
    assert len(values) == len(RUN_FIELDS)
    assert values[RUN_FIELDS.index("final_stiffness")] == run.records[-1].stiffness
    assert values[RUN_FIELDS.index("strides")] == len(run.records)


def test_region_tasks_cover_the_table2_box_and_return_both_loops() -> None:
    study = StudySettings(region=(2, 3))
    tasks = region_tasks(SLIP, SHORT, study)
    assert [(t[1], t[2]) for t in tasks][:3] == [(TABLE2_HEIGHTS[0], v)
                                                for v in np.linspace(*TABLE2_SPEEDS, 3)]
    assert tasks[-1][1:3] == (TABLE2_HEIGHTS[1], TABLE2_SPEEDS[1])
    values = region_task(tasks[0])
    assert len(values) == 2 * len(REGION_FIELDS)
    scenario = tasks[0][0].with_changes(target_height=tasks[0][1], target_speed=tasks[0][2])
    radius = closed_loop_stability(ClosedLoopMap(scenario, False)).spectral_radius
    assert values[0] == radius and math.isfinite(values[len(REGION_FIELDS)])


def test_bad_study_sizes_are_refused() -> None:
    for bad in ({"region": (0, 3)}, {"samples": 0}, {"spread": 0.0}, {"gains": ()}):
        with pytest.raises(InvalidParameterError):
            StudySettings(**bad)
