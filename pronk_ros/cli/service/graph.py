"""Services in the live graph and their generated classes, for the `pronk service` verbs."""

from __future__ import annotations

import importlib

from pronk_ros.cli.topic.graph import ToolNode
from pronk_ros.core.errors import PronkError


class ServiceNotFoundError(PronkError, LookupError):
    """The service did not appear in the graph before the deadline."""


def wait_for_service(tool: ToolNode, service: str, timeout: float) -> list[str]:
    """The type names of ``service`` once it appears; ServiceNotFoundError at the deadline."""
    name = tool.resolve(service)
    found: list[str] = []

    def appeared() -> bool:
        found[:] = dict(tool.node.get_service_names_and_types()).get(name, [])
        return bool(found)

    if not tool.spin_until(appeared, timeout):
        raise ServiceNotFoundError(f"service {name!r} does not exist (not in the graph after "
                                   f"{timeout:g} s)")
    return found


def service_class(name: str) -> type:
    """The generated service class of ``pkg/srv/Type``; PronkError naming what is wrong."""
    parts = name.strip().split("/")
    if len(parts) != 3 or parts[1] != "srv" or not all(parts):
        raise PronkError(f"invalid service type {name!r}: expected pkg/srv/Type")
    package, _, type_name = parts
    try:
        module = importlib.import_module(f"{package}.srv")
    except ImportError:
        raise PronkError(f"unknown service type {name!r}: no service package {package!r} is "
                         "installed") from None
    cls = getattr(module, type_name, None)
    if not (isinstance(cls, type) and hasattr(cls, "Request") and hasattr(cls, "Response")):
        raise PronkError(f"unknown service type {name!r}: package {package!r} has no service "
                         f"{type_name!r}")
    return cls
