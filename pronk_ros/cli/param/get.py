"""Print the value of a node's parameter (ros2's layout: 'Double value is: 0.9')."""

from __future__ import annotations

import argparse

from pronk_ros.cli.param.arguments import add_node_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser)
    parser.add_argument("parameter_name", help="name of the parameter, e.g. gain")
    parser.add_argument("--hide-type", action="store_true",
                        help="print only the value, without its type")


def run(args: argparse.Namespace) -> int:
    from rcl_interfaces.msg import ParameterType
    from rclpy.parameter import parameter_value_to_python

    from pronk_ros.cli.param.remote import remote_parameters
    from pronk_ros.core.errors import PronkError

    with remote_parameters(args, "get") as remote:
        [value] = remote.values([args.parameter_name]) or [None]
    if value is None or value.type == ParameterType.PARAMETER_NOT_SET:
        raise PronkError(f"parameter {args.parameter_name!r} not set on {remote.name}")
    labels = {
        ParameterType.PARAMETER_BOOL: "Boolean value is:",
        ParameterType.PARAMETER_INTEGER: "Integer value is:",
        ParameterType.PARAMETER_DOUBLE: "Double value is:",
        ParameterType.PARAMETER_STRING: "String value is:",
        ParameterType.PARAMETER_BYTE_ARRAY: "Byte values are:",
        ParameterType.PARAMETER_BOOL_ARRAY: "Boolean values are:",
        ParameterType.PARAMETER_INTEGER_ARRAY: "Integer values are:",
        ParameterType.PARAMETER_DOUBLE_ARRAY: "Double values are:",
        ParameterType.PARAMETER_STRING_ARRAY: "String values are:",
    }
    python = parameter_value_to_python(value)
    print(python if args.hide_type else f"{labels[value.type]} {python}")
    return 0
