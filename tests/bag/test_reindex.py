"""Reindex: metadata.yaml rebuilt from the storage files equals what the writer wrote, the bag
then passes the independent readers; stale and unreadable files are replaced, crashed bags and
bad directories refused."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest
from bag_samples import (
    TOPICS,
    check_decoded,
    read_anyreader,
    read_mcap_ros2,
    read_rosbags_file,
    write_sample_bag,
)
from test_export import write_probe_bag

from pronk_ros.bag.errors import BagFormatError, BagNotFoundError
from pronk_ros.bag.metadata import parse_metadata_yaml, read_metadata_file
from pronk_ros.bag.reader import read_bag_summary
from pronk_ros.bag.recover import recover_bag
from pronk_ros.bag.reindex import reindex_bag

COUNT = 203
SCENARIO = {"pronk.scenario": "stiffness_low_20", "recorder": "pronk_recorder"}


def _check_readers(bag: Path, count: int) -> None:
    """AnyReader on the directory and rosbags/mcap-ros2 on each listed file see every sample."""
    seen = list(read_anyreader(bag))
    assert len(seen) == count
    for i, decoded in enumerate(seen):
        check_decoded(i, decoded.message)
    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    total: Counter[str] = Counter()
    for name in metadata.relative_file_paths:
        counts, _ = read_rosbags_file(bag / name)
        total.update(counts)
        assert sum(1 for _ in read_mcap_ros2(bag / name)) == sum(counts.values())
    assert sum(total.values()) == count


@pytest.mark.parametrize(("compression", "split"), [
    ("none", {}),
    ("zstd", {"split_duration_s": 0.015}),  # 13 files: _10, ... must be put after _9
    ("none", {"split_size_bytes": 40_000}),
])
def test_deleted_metadata_is_rebuilt_exactly(tmp_path: Path, compression: str,
                                             split: dict[str, float]) -> None:
    bag = write_sample_bag(tmp_path / "run", COUNT, compression=compression, chunk_size=2048,
                           custom_data=SCENARIO, **split)
    original = read_metadata_file(bag)
    assert len(original.files) == (13 if "split_duration_s" in split else
                                   2 if split else 1)
    (bag / "metadata.yaml").unlink()
    result = reindex_bag(bag)
    assert result.previous == "missing"
    rebuilt = read_metadata_file(bag)
    assert rebuilt == result.metadata
    assert rebuilt.to_dict() == original.to_dict()  # counts, topics, QoS, hashes, times, data
    assert rebuilt.custom_data == SCENARIO and rebuilt.storage_identifier == "mcap"
    assert [t.topic_metadata.name for t in rebuilt.topics_with_message_count] == list(TOPICS)
    assert read_bag_summary(bag).warnings == ()
    _check_readers(bag, COUNT)
    # Run again: nothing to do, the file is left alone.
    stamp = (bag / "metadata.yaml").stat().st_mtime_ns
    again = reindex_bag(bag)
    assert again.previous == "current" and "already up to date" in again.account()
    assert (bag / "metadata.yaml").stat().st_mtime_ns == stamp


def test_stale_metadata_is_replaced(tmp_path: Path) -> None:
    bag = write_sample_bag(tmp_path / "run", COUNT, chunk_size=2048, split_duration_s=0.05)
    original = read_metadata_file(bag)
    # metadata.yaml of an earlier state: only the first file, fewer messages.
    stale = (bag / "metadata.yaml").read_text().replace(
        f"message_count: {COUNT}", "message_count: 7")
    (bag / "metadata.yaml").write_text(stale)
    assert read_bag_summary(bag).warnings  # what info would complain about
    result = reindex_bag(bag)
    assert result.previous == "stale" and "it said 7 messages" in result.account()
    assert read_metadata_file(bag).to_dict() == original.to_dict()
    assert read_bag_summary(bag).warnings == ()
    _check_readers(bag, COUNT)


def test_unreadable_metadata_is_replaced(tmp_path: Path) -> None:
    bag = write_sample_bag(tmp_path / "run", 40)
    original = read_metadata_file(bag)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  - [")
    result = reindex_bag(bag)
    assert result.previous == "unreadable" and "not valid YAML" in result.detail
    assert read_metadata_file(bag).to_dict() == original.to_dict()


def test_bag_from_another_tool_keeps_type_hashes_and_distro(tmp_path: Path) -> None:
    # rosbags keeps the type hash out of its MCAP channels: it comes from the rosbag2 record.
    bag = write_probe_bag(tmp_path / "probe")
    original = read_metadata_file(bag)
    (bag / "metadata.yaml").unlink()
    reindex_bag(bag)
    rebuilt = read_metadata_file(bag)
    assert rebuilt.ros_distro == "rosbags" and rebuilt.relative_file_paths == ("probe.mcap",)
    assert rebuilt.topics_with_message_count == original.topics_with_message_count
    assert all(t.topic_metadata.type_description_hash.startswith("RIHS01_")
               for t in rebuilt.topics_with_message_count)
    assert (rebuilt.message_count, rebuilt.starting_time_ns, rebuilt.duration_ns) == (
        original.message_count, original.starting_time_ns, original.duration_ns)
    from rosbags.highlevel import AnyReader  # checks the RIHS01 hashes against the schemas

    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) == 10


def test_crashed_bag_is_refused_with_a_pointer_to_recover(tmp_path: Path) -> None:
    bag = write_sample_bag(tmp_path / "run", COUNT, chunk_size=2048)
    (bag / "metadata.yaml").unlink()
    data = (bag / "run_0.mcap").read_bytes()
    (bag / "run_0.mcap").write_bytes(data[:len(data) // 2])
    with pytest.raises(BagFormatError, match=r"cannot reindex .*pronk bag recover"):
        reindex_bag(bag)
    assert not (bag / "metadata.yaml").exists()
    assert (bag / "run_0.mcap").stat().st_size == len(data) // 2  # untouched
    # What it points at works, and reindex agrees with recover afterwards.
    recover_bag(bag)
    assert reindex_bag(bag).previous == "current"


def test_corrupt_summary_says_reindex_cannot_repair_it(tmp_path: Path) -> None:
    bag = write_sample_bag(tmp_path / "run", 40)
    data = bytearray((bag / "run_0.mcap").read_bytes())
    data[-40] ^= 0xFF  # inside the summary offsets/footer: CRC mismatch
    (bag / "run_0.mcap").write_bytes(bytes(data))
    with pytest.raises(BagFormatError, match="cannot reindex.*rebuilds damaged files"):
        reindex_bag(bag)


@pytest.mark.parametrize("case", ["missing", "file", "no_mcap"])
def test_not_a_bag_directory(tmp_path: Path, case: str) -> None:
    path = tmp_path / "x"
    if case == "file":
        path.write_bytes(b"")
    elif case == "no_mcap":
        path.mkdir()
        (path / "x_0.db3").write_bytes(b"")
    message = {"missing": "does not exist", "file": "is not a bag directory",
               "no_mcap": "holds no .mcap storage files"}[case]
    with pytest.raises(BagNotFoundError, match=message):
        reindex_bag(path)
