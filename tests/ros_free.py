"""A pytest plugin that runs tests as if ROS 2 were absent, to show they do not need it.

  pytest -p tests.ros_free tests/core                       # no ROS wheel can be imported
  pytest -p tests.ros_free --ros-free=graph tests/core tests/bag   # no ROS graph can start

``wheels`` (default) makes rclpy, rosidl, the message packages and domain_coordinator
unimportable. ``graph`` keeps rclpy importable (tests/bag serialises real messages with it as
an independent reference) but refuses to start a ROS context (rclpy.init) or reserve a ROS
domain (`reserved_domain`, domain_coordinator), so no DDS participant and no node process can
start.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import pytest

#: Top-level import names of the ROS 2 wheels (prefixes; "_msgs" and "_interfaces" suffixes).
ROS_PREFIXES = ("rclpy", "rpyutils", "rosidl", "rmw", "rcl_", "domain_coordinator",
                "pronk_msgs", "type_description_interfaces")
ROS_SUFFIXES = ("_msgs", "_interfaces")


def is_ros(name: str) -> bool:
    top = name.split(".")[0]
    return top.startswith(ROS_PREFIXES) or top.endswith(ROS_SUFFIXES)


class RefuseImports(importlib.abc.MetaPathFinder):
    """Makes the modules ``refused`` says yes to unimportable (ModuleNotFoundError)."""

    def __init__(self, refused: Any, why: str) -> None:
        self.refused, self.why = refused, why

    def find_spec(self, name: str, path: Sequence[str] | None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        if self.refused(name):
            raise ModuleNotFoundError(f"No module named {name!r} ({self.why})", name=name)
        return None


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--ros-free", choices=("wheels", "graph"), default="wheels",
                     help="tests.ros_free: refuse the ROS wheels (default) or only a ROS graph")


def pytest_configure(config: pytest.Config) -> None:
    mode = config.getoption("--ros-free")
    if mode == "wheels":
        loaded = sorted(m for m in sys.modules if is_ros(m))
        assert not loaded, f"ROS modules imported before the plugin: {loaded}"
        sys.meta_path.insert(0, RefuseImports(is_ros, "refused by tests.ros_free"))
        return
    sys.meta_path.insert(0, RefuseImports(
        lambda name: name.split(".")[0] == "domain_coordinator",
        "refused by tests.ros_free --ros-free=graph"))
    import rclpy

    def refuse(*args: object, **kwargs: object) -> None:
        raise RuntimeError("tests.ros_free --ros-free=graph: a test started a ROS context")

    rclpy.init = refuse
    rclpy.Context.init = refuse  # type: ignore[method-assign]
    from pronk_ros.ros import environment

    environment.reserved_domain = refuse  # type: ignore[assignment]
