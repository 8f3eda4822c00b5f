"""Bag metadata: rosbag2's version-9 layout, round trips, and errors on bad YAML."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from pronk_ros.bag.errors import BagFormatError, BagNotFoundError
from pronk_ros.bag.metadata import (
    BagMetadata,
    FileInformation,
    TopicInformation,
    TopicMetadata,
    metadata_yaml,
    parse_metadata_yaml,
    parse_serialized_metadata,
    read_metadata_file,
    serialized_metadata,
    write_metadata_file,
)
from pronk_ros.bag.qos import QosProfile

METADATA = BagMetadata(
    starting_time_ns=1_700_000_000_123_456_789,
    duration_ns=2_000_000_000,
    message_count=30,
    topics_with_message_count=(
        TopicInformation(TopicMetadata("/a", "std_msgs/msg/Header", "cdr", (QosProfile(),),
                                       "RIHS01_" + "ab" * 32), 20),
        TopicInformation(TopicMetadata("/b", "rosgraph_msgs/msg/Clock"), 10),
    ),
    relative_file_paths=("bag_0.mcap", "bag_1.mcap"),
    files=(FileInformation("bag_0.mcap", 1_700_000_000_123_456_789, 1_000_000_000, 15),
           FileInformation("bag_1.mcap", 1_700_000_001_123_456_789, 1_000_000_000, 15)),
    custom_data={"robot": "slimpod"},
)


def test_layout_is_rosbag2s() -> None:
    node = yaml.safe_load(metadata_yaml(METADATA))["rosbag2_bagfile_information"]
    assert list(node) == ["version", "storage_identifier", "duration", "starting_time",
                          "message_count", "topics_with_message_count", "compression_format",
                          "compression_mode", "relative_file_paths", "files", "custom_data",
                          "ros_distro"]
    assert node["version"] == 9 and node["storage_identifier"] == "mcap"
    assert node["duration"] == {"nanoseconds": 2_000_000_000}
    assert node["starting_time"] == {"nanoseconds_since_epoch": 1_700_000_000_123_456_789}
    topic = node["topics_with_message_count"][0]
    assert topic["message_count"] == 20
    assert list(topic["topic_metadata"]) == ["name", "type", "serialization_format",
                                             "offered_qos_profiles", "type_description_hash"]
    assert topic["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert node["compression_format"] == "" and node["compression_mode"] == ""
    assert node["ros_distro"] == "jazzy"
    assert yaml.safe_load(serialized_metadata(METADATA)) == node


def test_round_trips(tmp_path: Path) -> None:
    assert parse_metadata_yaml(metadata_yaml(METADATA)) == METADATA
    assert parse_serialized_metadata(serialized_metadata(METADATA)) == METADATA
    write_metadata_file(tmp_path, METADATA)
    assert read_metadata_file(tmp_path) == METADATA
    assert [p.name for p in tmp_path.iterdir()] == ["metadata.yaml"]


def test_empty_custom_data_is_null() -> None:
    text = metadata_yaml(BagMetadata())
    assert "custom_data: null" in text
    assert parse_metadata_yaml(text).custom_data == {}


@pytest.mark.parametrize("text", [
    "rosbag2_bagfile_information: [1, 2",
    "just a string",
    "other_root: {}",
    "rosbag2_bagfile_information: {version: 9}",
    "rosbag2_bagfile_information: {version: nine, storage_identifier: mcap}",
])
def test_bad_metadata_raises(text: str) -> None:
    with pytest.raises(BagFormatError):
        parse_metadata_yaml(text)


def test_missing_file_says_how_to_recover(tmp_path: Path) -> None:
    with pytest.raises(BagNotFoundError, match="pronk bag recover"):
        read_metadata_file(tmp_path)
