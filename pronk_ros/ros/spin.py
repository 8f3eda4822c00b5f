"""The life of a node process: loopback-only DDS, init, spin, clean shutdown, exit code."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from pronk_ros.core.errors import PronkError
from pronk_ros.ros.environment import enforce_localhost


def refuse_unknown_overrides(node: Node) -> None:
    """PronkError if --ros-args set a parameter the node never declared (rclpy ignores it)."""
    declared = node._parameters  # rclpy has no public view of either
    if unknown := sorted(set(node._parameter_overrides) - set(declared)):
        raise PronkError(f"unknown parameter{'s' if len(unknown) > 1 else ''} "
                         f"{', '.join(unknown)} (the parameters of {node.get_name()} are "
                         f"{', '.join(sorted(declared))})")


def spin_node(factory: Callable[[], Node], name: str, args: list[str] | None = None) -> int:
    """Build the node and spin it until Ctrl-C, SIGTERM or ``node.finished``; 0 on success.

    A node ends its own run by setting its ``finished`` attribute to an exit code. Invalid or
    unknown parameters exit with 1 and a one-line reason; ``node.summary()`` is logged at the end.
    """
    enforce_localhost()
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        refuse_unknown_overrides(node)
        executor = EventsExecutor()
        executor.add_node(node)
        while rclpy.ok() and getattr(node, "finished", None) is None:
            try:
                executor.spin_once(timeout_sec=0.1)
            except RCLError:
                if rclpy.ok():
                    raise
                break  # SIGINT shut the context down under the executor: a normal stop
        code = int(getattr(node, "finished", None) or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (PronkError, InvalidParameterValueException, ParameterException) as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            summary = getattr(node, "summary", None)
            if summary is not None:
                print(summary(), file=sys.stderr, flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return code
