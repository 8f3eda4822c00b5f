"""Offline re-check of a recorded launch: zero differences, and the stride of a tampered record;
a recording made before LegCommand carried the prediction's sensitivity still reads, exports
and re-checks."""

from __future__ import annotations

from pathlib import Path

import pytest
from pronk_msgs.msg import StiffnessEstimate
from rclpy.serialization import deserialize_message, serialize_message

from pronk_ros.analysis.recorded_run import in_process_reference, read_recorded_run, reanalyse
from pronk_ros.bag.reader import read_bag_summary, read_messages
from pronk_ros.bag.writer import BagWriter
from pronk_ros.cli import main
from pronk_ros.core.scenario import load_scenario
from tests.conftest import RECORDED_SCENARIO as SCENARIO

#: 8 SLIP strides of stiffness_low_20 launched (lockstep, adaptive) before LegCommand had the
#: sensitivity fields (commit fa2b9bf), gait topics only: its LegCommand schema is the old one.
OLD_BAG = Path(__file__).parent / "data" / "legcommand_without_sensitivity"
#: The scenario settings the old bag was recorded with, pinned against later default changes.
OLD_SCENARIO = load_scenario("stiffness_low_20").with_changes(plant="slip", input_set="radial")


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
    commands = [s for s in run.strides if s.answer is not None]
    assert commands and all(s.answer.sensitivity is not None for s in commands)


def test_a_recording_without_sensitivities_reads_and_is_reproduced_exactly() -> None:
    run = read_recorded_run(OLD_BAG)
    assert [s.stride for s in run.strides] == list(range(9))
    assert all(s.answer is not None and s.answer.sensitivity is None for s in run.strides)
    report = reanalyse(run, OLD_SCENARIO)
    assert report.first_divergence is None
    compared = [c for c in report.checks if c.stride > 0]
    assert len(compared) == 8
    assert all(c.estimate == 0.0 and c.used_stiffness == 0.0 and c.angle == 0.0
               and c.r_td == 0.0 for c in compared)


def test_a_recording_without_sensitivities_analyses_and_exports(tmp_path: Path,
                                                                 capsys) -> None:
    scenario = tmp_path / "old.yaml"
    scenario.write_text("map_stiffness_error: -0.2\ninput_set: radial\n")
    assert main(["bag", "analyze", str(OLD_BAG), "--scenario", str(scenario)]) == 0
    assert "consistent: every recorded update and command is reproduced" in capsys.readouterr().out
    out = tmp_path / "commands.csv"
    assert main(["bag", "export", str(OLD_BAG), "--topic", "/pronk/leg_command", "-o",
                 str(out)]) == 0
    header, *rows = out.read_text().splitlines()
    assert "map_stiffness" in header and "sensitivity" not in header and len(rows) == 9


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


@pytest.mark.ros
def test_in_process_reference_equals_the_recording_in_its_own_mode(
        recorded_run_bag: Path) -> None:
    run = read_recorded_run(recorded_run_bag)
    # The launch overrode the plant (SLIP): the scenario file's own plant does not reproduce it.
    assert in_process_reference(run, load_scenario(SCENARIO)).difference > 1e-3
    reference = in_process_reference(run, load_scenario(SCENARIO).with_changes(plant="slip"))
    assert reference.difference == 0.0
    assert reference.same.adaptive and not reference.other.adaptive
    assert len(reference.other.apexes) == len(run.strides) == 16
    assert reference.other.records[-1].stiffness == reference.other.records[0].stiffness


@pytest.mark.ros
def test_figures_draw_the_other_mode_only_beside_a_faithful_recording(
        recorded_run_bag: Path, tmp_path: Path, capsys) -> None:
    assert main(["bag", "analyze", str(recorded_run_bag), "--figures", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    assert "reference:  none drawn: the in-process run of stiffness_low_20 differs" in out
    assert (tmp_path / "a" / "stride_response.png").read_bytes()[:4] == b"\x89PNG"
    faithful = tmp_path / "slip_s2.yaml"  # what the launch ran: the scenario on SLIP
    faithful.write_text("plant: slip\nstrides: 15\nmap_stiffness_error: -0.2\n")
    assert main(["bag", "analyze", str(recorded_run_bag), "--scenario", str(faithful),
                 "--figures", str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert ("reference:  non-adaptive in-process run drawn beside the recording (the "
            "recording's own mode in process differs by 0.0e+00)") in out
    assert (tmp_path / "b" / "stride_response.png").read_bytes()[:4] == b"\x89PNG"


def test_a_bag_without_the_scenario_needs_it_named(tmp_path: Path, capsys) -> None:
    empty = tmp_path / "empty"
    with BagWriter(empty):
        pass
    assert main(["bag", "analyze", str(empty)]) == 1
    assert "--scenario" in capsys.readouterr().err
