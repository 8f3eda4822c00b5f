"""`pronk bag info` text: ros2 bag info's layout, values from the storage files."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from bag_samples import STEP_NS, write_sample_bag

from pronk_ros.bag.info import file_size_text, format_bag_info, time_point_text
from pronk_ros.bag.reader import read_bag_summary


@pytest.mark.parametrize(("size", "text"), [
    (0, "0 B"), (1023, "1023 B"), (1024, "1.0 KiB"), (5017, "4.9 KiB"),
    (3 * 1024**2 + 1, "3.0 MiB"), (5 * 1024**4, "5.0 TiB"), (2048 * 1024**4, "2048.0 TiB"),
])
def test_file_size_text(size: int, text: str) -> None:
    assert file_size_text(size) == text


def test_time_point_text_keeps_nanoseconds() -> None:
    text = time_point_text(1_713_350_137_123_456_789)
    assert text.endswith(".123456789 (1713350137.123456789)")
    assert re.match(r"^[A-Z][a-z]{2} [ \d]\d \d{4} \d\d:\d\d:\d\d\.123456789 ", text)


def test_report(tmp_path: Path) -> None:
    bag = write_sample_bag(tmp_path / "run", 9, compression="zstd")
    text = format_bag_info(read_bag_summary(bag))
    lines = text.splitlines()
    assert lines[0] == ""
    fields = {line[:19].rstrip(": ").strip(): line[19:] for line in lines[1:]
              if line[:19].strip()}
    assert fields["Files"] == "run_0.mcap"
    assert fields["Storage id"] == "mcap" and fields["ROS Distro"] == "jazzy"
    assert fields["Compression"] == "zstd (MCAP chunks: 1)"
    assert fields["Duration"] == f"0.{8 * STEP_NS:09d}s"
    assert fields["Messages"] == "9"
    assert fields["Topic information"] == ("Topic: /header | Type: std_msgs/msg/Header | "
                                           "Count: 3 | Serialization Format: cdr")
    assert "Topic: /pose | Type: geometry_msgs/msg/PoseStamped | Count: 2 |" in text
    assert ("  Offered QoS: 2 publishers: reliable, volatile, keep_last(0), deadline inf, "
            "lifespan inf, liveliness automatic inf (+1 other)") in text
    assert "deadline 2.5s" in text
    verbose = format_bag_info(read_bag_summary(bag), verbose=True)
    assert "Type hash: RIHS01_" in verbose
    assert verbose.count("Offered QoS:") == 5  # one line per publisher


def test_report_of_empty_bag(tmp_path: Path) -> None:
    text = format_bag_info(read_bag_summary(write_sample_bag(tmp_path / "e", 0)))
    assert "Messages:          0" in text and "Start:             (no messages)" in text
