"""See the nodes in the live graph and what each offers (like `ros2 node`)."""

# Sub-verbs are modules under pronk_ros.cli.node with `add_arguments(parser)` and `run(args)`;
# they import rclpy only when they run.

from __future__ import annotations

#: Sub-verb name -> module under pronk_ros.cli.
SUBVERBS: dict[str, str] = {
    "list": "node.list",
    "info": "node.info",
}
