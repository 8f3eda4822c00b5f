"""The functional core never imports rclpy (style.md principle 1)."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import pronk_ros.core


def test_importing_every_core_module_does_not_import_rclpy() -> None:
    modules = [info.name for info in pkgutil.walk_packages(pronk_ros.core.__path__,
                                                           "pronk_ros.core.")]
    assert "pronk_ros.core.parameters" in modules
    code = ("import importlib, sys\n"
            f"for name in {modules!r}: importlib.import_module(name)\n"
            "leaked = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rpyutils'))\n"
            "print(leaked); sys.exit(1 if leaked else 0)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
