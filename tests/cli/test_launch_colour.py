"""pronk launch colours its prefixes on a terminal, and never when NO_COLOR is set."""

from __future__ import annotations

import fcntl
import os
import struct
import subprocess
import sys
import termios

import pytest

from pronk_ros.ros.environment import ros_environment

pytestmark = pytest.mark.ros


def launch_on_a_terminal(ros_domain: int, **extra: str) -> bytes:
    """What a two-stride SLIP launch prints on a terminal (a pty) with ``extra`` set."""
    leader, follower = os.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
    env = {k: v for k, v in ros_environment(domain_id=ros_domain).items() if k != "NO_COLOR"}
    process = subprocess.Popen(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--param", "pronk_sim:plant:=slip",
         "--strides", "2", "--no-record", "--domain-id", str(ros_domain)],
        env={**env, **extra}, stdout=follower, stderr=follower)
    os.close(follower)
    seen = b""
    try:
        while True:  # read as it comes (a full terminal buffer would block the launch)
            try:
                chunk = os.read(leader, 65536)
            except OSError:  # EIO: every writer has closed the terminal
                break
            if not chunk:
                break
            seen += chunk
        assert process.wait(timeout=180) == 0, seen.decode(errors="replace")
    finally:
        os.close(leader)
        if process.poll() is None:
            process.kill()
    return seen


def test_no_color_turns_the_colours_off(ros_domain: int) -> None:
    assert b"\033[" in launch_on_a_terminal(ros_domain)
    plain = launch_on_a_terminal(ros_domain, NO_COLOR="1")
    assert b"\033[" not in plain and b"[pronk_sim]" in plain
