"""Delete (undeclare) parameters of a node; the suite's declared parameters refuse it."""

from __future__ import annotations

import argparse

from pronk_ros.cli.param.arguments import add_node_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser)
    parser.add_argument("parameter_names", nargs="+", help="names of the parameters")


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.param.remote import remote_parameters, report_results

    with remote_parameters(args, "delete") as remote:
        results = remote.delete(args.parameter_names)
    return report_results(args.parameter_names, results, "Deleted parameter successfully",
                          "Deleting parameter failed")
