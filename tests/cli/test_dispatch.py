"""The dispatcher builds only the chosen verb's parser, so a graph verb starts without the
numerical stack (numba, scipy, matplotlib) and without rclpy until it runs."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pronk_ros.cli import VERBS, build_parser

HEAVY = ("numba", "scipy", "matplotlib", "rclpy")
PROBE = ("import sys; from pronk_ros.cli import build_parser; build_parser({verb!r}); "
         f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")


@pytest.mark.parametrize("verb", ["param", "node", "service", "interface", "topic"])
def test_building_a_graph_verbs_parser_imports_nothing_heavy(verb: str) -> None:
    done = subprocess.run([sys.executable, "-c", PROBE.format(verb=verb)], capture_output=True,
                          text=True, timeout=120, check=True)
    assert done.stdout.split() == []


def test_the_full_parser_still_knows_every_verb(capsys) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--help"])
    out = capsys.readouterr().out
    assert all(f"    {verb}" in out for verb in VERBS)
