"""`pronk bag play` through the CLI: one-line errors for bad bags and options, a bag written by
another tool (rosbags) with an uninstalled type, and the space key on a terminal."""

from __future__ import annotations

import os
import subprocess
import sys
import termios
import threading
import time
from pathlib import Path

import pytest
from std_msgs.msg import String

from pronk_ros.cli import main
from pronk_ros.ros.environment import ros_environment
from tests.bag.bag_samples import write_sample_bag
from tests.bag.test_export import write_probe_bag
from tests.cli.bag.test_bag_info import _bad_inputs
from tests.ros.test_player_node import VOLATILE_READER, resume_once_discovered


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_sample_bag(tmp_path_factory.mktemp("play") / "run", 40)


def one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("pronk bag"), err
    assert "Traceback" not in err and "error:" in err
    return err


@pytest.mark.parametrize("case", ["missing", "truncated", "corrupt", "zero", "no_metadata",
                                  "bad_yaml", "listed_missing", "corrupt_in_dir"])
def test_unreadable_bag_is_one_line_exit_1(bag: Path, tmp_path: Path, case: str,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "play", str(_bad_inputs(bag, tmp_path)[case])]) == 1
    one_line_error(capsys)


@pytest.mark.parametrize(("argv", "message"), [
    (["--topics", "/pose", "/nope"], "unknown topic in --topics: /nope (the bag has /header, "),
    (["--remap", "/nope:=/x"], "unknown topic in --remap: /nope"),
    (["--remap", "/pose"], "remap '/pose' must look like /old:=/new"),
    (["--exclude", "("], "invalid --exclude regex '('"),
    (["--exclude", "."], "nothing to play"),
    (["--rate", "inf"], "rate must be a finite number > 0"),
    (["-e", "^/nothing"], "-e '^/nothing': no topic of"),
    (["--playback-until-nsec", "1"], "--playback-until-*: that time is not after the start"),
])
def test_option_errors_are_one_line_exit_1(bag: Path, argv: list[str], message: str,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "play", str(bag), *argv]) == 1
    assert message in one_line_error(capsys)


@pytest.mark.parametrize("domain", ["300", "abc"])
def test_invalid_domain_is_one_line_exit_1(bag: Path, domain: str,
                                           monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("ROS_DOMAIN_ID", domain)
    assert main(["bag", "play", str(bag)]) == 1
    assert "ROS_DOMAIN_ID must be an integer in [0, 232]" in one_line_error(capsys)


@pytest.mark.parametrize("argv", [["--rate", "0"], ["--rate", "x"], ["--read-ahead", "0"],
                                  ["--start-offset", "-1"], ["--clock", "0"]])
def test_usage_errors_exit_2(bag: Path, argv: list[str]) -> None:
    with pytest.raises(SystemExit) as raised:
        main(["bag", "play", str(bag), *argv])
    assert raised.value.code == 2


@pytest.mark.ros
def test_bag_from_another_tool_plays_installed_types_and_skips_the_rest(
        tmp_path: Path, ros_processes, collector_factory,
        capsys: pytest.CaptureFixture[str]) -> None:
    probe_bag = write_probe_bag(tmp_path / "probe")
    assert main(["bag", "info", str(probe_bag)]) == 0
    info = capsys.readouterr().out
    assert "Topic: /chatter | Type: std_msgs/msg/String | Count: 5" in info
    assert "Topic: /probe | Type: acme_msgs/msg/Probe | Count: 5" in info
    topic = "/player_rosbags_test/chatter"
    # No recorded QoS (rosbags writes none): played reliable and volatile.
    collector = collector_factory({topic: String}, VOLATILE_READER)
    player = ros_processes.start_module("player", "pronk_ros.cli", "bag", "play",
                                        str(probe_bag), "--start-paused",
                                        "--remap", f"/chatter:={topic}")
    resume_once_discovered(collector, player, [topic])
    assert player.wait(60) == 0, player.output
    assert collector.wait_for(topic, 5, timeout=20), player.output
    assert collector.messages[topic] == [String(data=f"hello {i}") for i in range(5)]
    assert ("warning: not playing /probe: type acme_msgs/msg/Probe is not installed"
            in player.output)
    assert "played 5 messages on 1 topic" in player.output


@pytest.mark.ros
def test_arrow_keys_set_the_rate_space_resumes_and_the_terminal_is_restored(
        bag: Path, ros_domain: int) -> None:
    """ros2 bag play's keys: up/down arrows rate x1.1/x0.9, space toggles the pause."""
    master, slave = os.openpty()
    before = termios.tcgetattr(slave)
    player = subprocess.Popen(
        [sys.executable, "-m", "pronk_ros.cli", "bag", "play", str(bag), "--start-paused",
         "--topics", "/header", "--remap", "/header:=/player_keyboard_test/header"],
        stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env=ros_environment(domain_id=ros_domain))
    lines: list[str] = []
    assert player.stdout is not None
    reader = threading.Thread(target=lambda: lines.extend(player.stdout), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 30
        while not any("space pauses" in line for line in lines):
            assert time.monotonic() < deadline and player.poll() is None, "".join(lines)
            time.sleep(0.05)
        os.write(master, b"\x1b[A\x1b[A\x1b[B ")  # up, up, down, space
        assert player.wait(30) == 0, "".join(lines)
    finally:
        if player.poll() is None:
            player.kill()
        reader.join(timeout=5)
        after = termios.tcgetattr(slave)
        os.close(master)
        os.close(slave)
    output = "".join(lines)
    assert "resumed at bag time" in output and "played 10 messages on 1 topic" in output
    rates = [line.split()[-1] for line in output.splitlines() if ": rate " in line]
    assert rates == ["1.1", "1.21", "1.09"], output
    assert after[3] == before[3], "the terminal's local modes (echo, canonical) not restored"


def parsed_options(bag: Path, *argv: str):
    import argparse

    from pronk_ros.cli.bag.play import add_arguments, playback_options

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return playback_options(parser.parse_args([str(bag), *argv]))


def test_ros2s_regex_exclude_topics_and_playback_until(bag: Path) -> None:
    """Before: -e, --exclude-topics and --playback-until-sec/-nsec were refused."""
    from pronk_ros.bag.reader import read_bag_summary

    names = [t.metadata.name for t in read_bag_summary(bag).topics]
    options = parsed_options(bag, "-e", "^/p", "--topics", "/clock")
    assert set(options.topics) == {"/clock", *(n for n in names if n.startswith("/p"))}
    options = parsed_options(bag, "--exclude-topics", "/clock", "/pose", "-x", "head")
    import re

    assert [n for n in names if not re.search(options.exclude, n)] == [
        n for n in names if n not in ("/clock", "/pose") and "head" not in n]
    start = min(f.start_ns for f in read_bag_summary(bag).files)
    until = parsed_options(bag, "--playback-until-nsec", str(start + 250_000_000),
                           "--start-offset", "0.05")
    assert until.playback_duration_s == pytest.approx(0.2)
    both = parsed_options(bag, "--playback-until-sec", f"{(start + 10**9) / 1e9:.9f}",
                          "--playback-duration", "0.1")
    assert both.playback_duration_s == pytest.approx(0.1)


def test_ros2_flags_without_meaning_here_are_refused(bag: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "play", str(bag), "--qos-profile-overrides-path", "q.yaml"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pronk bag play: error: --qos-profile-overrides-path: not supported: ")
