"""Delete (undeclare) parameters of a node; the suite's declared parameters refuse it."""

from __future__ import annotations

import argparse

from pronk_ros.cli.param.arguments import add_node_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser)
    parser.add_argument("parameter_names", nargs="+", help="names of the parameters")


def run(args: argparse.Namespace) -> int:
    import sys

    from pronk_ros.cli.param.remote import remote_parameters
    from pronk_ros.core.errors import PronkError

    with remote_parameters(args, "delete") as remote:
        results = remote.delete(args.parameter_names)
    failed = []
    for name, result in zip(args.parameter_names, results, strict=True):
        message = ("Deleted parameter successfully" if result.successful
                   else "Deleting parameter failed")
        message += f": {result.reason}" if result.reason else ""
        message = f"{name}: {message}" if len(results) > 1 else message
        if result.successful:
            print(message)
        else:
            failed.append(message)
    if len(failed) == 1 and len(results) == 1:
        raise PronkError(failed[0])
    for message in failed:
        print(message, file=sys.stderr)
    return 1 if failed else 0
