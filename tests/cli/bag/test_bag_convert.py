"""`pronk bag convert` through the CLI: the summary line, exact times on the command line, a
bag from another tool, one-line errors with exit 1 and usage errors with exit 2."""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import pytest

from pronk_ros.bag.reader import read_bag_summary, read_messages
from pronk_ros.cli import main
from pronk_ros.cli.bag.convert import seconds_ns
from tests.bag.bag_samples import T0_NS, read_anyreader, receive_time, write_sample_bag
from tests.bag.test_export import write_probe_bag

COUNT = 120


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_sample_bag(tmp_path_factory.mktemp("convert_cli") / "run", COUNT,
                            custom_data={"pronk.scenario": "nominal"})


def test_convert_prints_one_line(bag: Path, tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    out_bag = tmp_path / "out"
    argv = ["bag", "convert", str(bag), "-o", str(out_bag), "--compression", "zstd",
            "--topics", "/pose", "/clock", "-x", "clock", "--start-offset", "0.010",
            "--duration", "0.039", "--max-bag-duration", "0.01"]
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert err == ""
    # Messages 10..49 are in the window; /pose is every 4th from 1: 13, 17, ..., 49.
    assert out == (f"pronk bag convert: wrote 10 messages on 1 topic to {out_bag} in 4 files "
                   f"(zstd, log time 1700000000.010000000 to 1700000000.049000000)\n")
    summary = read_bag_summary(out_bag)
    assert summary.compressions == ("zstd",) and summary.warnings == ()
    assert summary.metadata.custom_data == {"pronk.scenario": "nominal"}
    assert [m.log_time_ns for m in read_messages(out_bag)] == [receive_time(i)
                                                               for i in range(13, 50, 4)]


def test_absolute_times_are_exact_to_the_ns(bag: Path, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    assert seconds_ns("1700000000.000000001") == T0_NS + 1  # a float would lose the 1
    assert seconds_ns(" 2.5") == 2_500_000_000 and seconds_ns("1e-9") == 1
    start, end = receive_time(20), receive_time(29)
    assert main(["bag", "convert", str(bag), "-o", str(tmp_path / "out"),
                 "--start", f"{start // 10**9}.{start % 10**9:09d}",
                 "--end", f"{end // 10**9}.{end % 10**9 + 1:09d}"]) == 0
    assert "wrote 10 messages on 4 topics" in capsys.readouterr().out
    for text in ("abc", "-1", "nan", "inf"):
        with pytest.raises(argparse.ArgumentTypeError):
            seconds_ns(text)


def test_bag_from_another_tool(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    probe = write_probe_bag(tmp_path / "probe")
    assert main(["bag", "convert", str(probe), "-o", str(tmp_path / "out"),
                 "--compression", "lz4"]) == 0
    assert "wrote 10 messages on 2 topics" in capsys.readouterr().out
    assert Counter(d.topic for d in read_anyreader(tmp_path / "out")) == {"/chatter": 5,
                                                                          "/probe": 5}


def _bad_input(bag: Path, root: Path, case: str) -> list[str]:
    out = str(root / "out")
    if case == "missing":
        return [str(root / "missing"), "-o", out]
    if case == "corrupt":
        (root / "corrupt.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\xff" * 64)
        return [str(root / "corrupt.mcap"), "-o", out]
    if case == "truncated":
        data = (bag / "run_0.mcap").read_bytes()
        (root / "truncated.mcap").write_bytes(data[:len(data) // 2])
        return [str(root / "truncated.mcap"), "-o", out]
    if case == "existing":
        (root / "out").mkdir()
        (root / "out" / "keep").write_text("mine")
        return [str(bag), "-o", out]
    if case == "existing_file":
        (root / "out").write_text("mine")
        return [str(bag), "-o", out]
    return {"unknown_topic": [str(bag), "-o", out, "--topics", "/nope"],
            "bad_regex": [str(bag), "-o", out, "-x", "("],
            "end_before_start": [str(bag), "-o", out, "--start", "5", "--end", "4"],
            "zero_duration": [str(bag), "-o", out, "--duration", "0"]}[case]


@pytest.mark.parametrize(("case", "says"), [
    ("missing", "does not exist"), ("corrupt", "no valid footer"),
    ("truncated", "pronk bag recover"),
    ("existing", "already exists"), ("existing_file", "already exists"),
    ("unknown_topic", "unknown topic: /nope"), ("bad_regex", "invalid exclude regex"),
    ("end_before_start", "before the start"), ("zero_duration", "duration must be > 0"),
])
def test_bad_input_is_one_line_exit_1(bag: Path, tmp_path: Path, case: str, says: str,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    argv = _bad_input(bag, tmp_path, case)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["bag", "convert", *argv]) == 1
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("pronk bag")
    assert says in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing left behind


@pytest.mark.parametrize("extra", [
    [], ["-o", "x", "--start", "1", "--start-offset", "1"],
    ["-o", "x", "--end", "1", "--duration", "1"], ["-o", "x", "--start", "abc"],
    ["-o", "x", "--max-bag-size", "-1"], ["-o", "x", "--compression", "bz2"],
])
def test_usage_errors_exit_2(bag: Path, extra: list[str],
                             capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["bag", "convert", str(bag), *extra])
    assert exit_info.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


def test_ros2s_input_flag_and_refused_spellings(bag: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """ros2 bag convert -i IN -o OPTIONS.yaml: -i is the bag; merging several bags and an
    output-options YAML are refused with the reason (before: the top-level usage)."""
    assert main(["bag", "convert", "-i", str(bag), "-o", str(tmp_path / "out"), "-b",
                 "100000"]) == 0
    assert read_bag_summary(tmp_path / "out").metadata.custom_data == {"pronk.scenario":
                                                                       "nominal"}
    capsys.readouterr()
    options = tmp_path / "out.yaml"
    options.write_text("output_bags:\n- uri: x\n")
    for argv, says in ((["-i", str(bag), "-i", str(bag), "-o", str(tmp_path / "two")],
                        "merging several bags is not supported"),
                       (["-i", str(bag), "-o", str(options)], "output-options YAML is not read"),
                       (["-o", str(tmp_path / "none")], "give one bag")):
        assert main(["bag", "convert", *argv]) == 2
        err = capsys.readouterr().err
        assert err.startswith("pronk bag convert: error: ") and says in err, err
        assert err.count("\n") == 1
    assert options.read_text() == "output_bags:\n- uri: x\n"


def test_a_terminal_sees_a_progress_bar(bag: Path, tmp_path: Path) -> None:
    """Before: a long convert was silent until its last line."""
    import sys

    from tests.harness import on_a_terminal

    code, seen = on_a_terminal([sys.executable, "-m", "pronk_ros.cli", "bag", "convert",
                                str(bag), "-o", str(tmp_path / "out")])
    assert code == 0, seen
    assert b"pronk bag convert:" in seen and b"%|" in seen, seen
    assert read_bag_summary(tmp_path / "out").message_count == COUNT
