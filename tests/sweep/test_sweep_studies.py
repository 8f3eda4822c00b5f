"""Study sweep files: one `xarray.open_dataset` call, units, the scenario, figures from files."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from pronk_ros.analysis.study_figures import study_figure
from pronk_ros.core.experiments import ExperimentSettings
from pronk_ros.core.scenario import load_scenario
from pronk_ros.core.studies import StudySettings, gain_stiffness
from pronk_ros.sweep.engine import EngineOptions, open_engine
from pronk_ros.sweep.studies import SLIMPOD_STUDIES, STUDIES, run_study, study_summary

NOMINAL = load_scenario("nominal")
SLIP = NOMINAL.with_changes(plant="slip")
SETTINGS = ExperimentSettings(sweep_strides=30)
STUDY = StudySettings(region=(2, 2), samples=3, stiffnesses=(10000.0, 14000.0),
                      gains=(0.5, 2.5), torque_limits=(8.0, 30.0), frictions=(0.3, 0.8),
                      corners=False)


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """Every study's file: on SLIP, or the Slimpod for the Slimpod's own limits."""
    out = tmp_path_factory.mktemp("studies")
    with open_engine(EngineOptions("serial", 1)) as engine:
        return {name: run_study(name, engine, NOMINAL if name in SLIMPOD_STUDIES else SLIP,
                                out / f"{name}.nc", settings=SETTINGS, study=STUDY,
                                command="pronk test")
                for name in STUDIES}


def test_every_file_opens_with_one_call_and_carries_units_and_scenario(files) -> None:
    for name, path in files.items():
        with xr.open_dataset(path) as dataset:
            plant = "slimpod" if name in SLIMPOD_STUDIES else "slip"
            assert dataset.attrs["study"] == name and dataset.attrs["plant"] == plant
            scenario = json.loads(dataset.attrs["scenario"])
            assert scenario["name"] == "nominal" and scenario["plant"] == plant
            assert json.loads(dataset.attrs["settings"])["sweep_strides"] == 30
            assert dataset.attrs["command"] == "pronk test"
            for variable in dataset.variables.values():
                assert "units" in variable.attrs or variable.dtype == bool, variable


def test_the_region_map_is_labelled_by_mode_height_and_speed(files) -> None:
    with xr.open_dataset(files["region_map"]) as dataset:
        assert dataset.radius.dims == ("mode", "height", "speed")
        assert list(dataset.mode.values) == ["non_adaptive", "adaptive"]
        assert dataset.height.attrs["units"] == "m" and dataset.speed.attrs["units"] == "m/s"
        assert dataset.fixed_point.dtype == bool and dataset.radius.attrs["units"] == "1"
        assert "|lambda|_max < 1 at" in study_summary(dataset)


def test_the_monte_carlo_file_holds_the_draws_and_both_modes(files) -> None:
    with xr.open_dataset(files["monte_carlo"]) as dataset:
        assert dataset.weighted_error.dims == ("sample", "mode")
        assert dataset.map_mass_error.shape == (3,)
        assert float(abs(dataset.map_stiffness_error).max()) <= dataset.attrs["spread"]
        assert "fixed point in" in study_summary(dataset)


def test_the_gain_stiffness_map_is_the_core_grid(files) -> None:
    grid = gain_stiffness(SLIP, SETTINGS, STUDY)
    with xr.open_dataset(files["gain_stiffness_map"]) as dataset:
        assert dataset.radius.values.tobytes() == grid.radius.tobytes()
        assert np.array_equal(dataset.stiffness.values, grid.stiffnesses)
        assert dataset.stiffness.attrs["units"] == "N/m"


def test_figures_are_drawn_from_the_files(files, tmp_path) -> None:
    for name, path in files.items():
        png = study_figure(path, tmp_path / f"{name}.png")
        assert png.read_bytes()[:4] == b"\x89PNG"


def test_the_limit_studies_bind_the_limit_they_sweep(files) -> None:
    with xr.open_dataset(files["torque_limit"]) as dataset:
        assert dataset.torque_limit.attrs["units"] == "N m"
        assert dataset.weighted_error.dims == ("torque_limit", "target", "mode")
        assert (float(dataset.target_height[0]), float(dataset.target_speed[0])) == (
            NOMINAL.target_height, NOMINAL.target_speed)
        saturation = dataset.torque_saturation.isel(target=0)
        # A lower limit saturates more of the stance.
        assert bool((saturation.sel(torque_limit=8.0) > saturation.sel(torque_limit=30.0)).all())
        assert "steady error at X* non-adaptive -> adaptive by torque limit: 8 N m:" in (
            study_summary(dataset))
    with xr.open_dataset(files["friction"]) as dataset:
        assert dataset.attrs["contact"] == "honest"
        assert json.loads(dataset.attrs["scenario"])["contact"] == NOMINAL.contact
