"""The installed interface types, from the ament index's `rosidl_interfaces` resources."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from pronk_ros.core.errors import PronkError

RESOURCE = "rosidl_interfaces"
KINDS = ("msg", "srv", "action")


def add_kind_arguments(parser: argparse.ArgumentParser) -> None:
    """ros2's -m/-s/-a filters (none given: every kind)."""
    parser.add_argument("-m", "--only-msgs", action="store_true", help="print only messages")
    parser.add_argument("-s", "--only-srvs", action="store_true", help="print only services")
    parser.add_argument("-a", "--only-actions", action="store_true", help="print only actions")


def chosen_kinds(args: argparse.Namespace) -> tuple[str, ...]:
    chosen = tuple(kind for kind, flag in zip(KINDS, (args.only_msgs, args.only_srvs,
                                                      args.only_actions), strict=True) if flag)
    return chosen or KINDS


def _index():
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)  # the venv, as every pronk process
    from ament_index_python import resources

    return resources


def packages() -> list[str]:
    """The names of the packages that install interfaces, sorted."""
    return sorted(_index().get_resources(RESOURCE))


def interfaces(package: str) -> dict[str, list[str]]:
    """Kind -> sorted `pkg/kind/Type` names of ``package``; PronkError if it has none."""
    index = _index()
    try:
        content, _ = index.get_resource(RESOURCE, package)
    except LookupError:
        raise PronkError(f"unknown package {package!r} (`pronk interface packages` lists "
                         "them)") from None
    found: dict[str, set[str]] = {kind: set() for kind in KINDS}
    for line in content.splitlines():
        kind, _, file_name = line.strip().partition("/")
        if kind in found and file_name:
            found[kind].add(f"{package}/{kind}/{file_name.split('.', 1)[0]}")
    return {kind: sorted(names) for kind, names in found.items()}


def definition_path(type_name: str) -> Path:
    """The `.msg`, `.srv` or `.action` file of `pkg/kind/Type`; PronkError if none."""
    parts = type_name.strip().split("/")
    if len(parts) != 3 or parts[1] not in KINDS or not all(parts):
        raise PronkError(f"invalid interface type {type_name!r}: expected pkg/msg/Type, "
                         "pkg/srv/Type or pkg/action/Type")
    package, kind, name = parts
    if f"{package}/{kind}/{name}" not in interfaces(package)[kind]:
        raise PronkError(f"unknown interface type {type_name!r}: package {package!r} has no "
                         f"{kind} {name!r}")
    _, prefix = _index().get_resource(RESOURCE, package)
    path = Path(prefix) / "share" / package / kind / f"{name}.{kind}"
    if not path.is_file():
        raise PronkError(f"no definition file of {type_name!r} ({path})")
    return path
