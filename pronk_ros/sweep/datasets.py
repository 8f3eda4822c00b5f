"""Sweep results as labelled arrays: xarray Datasets in NetCDF-4 files (h5netcdf).

Why NetCDF-4: one self-describing file per sweep (easy to copy, attach or archive, unlike a
Zarr directory tree), grids keep their shape and coordinates (unlike a Parquet table), units
follow the CF convention (a ``units`` attribute per variable and coordinate), and the file opens
in one call with `xarray.open_dataset` as well as with netCDF4, ncdump, MATLAB or Panoply. It is
written through h5netcdf (pure Python on the h5py wheels: no netCDF C library to build).

Every file carries, as global attributes, the study name, the plant, the base scenario (its
fields as JSON, plus the name, input set and reading on their own), the settings (JSON), the
command that made it and the pronk_ros version. Booleans are stored as NetCDF's int8 with
xarray's ``dtype: bool`` marker and read back as booleans.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from importlib import metadata
from pathlib import Path
from typing import Any

import xarray as xr

from pronk_ros.core.scenario import Scenario

ENGINE = "h5netcdf"
SUFFIX = ".nc"


def settings_json(*settings: Any) -> str:
    """Dataclass settings as one JSON object (fields of each, later ones win on a clash)."""
    merged: dict[str, Any] = {}
    for item in settings:
        merged.update(asdict(item))
    return json.dumps(merged, sort_keys=True)


def scenario_attributes(scenario: Scenario) -> dict[str, str]:
    """The scenario as NetCDF global attributes (JSON of every field and the main names)."""
    return {"scenario": json.dumps(asdict(scenario), sort_keys=True),
            "scenario_name": scenario.name, "plant": scenario.plant,
            "input_set": scenario.input_set, "reading": scenario.reading}


def describe(dataset: xr.Dataset, *, study: str, title: str, scenario: Scenario,
             settings: str, command: str = "") -> xr.Dataset:
    """The dataset with the global attributes of the module docstring."""
    try:
        version = metadata.version("pronk_ros")
    except metadata.PackageNotFoundError:
        version = "unknown"
    return dataset.assign_attrs(study=study, title=title, **scenario_attributes(scenario),
                                settings=settings, command=command,
                                source=f"pronk_ros {version}", Conventions="CF-1.8")


def write_dataset(dataset: xr.Dataset, path: str | Path) -> Path:
    """Write the dataset to ``path`` (NetCDF-4), through a temporary file renamed into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.tmp")
    dataset.to_netcdf(temporary, engine=ENGINE)
    os.replace(temporary, path)
    return path


def read_dataset(path: str | Path) -> xr.Dataset:
    """The sweep file at ``path``, loaded into memory (the file is closed again)."""
    with xr.open_dataset(path, engine=ENGINE) as dataset:
        return dataset.load()
