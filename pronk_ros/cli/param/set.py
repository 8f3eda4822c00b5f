"""Set parameters of a node (`name value [name value ...]`, values in YAML as ros2 reads them).

A refused value prints the node's reason (`Setting parameter failed: ...`) and exits 1; the
node keeps running with its previous value.
"""

from __future__ import annotations

import argparse
import sys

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
    from pronk_ros.cli.param.remote import remote_parameters
    from pronk_ros.core.errors import PronkError

    words = args.params_and_values
    if len(words) % 2:
        raise UsageError("parameters must be name/value pairs: name value [name value ...], "
                         f"got {len(words)} argument(s)")
    pairs = list(zip(words[::2], words[1::2], strict=True))
    parameters = [Parameter(name=name, value=get_parameter_value(text)) for name, text in pairs]
    with remote_parameters(args, "set") as remote:
        results = remote.set(parameters)
    failed = []
    for (name, _), result in zip(pairs, results, strict=True):
        message = "Set parameter successful" if result.successful else "Setting parameter failed"
        message += f": {result.reason}" if result.reason else ""
        message = f"{name}: {message}" if len(pairs) > 1 else message
        if result.successful:
            print(message)
        else:
            failed.append(message)
    if len(failed) == 1 and len(pairs) == 1:
        raise PronkError(failed[0])
    for message in failed:
        print(message, file=sys.stderr)
    return 1 if failed else 0
