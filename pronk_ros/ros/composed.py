"""Composed mode: pronk_controller and pronk_adapter as two nodes in one process, on one
executor (as ROS 2 composition runs components), instead of one process each (the default).

  python -m pronk_ros.ros.composed --ros-args -p scenario:=NAME [-p pronk_adapter:law:=mit2]

Both nodes are the same as in their own processes (their names, parameters, topics and QoS);
the estimate goes from the adapter to the controller inside the process (DDS delivers it
intra-process), and the apex reaches the process once, not twice. A parameter meant for one
node only is given with its node's name (``pronk_controller:NAME:=VALUE``).
"""

from __future__ import annotations

import sys

from pronk_ros.ros.adapter_node import AdapterNode
from pronk_ros.ros.controller_node import ControllerNode
from pronk_ros.ros.spin import spin_nodes


def main(args: list[str] | None = None) -> int:
    return spin_nodes([ControllerNode, AdapterNode], "pronk_composed", args)


if __name__ == "__main__":
    sys.exit(main())
