"""Offline re-check of a recorded launch: zero differences, and the stride of a tampered record."""

from __future__ import annotations

from pathlib import Path

import pytest
from pronk_msgs.msg import StiffnessEstimate
from rclpy.serialization import deserialize_message, serialize_message

from pronk_ros.bag.reader import read_bag_summary, read_messages
from pronk_ros.bag.recorded_run import read_recorded_run, reanalyse
from pronk_ros.bag.writer import BagWriter
from pronk_ros.cli import main
from pronk_ros.core.scenario import load_scenario
from tests.conftest import RECORDED_SCENARIO as SCENARIO


def tampered_copy(source: Path, target: Path, stride: int, delta: float) -> None:
    """Rewrite the bag with one StiffnessEstimate's stiffness changed by ``delta`` N/m."""
    summary = read_bag_summary(source)
    with BagWriter(target) as writer:
        for topic in summary.topics:
            meta = topic.metadata
            writer.add_topic(meta.name, meta.type, meta.offered_qos_profiles,
                             meta.type_description_hash, definition=topic.definition)
        for message in read_messages(source):
            data = message.data
            if message.type_name == "pronk_msgs/msg/StiffnessEstimate":
                estimate = deserialize_message(data, StiffnessEstimate)
                if estimate.stride == stride:
                    estimate.stiffness += delta
                    data = serialize_message(estimate)
            writer.write(message.topic, data, message.log_time_ns, message.publish_time_ns)


@pytest.mark.ros
def test_unmodified_recording_is_reproduced_exactly(recorded_run_bag: Path) -> None:
    run = read_recorded_run(recorded_run_bag)
    assert [s.stride for s in run.strides] == list(range(16))
    assert run.custom_data["pronk.scenario"] == SCENARIO  # so analyze needs no --scenario
    report = reanalyse(run, load_scenario(SCENARIO).with_changes(plant="slip"))
    assert report.first_divergence is None
    compared = [c for c in report.checks if c.stride > 0]
    assert all(c.estimate == 0.0 and c.angle == 0.0 for c in compared)
    assert report.max_abs("predicted_height") <= 1e-12


@pytest.mark.ros
def test_tampered_estimate_is_located(recorded_run_bag: Path, tmp_path: Path, capsys) -> None:
    copy = tmp_path / "tampered"
    tampered_copy(recorded_run_bag, copy, stride=7, delta=150.0)
    report = reanalyse(read_recorded_run(copy), load_scenario(SCENARIO))
    assert report.first_divergence == 7
    assert report.checks[7].estimate == pytest.approx(150.0)
    assert report.checks[7].used_stiffness == pytest.approx(-150.0)
    assert main(["bag", "analyze", str(copy), "--scenario", SCENARIO]) == 3
    assert "diverges at stride 7" in capsys.readouterr().out
    assert main(["bag", "analyze", str(recorded_run_bag)]) == 0


def test_a_bag_without_the_scenario_needs_it_named(tmp_path: Path, capsys) -> None:
    empty = tmp_path / "empty"
    with BagWriter(empty):
        pass
    assert main(["bag", "analyze", str(empty)]) == 1
    assert "--scenario" in capsys.readouterr().err
