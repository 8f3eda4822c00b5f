"""`pronk bag export` through the CLI: stdout and -o, formats, fields, a bag written by another
tool, and one-line errors (bad bag, unknown topic, bad field) that leave no partial file."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from pronk_ros.cli import main
from tests.bag.bag_samples import receive_time, sample_index, sample_message, write_sample_bag
from tests.bag.test_export import probe_data, write_probe_bag
from tests.cli.bag.test_bag_info import _bad_inputs
from tests.cli.bag.test_bag_play import one_line_error


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_sample_bag(tmp_path_factory.mktemp("export_cli") / "run", 40)


def test_csv_to_stdout(bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "export", str(bag), "--topic", "/header"]) == 0
    out, err = capsys.readouterr()
    rows = list(csv.reader(io.StringIO(out)))
    assert rows[0] == ["log_time", "publish_time", "stamp.sec", "stamp.nanosec", "frame_id"]
    assert len(rows) == 11
    assert [int(rows[1][0]), rows[1][4]] == [receive_time(0), "frame 0"]
    assert err == ("pronk bag export: 10 messages of /header (std_msgs/msg/Header, decoded "
                   "with the installed type) to stdout\n")


def test_jsonl_fields_to_a_file(bag: Path, tmp_path: Path,
                                capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "pose.jsonl"
    assert main(["bag", "export", str(bag), "--topic", "pose", "--format", "jsonl",
                 "--field", "pose.position.x", "--field", "header.frame_id",
                 "pose.orientation.w", "-o", str(target)]) == 0
    out, err = capsys.readouterr()
    assert out == "" and f"to {target}" in err
    rows = [json.loads(line) for line in target.read_text().splitlines()]
    assert len(rows) == 10
    for sequence, row in enumerate(rows):
        expected = sample_message(sample_index("/pose", sequence))[1]
        assert row == {"log_time": receive_time(sample_index("/pose", sequence)),
                       "publish_time": row["publish_time"],
                       "pose.position.x": expected.pose.position.x,
                       "header.frame_id": expected.header.frame_id,
                       "pose.orientation.w": expected.pose.orientation.w}
    assert oct(target.stat().st_mode & 0o777) != oct(0o600)  # not mkstemp's private mode


def test_uninstalled_type_of_another_tools_bag(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    probe_bag = write_probe_bag(tmp_path / "probe")
    assert main(["bag", "export", str(probe_bag), "--topic", "/probe", "--format",
                 "jsonl"]) == 0
    out, err = capsys.readouterr()
    rows = [json.loads(line) for line in out.splitlines()]
    assert [{k: v for k, v in r.items() if k not in ("log_time", "publish_time")}
            for r in rows] == [probe_data(i) for i in range(5)]
    assert "decoded with the bag's schema" in err


@pytest.mark.parametrize("case", ["missing", "truncated", "corrupt", "zero", "no_metadata",
                                  "bad_yaml", "listed_missing", "corrupt_in_dir"])
def test_unreadable_bag_is_one_line_exit_1(bag: Path, tmp_path: Path, case: str,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    path = _bad_inputs(bag, tmp_path)[case]
    assert main(["bag", "export", str(path), "--topic", "/header"]) == 1
    one_line_error(capsys)


@pytest.mark.parametrize(("argv", "message"), [
    (["--topic", "/nope"], "topic /nope is not in"),
    (["--topic", "/pose", "--field", "pose.nope"], "geometry_msgs/msg/Pose has no field 'nope'"),
    (["--topic", "/header", "--field", "frame_id.x"], "'frame_id' is string, which has no"),
    (["--topic", "/diagnostics"], "a sequence changed length"),
])
def test_errors_are_one_line_and_leave_no_file(bag: Path, tmp_path: Path, argv: list[str],
                                               message: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "out.csv"
    assert main(["bag", "export", str(bag), *argv, "-o", str(target)]) == 1
    assert message in one_line_error(capsys)
    assert list(tmp_path.iterdir()) == []


def test_unknown_format_is_a_usage_error(bag: Path) -> None:
    with pytest.raises(SystemExit) as raised:
        main(["bag", "export", str(bag), "--topic", "/header", "--format", "xml"])
    assert raised.value.code == 2


@pytest.mark.parametrize("target", ["run_0.mcap", "metadata.yaml", "new.csv", "."])
def test_export_into_the_bag_is_refused_and_the_bag_unchanged(
        tmp_path: Path, target: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Before: `-o BAG/run_0.mcap` replaced the recording with CSV, exit 0."""
    bag = write_sample_bag(tmp_path / "run", 40)
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    for source in (bag, bag / "run_0.mcap"):
        assert main(["bag", "export", str(source), "--topic", "/header",
                     "-o", str(bag / target)]) == 1
        assert "would write into the input bag" in one_line_error(capsys)
    link = tmp_path / "link.csv"
    link.hardlink_to(bag / "metadata.yaml")  # another name for a file of the bag
    assert main(["bag", "export", str(bag), "--topic", "/header", "-o", str(link)]) == 1
    one_line_error(capsys)
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before


def test_a_terminal_sees_a_progress_bar_a_pipe_does_not(bag: Path, tmp_path: Path) -> None:
    """Before: a long export was silent until its last line."""
    import subprocess
    import sys

    from tests.harness import on_a_terminal

    argv = [sys.executable, "-m", "pronk_ros.cli", "bag", "export", str(bag), "--topic",
            "/header", "-o"]
    code, seen = on_a_terminal([*argv, str(tmp_path / "out.csv")])
    assert code == 0
    assert b"/header:" in seen and b"%|" in seen, seen  # tqdm's bar, on the terminal only
    piped = subprocess.run([*argv, str(tmp_path / "again.csv")], capture_output=True,
                           text=True, timeout=120)
    assert piped.stderr.count("\n") == 1 and "%|" not in piped.stderr, piped.stderr
