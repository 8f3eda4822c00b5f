"""Nodes in the live graph, as ros2cli spells them: absolute names, hidden nodes, waits.

Shared by the `param`, `node` and `service` verbs; the graph is watched through a topic verb's
ToolNode (passed in), so this module imports no rclpy itself.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

from pronk_ros.core.errors import PronkError

if TYPE_CHECKING:
    from pronk_ros.cli.topic.graph import ToolNode

T = TypeVar("T")


class NodeNotFoundError(PronkError, LookupError):
    """The node did not appear in the graph before the deadline."""


def absolute_name(name: str) -> str:
    """``name`` with its leading '/' (ros2 takes `pronk_adapter` for `/pronk_adapter`)."""
    return name if name.startswith("/") else f"/{name}"


def is_hidden_node(full_name: str) -> bool:
    """True if the node's own name starts with '_' (hidden by ros2 node list)."""
    return full_name.rsplit("/", 1)[-1].startswith("_")


def node_names(tool: ToolNode, *, include_hidden: bool = False) -> list[str]:
    """The full names of the nodes in the graph, sorted, hidden ones only if asked."""
    names = {f"{namespace.rstrip('/')}/{name}"
             for name, namespace in tool.node.get_node_names_and_namespaces()}
    return sorted(name for name in names if include_hidden or not is_hidden_node(name))


def wait_for_node(tool: ToolNode, name: str, timeout: float, *,
                  include_hidden: bool = False) -> str:
    """The absolute name of node ``name`` once it is in the graph; NodeNotFoundError after
    ``timeout`` seconds (at once for a hidden node unless ``include_hidden``)."""
    full_name = absolute_name(name)
    if is_hidden_node(full_name) and not include_hidden:
        raise NodeNotFoundError(f"node {full_name!r} is hidden (--include-hidden-nodes "
                                "considers it)")
    if not tool.spin_until(lambda: full_name in node_names(tool, include_hidden=True), timeout):
        raise NodeNotFoundError(f"node {full_name!r} not found (not in the graph after "
                                f"{timeout:g} s)")
    return full_name


def settled(tool: ToolNode, snapshot: Callable[[], T], quiet: float, timeout: float) -> T:
    """``snapshot()`` once it has not changed for ``quiet`` seconds (or at ``timeout``).

    Discovery announces a node's endpoints one by one after the node; a view of them that has
    stopped changing is taken as complete.
    """
    deadline = time.monotonic() + timeout
    last = snapshot()
    since = time.monotonic()
    while time.monotonic() - since < quiet and time.monotonic() < deadline:
        tool.spin_for(min(0.05, max(0.0, deadline - time.monotonic())))
        current = snapshot()
        if current != last:
            last, since = current, time.monotonic()
    return last
