"""`pronk bag info` through the CLI: output, and one-line errors with exit 1 on bad input."""

from __future__ import annotations

from pathlib import Path

import pytest

from pronk_ros.cli import main
from tests.bag.bag_samples import write_sample_bag


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_sample_bag(tmp_path_factory.mktemp("cli") / "run", 40)


@pytest.mark.parametrize("target", ["dir", "file"])
def test_info_prints_report(bag: Path, target: str, capsys: pytest.CaptureFixture[str]) -> None:
    path = bag if target == "dir" else bag / "run_0.mcap"
    assert main(["bag", "info", str(path)]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "Messages:          40" in out
    assert "Topic: /clock | Type: rosgraph_msgs/msg/Clock | Count: 10" in out


def test_topic_name_prints_only_the_names(bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """ros2 bag info -t / --topic-name (before: refused)."""
    assert main(["bag", "info", "-t", str(bag)]) == 0
    names = capsys.readouterr().out.splitlines()
    assert "/clock" in names and all(name.startswith("/") for name in names)
    assert len(names) == len(set(names)) > 1


def _bad_inputs(bag: Path, root: Path) -> dict[str, Path]:
    data = (bag / "run_0.mcap").read_bytes()
    cases: dict[str, Path] = {"missing": root / "missing"}
    for name, content in {"truncated": data[:len(data) * 2 // 3], "corrupt": b"\x89MCAP0\r\n" +
                          b"\xff" * 64, "zero": b""}.items():
        cases[name] = root / f"{name}.mcap"
        cases[name].write_bytes(content)
    cases["no_metadata"] = root / "no_metadata"
    cases["no_metadata"].mkdir()
    (cases["no_metadata"] / "no_metadata_0.mcap").write_bytes(data)
    cases["bad_yaml"] = root / "bad_yaml"
    cases["bad_yaml"].mkdir()
    (cases["bad_yaml"] / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  - [")
    cases["listed_missing"] = root / "listed_missing"
    cases["listed_missing"].mkdir()
    (cases["listed_missing"] / "metadata.yaml").write_text((bag / "metadata.yaml").read_text())
    cases["corrupt_in_dir"] = root / "corrupt_in_dir"
    cases["corrupt_in_dir"].mkdir()
    (cases["corrupt_in_dir"] / "metadata.yaml").write_text((bag / "metadata.yaml").read_text())
    (cases["corrupt_in_dir"] / "run_0.mcap").write_bytes(data[:-100])
    return cases


@pytest.mark.parametrize("case", ["missing", "truncated", "corrupt", "zero", "no_metadata",
                                  "bad_yaml", "listed_missing", "corrupt_in_dir"])
def test_bad_input_is_one_line_exit_1(bag: Path, tmp_path: Path, case: str,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    path = _bad_inputs(bag, tmp_path)[case]
    assert main(["bag", "info", str(path)]) == 1
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("pronk bag")
    assert "Traceback" not in err and "error:" in err
