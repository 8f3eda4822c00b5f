"""The project's own reader: summaries and messages of good bags, one-line errors for bad ones."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from bag_samples import (
    LATENCY_NS,
    OFFERED_QOS,
    TOPICS,
    receive_time,
    sample_message,
    write_sample_bag,
)
from rclpy.serialization import deserialize_message
from test_export import write_probe_bag

from pronk_ros.bag.errors import BagFormatError, BagNotFoundError
from pronk_ros.bag.metadata import read_metadata_file, write_metadata_file
from pronk_ros.bag.reader import read_bag_summary, read_file_summary, read_messages
from pronk_ros.bag.schema import message_definition, type_hash


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_sample_bag(tmp_path_factory.mktemp("reader") / "run", 203, compression="lz4",
                            chunk_size=4096, split_size_bytes=24 * 1024)


def test_summary_of_directory(bag: Path) -> None:
    summary = read_bag_summary(bag)
    assert summary.warnings == ()
    assert summary.message_count == 203 and len(summary.files) >= 2
    assert summary.start_ns == receive_time(0) and summary.end_ns == receive_time(202)
    assert summary.compressions == ("lz4",)
    assert summary.size_bytes == sum(p.stat().st_size for p in bag.glob("*.mcap"))
    assert [t.metadata.name for t in summary.topics] == list(TOPICS)
    for topic in summary.topics:
        assert topic.metadata.type == TOPICS[topic.metadata.name]
        assert topic.metadata.offered_qos_profiles == OFFERED_QOS[topic.metadata.name]
        assert topic.metadata.type_description_hash == type_hash(topic.metadata.type)
        assert topic.definition == message_definition(topic.metadata.type)
    assert sum(t.message_count for t in summary.topics) == 203
    assert summary.metadata.ros_distro == "jazzy"


def test_summary_of_bare_file(bag: Path) -> None:
    file = read_file_summary(bag / "run_0.mcap")
    summary = read_bag_summary(bag / "run_0.mcap")
    assert summary.files == (file,) and summary.message_count == file.message_count
    assert file.profile == "ros2" and file.library.startswith("pronk_ros/")
    assert summary.metadata.relative_file_paths == ("run_0.mcap",)
    assert file.record_metadata is not None and file.record_metadata.ros_distro == "jazzy"


def test_summary_of_a_rosbags_bag_takes_type_hashes_from_its_metadata(tmp_path: Path) -> None:
    # rosbags keeps the type hash out of its MCAP channels; metadata.yaml and the rosbag2
    # record carry it.
    bag = write_probe_bag(tmp_path / "probe")
    (channel_hash,) = {t.metadata.type_description_hash
                       for t in read_file_summary(bag / "probe.mcap").topics}
    assert channel_hash == ""
    listed = {t.topic_metadata.name: t.topic_metadata.type_description_hash
              for t in read_metadata_file(bag).topics_with_message_count}
    for path in (bag, bag / "probe.mcap"):
        summary = read_bag_summary(path)
        assert {t.metadata.name: t.metadata.type_description_hash
                for t in summary.topics} == listed
        assert all(h.startswith("RIHS01_") for h in listed.values())


def test_messages_are_what_was_written(bag: Path) -> None:
    messages = list(read_messages(bag))
    assert len(messages) == 203
    for i, message in enumerate(messages):
        topic, msg = sample_message(i)
        assert (message.topic, message.type_name) == (topic, TOPICS[topic])
        # Compare decoded: rclpy leaves CDR alignment padding uninitialized.
        assert deserialize_message(message.data, type(msg)) == msg
        assert message.log_time_ns == receive_time(i)
        assert message.publish_time_ns == receive_time(i) - LATENCY_NS
    only = list(read_messages(bag, topics=["/clock"]))
    assert [m.sequence for m in only] == list(range(len(only))) and len(only) == 50


def test_inconsistent_metadata_is_a_warning(bag: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(bag, copy)
    metadata = read_metadata_file(copy)
    write_metadata_file(copy, type(metadata)(**{**metadata.__dict__, "message_count": 7}))
    summary = read_bag_summary(copy)
    assert summary.message_count == 203
    assert summary.warnings == ("metadata.yaml says 7 messages, the storage files hold 203",)


def _damaged_copies(bag: Path, tmp_path: Path) -> dict[str, Path]:
    good = (bag / "run_0.mcap").read_bytes()
    cases = {
        "truncated": good[: len(good) // 2],
        "empty": b"",
        "garbage": b"\x00" * 100,
        "bad_end_magic": good[:-1] + b"X",
        "summary_flip": good[:-60] + bytes([good[-60] ^ 0xFF]) + good[-59:],
    }
    paths = {}
    for name, data in cases.items():
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(data)
        paths[name] = path
    return paths


@pytest.mark.parametrize("case", ["truncated", "empty", "garbage", "bad_end_magic",
                                  "summary_flip"])
def test_damaged_files_raise_one_line(bag: Path, tmp_path: Path, case: str) -> None:
    path = _damaged_copies(bag, tmp_path)[case]
    with pytest.raises(BagFormatError) as error:
        read_bag_summary(path)
    assert "\n" not in str(error.value) and str(path) in str(error.value)


def test_directory_errors(bag: Path, tmp_path: Path) -> None:
    with pytest.raises(BagNotFoundError, match="does not exist"):
        read_bag_summary(tmp_path / "nowhere")
    (tmp_path / "nometa").mkdir()
    with pytest.raises(BagNotFoundError, match="metadata.yaml"):
        read_bag_summary(tmp_path / "nometa")
    copy = tmp_path / "copy"
    shutil.copytree(bag, copy)
    (copy / "run_1.mcap").unlink()
    with pytest.raises(BagNotFoundError, match="run_1.mcap"):
        read_bag_summary(copy)
    (copy / "metadata.yaml").write_text("rosbag2_bagfile_information: [")
    with pytest.raises(BagFormatError, match="YAML"):
        read_bag_summary(copy)
