"""Inspect and change the parameters of live nodes (like `ros2 param`).

Every sub-verb waits up to --timeout for the node to appear and answer; a refused change
prints the node's reason and leaves the node running with its previous value.
"""

# Sub-verbs are modules with `add_arguments(parser)` and `run(args)`; they reach a node through
# rclpy's AsyncParameterClient and import rclpy only when they run.

from __future__ import annotations

#: Sub-verb name -> module under pronk_ros.cli.
SUBVERBS: dict[str, str] = {
    "list": "param.list",
    "get": "param.get",
    "set": "param.set",
    "describe": "param.describe",
    "dump": "param.dump",
    "load": "param.load",
    "delete": "param.delete",
}
