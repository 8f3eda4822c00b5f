"""A launch after set-up compiles no numba kernel: every kernel it loads was compiled by
scripts/setup.sh's warm-up (before: a fresh clone's first launch sat ~90 s compiling)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from pronk_ros.ros.environment import ros_environment

pytestmark = pytest.mark.ros
#: Written by scripts/setup.sh once its warm-up has compiled the kernels.
STAMP = Path(sys.prefix) / ".pronk_kernels"


def test_a_launch_loads_only_kernels_the_set_up_compiled(ros_domain: int) -> None:
    """Order-proof: a kernel the warm-up missed but an earlier test compiled is newer than the
    stamp. NUMBA_DEBUG_CACHE makes numba name every cache file it loads or saves."""
    assert STAMP.is_file(), "run ./scripts/setup.sh: it compiles the kernels"
    env = {**ros_environment(domain_id=ros_domain), "NUMBA_DEBUG_CACHE": "1"}
    done = subprocess.run(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--strides", "2", "--no-record",
         "--no-robot-view", "--no-colour", "--domain-id", str(ros_domain)],
        env=env, capture_output=True, text=True, timeout=300)
    output = done.stdout + done.stderr  # how the run went is other tests' concern
    assert "[cache] data saved" not in output, f"a kernel was compiled: {output}"
    loaded = {Path(p) for p in re.findall(r"\[cache\] data loaded from '([^']+)'", output)}
    for node in ("pronk_sim", "pronk_controller"):  # the adapter has no kernel
        assert re.search(rf"^\[{node}\] \[cache\] data loaded", output, re.MULTILINE), output
    newer = sorted(p.name for p in loaded if p.stat().st_mtime > STAMP.stat().st_mtime)
    assert not newer, f"compiled after set-up, not by its warm-up: {newer}"
