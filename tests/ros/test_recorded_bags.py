"""A real recording of the node suite through the bag tools: convert keeps its scenario and
strides, reindex rebuilds its metadata exactly (the bag-only cases are in tests/bag)."""

from __future__ import annotations

import shutil
from pathlib import Path

from pronk_ros.analysis.recorded_run import read_recorded_run
from pronk_ros.bag.convert import ConvertOptions, convert_bag
from pronk_ros.bag.metadata import read_metadata_file
from pronk_ros.bag.reindex import reindex_bag
from tests.bag.bag_samples import mcap_records


def test_recorded_run_keeps_its_scenario_and_strides(recorded_run_bag: Path,
                                                     tmp_path: Path) -> None:
    convert_bag(recorded_run_bag, tmp_path / "zstd", ConvertOptions(compression="zstd"))
    original, converted = read_recorded_run(recorded_run_bag), read_recorded_run(
        tmp_path / "zstd")
    assert converted.custom_data == original.custom_data
    assert converted.custom_data.get("pronk.scenario")
    assert converted.strides == original.strides
    assert (mcap_records(tmp_path / "zstd")["messages"]
            == mcap_records(recorded_run_bag)["messages"])


def test_recorded_run_is_rebuilt_exactly(recorded_run_bag: Path, tmp_path: Path) -> None:
    bag = tmp_path / "run"
    shutil.copytree(recorded_run_bag, bag)
    original = read_metadata_file(bag)
    assert original.custom_data.get("pronk.scenario")
    (bag / "metadata.yaml").unlink()
    reindex_bag(bag)
    assert read_metadata_file(bag).to_dict() == original.to_dict()
