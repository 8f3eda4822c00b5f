"""Print a node's parameters as a ros2 parameters YAML file (`/node: ros__parameters: ...`).

The output loads back with `pronk param load`, `--ros-args --params-file` or `ros2 param load`.
"""

from __future__ import annotations

import argparse

from pronk_ros.cli.param.arguments import add_node_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser)


def run(args: argparse.Namespace) -> int:
    import yaml
    from rclpy.parameter import PARAMETER_SEPARATOR_STRING, parameter_value_to_python

    from pronk_ros.cli.param.remote import remote_parameters

    with remote_parameters(args, "dump") as remote:
        names = remote.names()
        values = remote.values(names) if names else []
    parameters: dict = {}
    for name, value in zip(names, values, strict=True):
        *groups, leaf = name.split(PARAMETER_SEPARATOR_STRING)
        branch = parameters
        for group in groups:  # `a.b` nests as ros2 param dump does
            branch = branch.setdefault(group, {})
        branch[leaf] = parameter_value_to_python(value)
    print(yaml.safe_dump({remote.name: {"ros__parameters": parameters}},
                         default_flow_style=False), end="")
    return 0
