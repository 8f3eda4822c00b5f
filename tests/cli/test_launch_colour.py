"""pronk launch colours its prefixes on a terminal, and never when NO_COLOR is set."""

from __future__ import annotations

import sys

import pytest

from pronk_ros.ros.environment import ros_environment
from tests.harness import on_a_terminal

pytestmark = pytest.mark.ros


def launch_on_a_terminal(ros_domain: int, **extra: str) -> bytes:
    """What a two-stride SLIP launch prints on a terminal with ``extra`` set."""
    env = {k: v for k, v in ros_environment(domain_id=ros_domain).items() if k != "NO_COLOR"}
    code, seen = on_a_terminal(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--param", "pronk_sim:plant:=slip",
         "--strides", "2", "--no-record", "--domain-id", str(ros_domain)], {**env, **extra})
    assert code == 0, seen.decode(errors="replace")
    return seen


def test_no_color_turns_the_colours_off(ros_domain: int) -> None:
    assert b"\033[" in launch_on_a_terminal(ros_domain)
    plain = launch_on_a_terminal(ros_domain, NO_COLOR="1")
    assert b"\033[" not in plain and b"[pronk_sim]" in plain
