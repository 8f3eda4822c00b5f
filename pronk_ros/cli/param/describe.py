"""Describe parameters of a node: type, description and constraints (ros2's layout)."""

from __future__ import annotations

import argparse

from pronk_ros.cli.param.arguments import add_node_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser)
    parser.add_argument("parameter_names", nargs="+", help="names of the parameters")


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.param.remote import TYPE_NAMES, remote_parameters
    from pronk_ros.core.errors import PronkError

    with remote_parameters(args, "describe") as remote:
        descriptors = remote.descriptors(args.parameter_names)
        if len(descriptors) != len(args.parameter_names):  # the node answers none of them
            declared = set(remote.names())
            missing = [name for name in args.parameter_names if name not in declared]
            raise PronkError(f"parameter(s) not declared on {remote.name}: "
                             f"{', '.join(missing)}")
    lines = []
    for descriptor in descriptors:
        lines += [f"Parameter name: {descriptor.name}", f"  Type: {TYPE_NAMES[descriptor.type]}"]
        if descriptor.description:
            lines.append(f"  Description: {descriptor.description}")
        lines.append("  Constraints:")
        if descriptor.read_only:
            lines.append("    Read only: true")
        if descriptor.dynamic_typing:
            lines.append("    Dynamic typing: true")
        if descriptor.additional_constraints:
            lines.append(f"    Additional constraints: {descriptor.additional_constraints}")
        for bounds in (*descriptor.floating_point_range, *descriptor.integer_range)[:1]:
            lines += [f"    Min value: {bounds.from_value}", f"    Max value: {bounds.to_value}"]
            if bounds.step:
                lines.append(f"    Step: {bounds.step}")
    print(*lines, sep="\n")
    return 0
