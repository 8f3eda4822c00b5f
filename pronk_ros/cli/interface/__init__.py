"""List and show the installed message, service and action types (like `ros2 interface`)."""

# Sub-verbs are modules with `add_arguments(parser)` and `run(args)`; the types are read from
# the ament index (no ROS graph, no rclpy).

from __future__ import annotations

#: Sub-verb name -> module under pronk_ros.cli.
SUBVERBS: dict[str, str] = {
    "list": "interface.list",
    "packages": "interface.packages",
    "package": "interface.package",
    "show": "interface.show",
}
