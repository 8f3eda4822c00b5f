"""Set parameters of a node (`name value [name value ...]`, values in YAML as ros2 reads them).

A refused value prints the node's reason (`Setting parameter failed: ...`) and exits 1; the
node keeps running with its previous value.
"""

from __future__ import annotations

import argparse

from pronk_ros.cli.param.arguments import add_node_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser)
    parser.add_argument("params_and_values", nargs="+", metavar="name value",
                        help="parameter name and value pair(s), e.g. gain 0.9 (values are "
                             "YAML: 7 is an integer, 7.0 a double)")


def run(args: argparse.Namespace) -> int:
    from rcl_interfaces.msg import Parameter
    from rclpy.parameter import get_parameter_value

    from pronk_ros.cli.arguments import UsageError
    from pronk_ros.cli.param.remote import remote_parameters, report_results

    words = args.params_and_values
    if len(words) % 2:
        raise UsageError("parameters must be name/value pairs: name value [name value ...], "
                         f"got {len(words)} argument(s)")
    pairs = list(zip(words[::2], words[1::2], strict=True))
    parameters = [Parameter(name=name, value=get_parameter_value(text)) for name, text in pairs]
    with remote_parameters(args, "set") as remote:
        results = remote.set(parameters)
    return report_results([name for name, _ in pairs], results, "Set parameter successful",
                          "Setting parameter failed")
