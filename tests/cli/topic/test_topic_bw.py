"""pronk topic bw: statistics and report format, then live bandwidths of `pronk topic pub`."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from pronk_ros.cli import main
from pronk_ros.cli.topic.bw import BandwidthStatistics, bandwidth_statistics
from pronk_ros.cli.topic.stream import Arrivals
from tests.cli.topic.topic_cli import DEADLINE, one_error_line, run_cli

PRONK = str(Path(sys.executable).with_name("pronk"))
REPORT = re.compile(r"(?P<bw>\S+) (?P<unit>B|KB|MB)/s from (?P<n>\d+) messages\n"
                    r"\tMessage size mean: (?P<mean>\S+ \w+) min: (?P<min>\S+ \w+) "
                    r"max: (?P<max>\S+ \w+)")
UNIT = {"B": 1.0, "KB": 1e3, "MB": 1e6}


def string_size(length: int) -> int:
    """Serialized length of a std_msgs/String of ``length`` characters, asserted by hand:
    CDR encapsulation (4), string length (4), the characters and their terminating NUL."""
    size = 4 + 4 + length + 1
    assert len(serialize_message(String(data="x" * length))) == size
    return size


def test_a_steady_stream_reads_size_times_rate() -> None:
    stamps = [3_000_000_000 + 10_000_000 * k for k in range(101)]  # 100 Hz for 1 s
    stats = bandwidth_statistics(stamps, [1032] * 101)
    assert stats == BandwidthStatistics(bytes_per_second=pytest.approx(103_200.0, rel=1e-12),
                                        mean_size=1032.0, min_size=1032, max_size=1032,
                                        window=101)
    assert stats.describe() == ("103.20 KB/s from 101 messages\n"
                                "\tMessage size mean: 1.03 KB min: 1.03 KB max: 1.03 KB")


def test_sizes_follow_their_arrival_order() -> None:
    # Out of order: the first arrival (size 10) opens the span and is not counted in it.
    stats = bandwidth_statistics([2_000_000_000, 0, 1_000_000_000], [30, 10, 20])
    assert stats.bytes_per_second == pytest.approx(25.0)
    assert (stats.mean_size, stats.min_size, stats.max_size, stats.window) == (20.0, 10, 30, 3)
    assert stats.describe() == ("25 B/s from 3 messages\n"
                                "\tMessage size mean: 20 B min: 10 B max: 30 B")


@pytest.mark.parametrize(("rate", "text"), [
    (999.4, "999 B/s from 2 messages\n\tMessage size mean: 500 B min: 400 B max: 600 B"),
    (1000.0, "1.00 KB/s from 2 messages\n\tMessage size mean: 0.50 KB min: 0.40 KB "
             "max: 0.60 KB"),
    (2.5e6, "2.50 MB/s from 2 messages\n\tMessage size mean: 0.00 MB min: 0.00 MB "
            "max: 0.00 MB"),
])
def test_every_value_is_printed_in_the_bandwidth_unit(rate: float, text: str) -> None:
    assert BandwidthStatistics(rate, 500.0, 400, 600, 2).describe() == text


@pytest.mark.parametrize("count", [0, 1])
def test_bandwidth_needs_two_arrivals(count: int) -> None:
    assert bandwidth_statistics([5] * count, [8] * count) is None


def test_arrivals_keep_sizes_with_their_stamps() -> None:
    arrivals = Arrivals(window=2)
    arrivals.add(100, 0, 8)
    arrivals.add(200, 50, 9)  # published before the first delivery: backlog, left out
    arrivals.add(300, 250, 10)
    arrivals.add(400, 350, 11)
    assert (list(arrivals.stamps), list(arrivals.sizes)) == ([300, 400], [10, 11])


@pytest.mark.parametrize("argv", [["topic", "bw"], ["topic", "bw", "/x", "--window", "0"],
                                  ["topic", "bw", "/x", "--duration", "-1"]])
def test_usage_errors_exit_2(argv: list[str], capsys) -> None:
    with pytest.raises(SystemExit) as caught:
        main(argv)
    assert caught.value.code == 2
    assert "usage: pronk topic bw" in capsys.readouterr().err


@pytest.mark.ros
@pytest.mark.parametrize(("length", "rate"), [(71, 10.0), (1023, 100.0)])
def test_bw_of_a_publisher_of_known_size_and_rate(length: int, rate: float, ros_processes,
                                                  capfd) -> None:
    size = string_size(length)
    ros_processes.start("pub", [PRONK, "topic", "pub", "/pronk/test_bw", "std_msgs/msg/String",
                                f"{{data: {'x' * length}}}", "-r", str(rate), "-p", "0"])
    code, out, err = run_cli(capfd, "bw", "/pronk/test_bw", "--window", "1000", "--duration",
                             "5", "--spin-time", DEADLINE)
    assert code == 0, err
    assert out.startswith("Subscribed to [/pronk/test_bw]\n")
    final = REPORT.fullmatch("\n".join(out.strip().splitlines()[-2:]))
    assert final, out
    measured = float(final["bw"]) * UNIT[final["unit"]]
    print(f"{size} B at {rate} Hz: expected {size * rate} B/s, measured {measured} B/s over "
          f"{final['n']} messages")
    assert int(final["n"]) >= 3 * rate, out  # at least 3 of the 5 s
    assert measured == pytest.approx(size * rate, rel=0.03), out
    exact = f"{size / UNIT[final['unit']]:.{0 if final['unit'] == 'B' else 2}f} {final['unit']}"
    assert (final["mean"], final["min"], final["max"]) == (exact, exact, exact), out
    assert final["unit"] == ("B" if size * rate < 1000 else "KB")


@pytest.mark.ros
def test_bw_of_a_silent_topic_fails_with_one_line(ros_processes, capfd) -> None:
    # One message at once (before bw subscribes, or the only one it gets), the next in 100 s.
    pub = ros_processes.start("pub", [PRONK, "topic", "pub", "/pronk/test_bw_silent",
                                      "std_msgs/msg/String", "{data: x}", "-r", "0.01"])
    assert pub.wait_for_output("publishing #1", timeout=30), pub.output
    code, out, err = run_cli(capfd, "bw", "/pronk/test_bw_silent", "--duration", "1",
                             "--spin-time", DEADLINE)
    assert code == 1 and out == "Subscribed to [/pronk/test_bw_silent]\n"
    assert re.fullmatch(r"pronk topic: error: fewer than two messages on "
                        r"/pronk/test_bw_silent in 1\.\d s", one_error_line(err))


@pytest.mark.ros
def test_bw_of_a_missing_topic_fails_with_one_line(ros_domain, capfd) -> None:
    code, out, err = run_cli(capfd, "bw", "/pronk/missing", "--spin-time", "0.5")
    assert code == 1 and out == ""
    assert one_error_line(err) == ("pronk topic: error: topic '/pronk/missing' does not exist "
                                   "(not in the graph after 0.5 s)")


@pytest.mark.ros
def test_bw_ends_cleanly_on_ctrl_c_with_a_final_report(ros_processes) -> None:
    pub = ros_processes.start("pub", [PRONK, "topic", "pub", "/pronk/test_bw_stop",
                                      "std_msgs/msg/String", "{data: abc}", "-r", "20"])
    bw = ros_processes.start("bw", [PRONK, "topic", "bw", "/pronk/test_bw_stop",
                                    "--spin-time", DEADLINE])
    assert bw.wait_for_output(" B/s from ", timeout=30), bw.output
    for process in (bw, pub):
        report = process.stop()
        assert report.clean and report.signals == ("SIGINT",), (report.describe(),
                                                                process.output)
    assert REPORT.fullmatch("\n".join(bw.output.splitlines()[-2:])), bw.output
    assert bw.output.splitlines()[-1].endswith(
        f"mean: {string_size(3)} B min: {string_size(3)} B max: {string_size(3)} B")
