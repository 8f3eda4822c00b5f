"""tests/core needs no ROS wheel and tests/bag no ROS graph: both collect under tests.ros_free.

Collecting imports every test module and conftest of the selection, the library modules they
import and the fixtures' definitions, so an import of ROS creeping into one of them fails here.
The full runs are ``pytest -p tests.ros_free tests/core`` and
``pytest -p tests.ros_free --ros-free=graph tests/core tests/bag``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(("mode", "paths"), [("wheels", ["tests/core"]),
                                             ("graph", ["tests/core", "tests/bag"])])
def test_collects_without_ros(mode: str, paths: list[str]) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "tests.ros_free", f"--ros-free={mode}",
         "--collect-only", "-q", "-p", "no:cacheprovider", *paths],
        cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert " collected" in result.stdout or "tests collected" in result.stdout, result.stdout


def test_the_plugin_refuses_ros() -> None:
    code = ("import sys\n"
            "from tests import ros_free\n"
            "sys.meta_path.insert(0, ros_free.RefuseImports(ros_free.is_ros, 'test'))\n"
            "for name in ('rclpy', 'pronk_msgs.msg', 'std_msgs.msg', 'rosidl_parser',\n"
            "             'domain_coordinator'):\n"
            "    try:\n"
            "        __import__(name)\n"
            "    except ModuleNotFoundError:\n"
            "        continue\n"
            "    sys.exit(f'{name} imported')\n"
            "import pronk_ros.core.closed_loop, pronk_ros.bag.writer\n")
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
