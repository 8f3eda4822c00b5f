"""No bag tool writes into its input: outputs among an input bag's files are refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from pronk_ros.bag.convert import ConvertError, ConvertOptions, convert_bag
from pronk_ros.bag.errors import BagOutputError
from pronk_ros.bag.protection import refuse_output_in_bag
from tests.bag.bag_samples import write_sample_bag


@pytest.fixture
def bag(tmp_path: Path) -> Path:
    return write_sample_bag(tmp_path / "run", 30)


@pytest.mark.parametrize("name", ["run_0.mcap", "metadata.yaml", "notes.txt", "."])
def test_a_file_among_the_bags_files_is_refused(bag: Path, name: str) -> None:
    for source in (bag, bag / "run_0.mcap"):
        with pytest.raises(BagOutputError, match="would write into the input bag"):
            refuse_output_in_bag(source, bag / name)


def test_symlinked_outputs_are_seen_through(bag: Path, tmp_path: Path) -> None:
    alias = tmp_path / "alias"
    alias.symlink_to(bag, target_is_directory=True)
    with pytest.raises(BagOutputError):
        refuse_output_in_bag(bag, alias / "run_0.mcap")
    with pytest.raises(BagOutputError):
        refuse_output_in_bag(alias, bag / "x.csv")


def test_outputs_beside_or_below_the_bag_are_allowed(bag: Path, tmp_path: Path) -> None:
    refuse_output_in_bag(bag, tmp_path / "apex.csv")
    refuse_output_in_bag(bag, bag / "figures", directory=True)  # never read as the bag
    refuse_output_in_bag(bag / "run_0.mcap", tmp_path / "other.mcap")
    bare = tmp_path / "bare.mcap"
    (bag / "run_0.mcap").rename(bare)
    refuse_output_in_bag(bare, tmp_path / "bare.csv")
    with pytest.raises(BagOutputError):
        refuse_output_in_bag(bare, bare)


def test_an_output_directory_that_is_or_holds_the_bag_is_refused(bag: Path) -> None:
    for target in (bag, bag.parent):
        with pytest.raises(BagOutputError):
            refuse_output_in_bag(bag, target, directory=True)


def test_convert_refuses_to_write_into_its_input(bag: Path) -> None:
    before = sorted(p.name for p in bag.iterdir())
    with pytest.raises(BagOutputError):
        convert_bag(bag, bag.parent, ConvertOptions())
    assert sorted(p.name for p in bag.iterdir()) == before


def test_convert_refuses_a_split_size_that_would_make_a_file_per_message(bag: Path,
                                                                        tmp_path: Path) -> None:
    """Before: --max-bag-size 1 wrote one storage file per message without a word."""
    with pytest.raises(ConvertError, match="split size must be at least"):
        convert_bag(bag, tmp_path / "split", ConvertOptions(split_size_bytes=1))
    assert not (tmp_path / "split").exists()
