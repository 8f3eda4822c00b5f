"""Inspect, echo, measure and publish live ROS topics (like `ros2 topic`).

Every node a sub-verb creates is loopback-only, in ROS_DOMAIN_ID.
"""

from __future__ import annotations

# Sub-verbs are modules under pronk_ros.cli.topic with `add_arguments(parser)` and `run(args)`;
# the first line of each module's docstring is its help (the docstring is the verb's --help, so
# it speaks to users). They import rclpy only when they run, so other verbs start fast.
#: Sub-verb name -> module under pronk_ros.cli.
SUBVERBS: dict[str, str] = {
    "list": "topic.list",
    "type": "topic.type",
    "find": "topic.find",
    "info": "topic.info",
    "echo": "topic.echo",
    "hz": "topic.hz",
    "bw": "topic.bw",
    "pub": "topic.pub",
    "delay": "topic.delay",
}
