"""The layers never point up: every module's imports, parsed (ast), against the layer map.

Bottom to top: ``pronk_ros.errors`` (the base exception), ``core`` (pure numpy/scipy physics and
control), ``messages`` (ROS message introspection and conversions), ``bag`` (the rosbag2 MCAP
library: no core, no analysis, no ROS shell), ``sweep`` (the sweep engine and its NetCDF files,
on the core alone), ``analysis`` (figures, reports, the offline
re-check of a recording), ``ros`` (the nodes), ``bench``, and ``cli`` on top. A module may import
its own package and the packages its layer allows, which all lie below it. The core imports no
ROS and no matplotlib; the bag library imports no ROS but rclpy's serialization; a `pronk` verb
imports no other verb. Lazy (function-level) and TYPE_CHECKING imports count like any other.
"""

from __future__ import annotations

import ast
import importlib
import shutil
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest

import pronk_ros

ROOT = Path(pronk_ros.__file__).parent

#: Layers from the bottom up; a top-level module (pronk_ros/errors.py) is a layer of its own.
LAYERS = ("errors", "core", "messages", "bag", "sweep", "analysis", "ros", "bench", "cli")
#: What each layer may import besides itself: only layers below it.
ALLOWED: dict[str, frozenset[str]] = {
    "errors": frozenset(),
    "core": frozenset({"errors"}),
    "messages": frozenset({"errors", "core"}),
    "bag": frozenset({"errors", "messages"}),
    "sweep": frozenset({"errors", "core"}),
    "analysis": frozenset({"errors", "core", "messages", "bag", "sweep"}),
    "ros": frozenset({"errors", "core", "messages", "bag", "sweep", "analysis"}),
    "bench": frozenset({"errors", "core", "messages", "bag", "sweep", "analysis", "ros"}),
    "cli": frozenset({"errors", "core", "messages", "bag", "sweep", "analysis", "ros", "bench"}),
}
#: The ROS 2 wheels: the middleware, the generated message packages and their tools.
ROS = ("rclpy", "rpyutils", "rosidl_", "domain_coordinator", "builtin_interfaces", "_msgs")
#: Third-party packages a layer must not import (prefix matches; "_msgs" any message package).
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "core": (*ROS, "matplotlib", "mcap", "rosbags", "yaml"),
    "bag": (*ROS, "matplotlib"),
    "messages": ("matplotlib",),
    "sweep": (*ROS, "matplotlib"),
}
#: Allowed despite FORBIDDEN: (layer or module, third-party module). Scenario files are YAML,
#: read by the core's scenario module; `bag export` decodes messages of an installed type with
#: rclpy's serialization alone (no context, no graph).
THIRD_PARTY_EXCEPTIONS = frozenset({("pronk_ros.core.scenario", "yaml"),
                                    ("bag", "rclpy.serialization")})

#: Known upward imports, (importing module, imported module or third-party package), each to
#: be removed with its import; the test warns about an entry whose import is gone.
KNOWN_UPWARD: frozenset[tuple[str, str]] = frozenset()


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer_of(module: str) -> str | None:
    """The layer of a pronk_ros module (None: pronk_ros itself or a data package)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def imports(path: Path) -> Iterator[tuple[str, int]]:
    """(imported module, line) for every import statement in the file, relative ones resolved;
    ``from package import name`` yields ``package.name`` when that is a module."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{anchor}.{base}" if base else anchor
            targets = {f"{base}.{alias.name}" if is_module(f"{base}.{alias.name}") else base
                       for alias in node.names}
            for target in sorted(targets):
                yield target, node.lineno


def is_module(name: str) -> bool:
    """True if ``name`` is a module or package of pronk_ros (in the tree under ROOT)."""
    if name.split(".")[0] != "pronk_ros":
        return False
    path = ROOT.joinpath(*name.split(".")[1:])
    return path.with_suffix(".py").is_file() or path.is_dir()


def modules() -> list[Path]:
    return sorted(ROOT.rglob("*.py"))


def violations(known: frozenset[tuple[str, str]] = KNOWN_UPWARD) -> tuple[list[str], set]:
    """Every forbidden import as 'file:line: module imports target (reason)', and the known
    exceptions that were met."""
    found: list[str] = []
    met: set[tuple[str, str]] = set()
    for path in modules():
        importer = module_name(path)
        layer = layer_of(importer)
        if layer is None:
            continue
        for target, line in imports(path):
            reason = None
            if target.split(".")[0] == "pronk_ros":
                other = layer_of(target)
                if other is not None and other != layer and other not in ALLOWED[layer]:
                    reason = f"{layer} may not import {other}"
            elif any(target.split(".")[0].startswith(p) or target.split(".")[0].endswith(p)
                     for p in FORBIDDEN.get(layer, ())):
                if not {(importer, target), (layer, target)} & THIRD_PARTY_EXCEPTIONS:
                    reason = f"{layer} imports no {target.split('.')[0]}"
            if reason is None:
                continue
            if (importer, target) in known:
                met.add((importer, target))
                continue
            found.append(f"{path.relative_to(ROOT.parent)}:{line}: {importer} imports "
                         f"{target} ({reason})")
    return found, met


def test_the_layer_map_points_only_down() -> None:
    assert list(ALLOWED) == list(LAYERS)
    for layer, allowed in ALLOWED.items():
        assert all(LAYERS.index(other) < LAYERS.index(layer) for other in allowed), layer


def test_no_module_imports_a_layer_above_it_or_a_forbidden_package() -> None:
    found, met = violations()
    assert found == [], "\n".join(found)
    stale = sorted(KNOWN_UPWARD - met)
    if stale:  # a warning, not a failure: the move that ends an exception keeps main green
        warnings.warn(f"remove from KNOWN_UPWARD, these imports are gone: {stale}", stacklevel=1)


def test_a_forbidden_import_is_caught(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The check itself can fail: a copy of the tree with matplotlib in the core, core in bag.
    copy = tmp_path / "pronk_ros"
    shutil.copytree(ROOT, copy, ignore=shutil.ignore_patterns("__pycache__"))
    target = copy / "core" / "states.py"
    target.write_text(target.read_text() + "\n\ndef _draw() -> None:\n"
                      "    import matplotlib.pyplot  # noqa: F401\n")
    (copy / "bag" / "writer.py").write_text((copy / "bag" / "writer.py").read_text()
                                            + "\nfrom pronk_ros.core import slip  # noqa\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", copy)
    found, _ = violations()
    assert any("pronk_ros.core.states imports matplotlib.pyplot (core imports no matplotlib)"
               in f for f in found), found
    assert any("pronk_ros.bag.writer imports pronk_ros.core.slip (bag may not import core)"
               in f for f in found), found


def verb_modules() -> set[str]:
    """Every `pronk` verb module: the top-level verbs and each group's sub-verbs."""
    cli = importlib.import_module("pronk_ros.cli")
    verbs = {f"pronk_ros.cli.{module}" for module in cli.VERBS.values()}
    for group in sorted(verbs):
        subverbs = getattr(importlib.import_module(group), "SUBVERBS", {})
        verbs |= {f"pronk_ros.cli.{module}" for module in subverbs.values()}
    return verbs


def test_verbs_import_no_verb() -> None:
    verbs = verb_modules()
    assert {"pronk_ros.cli.stride", "pronk_ros.cli.bag.info", "pronk_ros.cli.topic.hz"} <= verbs
    found = [f"{path.relative_to(ROOT.parent)}:{line}: {module_name(path)} imports {target}"
             for path in sorted((ROOT / "cli").rglob("*.py"))
             for target, line in imports(path)
             if target in verbs and target != module_name(path)]
    assert found == [], "\n".join(found)
