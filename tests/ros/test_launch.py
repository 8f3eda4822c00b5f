"""The launcher: respawn on request, Ctrl-C stops everything, no orphans, a summary."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest

from pronk_ros.ros.environment import ros_environment
from pronk_ros.ros.launch import format_value, parse_overrides

pytestmark = pytest.mark.ros


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def start_launcher(ros_domain: int, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--param", "pronk_sim:plant:=slip",
         "--no-colour", "--no-record", "--domain-id", str(ros_domain), *args],
        env=ros_environment(domain_id=ros_domain), stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)


def read_until(process: subprocess.Popen, pattern: str, lines: list[str],
               timeout: float = 60.0) -> re.Match:
    deadline = time.monotonic() + timeout
    assert process.stdout is not None
    for line in process.stdout:
        lines.append(line)
        match = re.search(pattern, line)
        if match:
            return match
        if time.monotonic() > deadline:
            break
    raise AssertionError(f"{pattern!r} never appeared:\n" + "".join(lines))


def test_ctrl_c_stops_every_node_and_leaves_no_orphans(ros_domain) -> None:
    launcher = start_launcher(ros_domain, "--mode", "realtime", "--strides", "5000")
    lines: list[str] = []
    started = read_until(launcher, r"started (.*)", lines)
    pids = [int(p) for p in re.findall(r"pid (\d+)", started.group(1))]
    assert len(pids) == 3
    read_until(launcher, r"plant, scenario", lines)
    launcher.send_signal(signal.SIGINT)
    rest, _ = launcher.communicate(timeout=60)
    output = "".join(lines) + rest
    assert launcher.returncode == 1, output  # interrupted runs are not successful
    assert "=== pronk launch" in output and "strides:" in output
    deadline = time.monotonic() + 10
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(p) for p in pids), output
    assert len(re.findall(r"returncode 0 \(SIGINT\)", output)) == 3, output


def test_a_respawned_adapter_comes_back(ros_domain) -> None:
    launcher = start_launcher(ros_domain, "--mode", "realtime", "--rate-factor", "4",
                              "--strides", "300", "--respawn", "pronk_adapter",
                              "--respawn-delay", "0.2",
                              "--param", "pronk_sim:on_fall:=reset")
    lines: list[str] = []
    started = read_until(launcher, r"pronk_adapter \(pid (\d+)\)", lines)
    read_until(launcher, r"plant, scenario", lines)
    time.sleep(1.0)
    os.kill(int(started.group(1)), signal.SIGKILL)
    respawned = read_until(launcher, r"respawned pronk_adapter \(pid (\d+)", lines)
    assert alive(int(respawned.group(1)))
    rest, _ = launcher.communicate(timeout=120)
    output = "".join(lines) + rest
    assert "respawns:         1" in output, output
    assert launcher.returncode == 0, output
    assert "pronk_sim: 300 strides" in output, output


def test_override_parsing_and_parameter_spelling() -> None:
    assert parse_overrides(["pronk_adapter:gain:=0.8", "pronk_sim:plant:=slip"]) == {
        "pronk_adapter": {"gain": 0.8}, "pronk_sim": {"plant": "slip"}}
    with pytest.raises(ValueError, match="NODE:NAME:=VALUE"):
        parse_overrides(["gain:=0.8"])
    assert format_value(True) == "true" and format_value(0.1 + 0.2) == "0.30000000000000004"
