"""List, find and call the services of live nodes (like `ros2 service`).

`pronk service call /pronk_player/pause std_srvs/srv/SetBool '{data: true}'` pauses a
`pronk bag play`.
"""

# Sub-verbs are modules with `add_arguments(parser)` and `run(args)`; they import rclpy only
# when they run.

from __future__ import annotations

#: Sub-verb name -> module under pronk_ros.cli.
SUBVERBS: dict[str, str] = {
    "list": "service.list",
    "type": "service.type",
    "find": "service.find",
    "call": "service.call",
}
