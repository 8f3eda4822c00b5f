"""Every third-party package pronk_ros imports is a declared runtime dependency.

Each top-level import (ast, lazy ones included) of every module under pronk_ros/ must come from
a distribution named in [project.dependencies] of pyproject.toml, or from the ROS 2 meta
package of the message packages (ros-jazzy-common-interfaces) declared there; a ROS wheel
``ros-X`` counts as declared through its ``ros-jazzy-X`` wrapper. pronk_msgs (msgs_schema/)
and tf2_msgs (interfaces/tf2_msgs/: no Jazzy wheel exists) are built by scripts/setup.sh.
"""

from __future__ import annotations

import ast
import importlib.metadata
import re
import sys
import tomllib
from pathlib import Path

import pronk_ros

ROOT = Path(pronk_ros.__file__).parent
BUILT_HERE = {"pronk_msgs", "tf2_msgs"}
MESSAGE_META = "ros-jazzy-common-interfaces"


def canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def requirement_name(requirement: str) -> str:
    return canonical(re.split(r"[\s<>=!~;\[(]", requirement, maxsplit=1)[0])


def declared() -> set[str]:
    project = tomllib.loads((ROOT.parent / "pyproject.toml").read_text())["project"]
    return {requirement_name(r) for r in project["dependencies"]}


def closure(distribution: str) -> set[str]:
    """The distribution and everything it requires (no extras), as installed."""
    seen: set[str] = set()
    todo = [distribution]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        try:
            requires = importlib.metadata.requires(name) or []
        except importlib.metadata.PackageNotFoundError:
            continue
        todo += [requirement_name(r) for r in requires if "extra ==" not in r]
    return seen


def third_party_imports() -> dict[str, str]:
    """Top-level third-party module -> the first file importing it."""
    found: dict[str, str] = {}
    for path in sorted(ROOT.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top not in sys.stdlib_module_names and top != "pronk_ros":
                    found.setdefault(top, str(path.relative_to(ROOT.parent)))
    return found


def test_every_imported_package_is_a_declared_dependency() -> None:
    wanted = declared()
    messages = closure(MESSAGE_META) if MESSAGE_META in wanted else set()
    providers = importlib.metadata.packages_distributions()
    undeclared = []
    for module, where in sorted(third_party_imports().items()):
        if module in BUILT_HERE:
            continue
        # Not installed here (a partial set-up): the declared name must then start with it.
        dists = ({canonical(d) for d in providers.get(module, [])}
                 or {d for d in wanted if d.startswith(canonical(module))})
        ros = {f"ros-jazzy-{d.removeprefix('ros-')}" for d in dists if d.startswith("ros-")}
        if not (dists | ros) & (wanted | messages):
            undeclared.append(f"{module} (imported by {where}; from {sorted(dists)})")
    assert undeclared == [], "declare in [project.dependencies]: " + "; ".join(undeclared)
