"""Set a node's parameters from a ros2 parameters YAML file (its entry for the node)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pronk_ros.cli.param.arguments import add_node_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_node_arguments(parser)
    parser.add_argument("parameter_file", type=Path,
                        help="parameters YAML (`NODE: {ros__parameters: {...}}`, as written "
                             "by `pronk param dump`)")
    parser.add_argument("--use-wildcard", action="store_true",
                        help="also load the parameters of the '/**' entry")


def run(args: argparse.Namespace) -> int:
    import sys

    from pronk_ros.cli.param.remote import remote_parameters

    with remote_parameters(args, "load") as remote:
        parameters = file_parameters(args.parameter_file, remote.name, args.use_wildcard)
        results = remote.set(parameters)
    failed = 0
    for parameter, result in zip(parameters, results, strict=True):
        outcome = "successful" if result.successful else "failed"
        message = f"Set parameter {parameter.name} {outcome}"
        message += f": {result.reason}" if result.reason else ""
        print(message, file=sys.stdout if result.successful else sys.stderr)
        failed += not result.successful
    return 1 if failed else 0


def file_parameters(path: Path, node: str, use_wildcard: bool) -> list:
    """The Parameter messages of ``node``'s entry (with or without the leading '/') and, with
    ``use_wildcard``, of '/**' (overridden by the node's own)."""
    import yaml
    from rclpy.parameter import parameter_dict_from_yaml_file

    from pronk_ros.core.errors import PronkError

    try:
        entries = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise PronkError(f"{path}: not YAML: {' '.join(str(exc).split())}") from None
    if not isinstance(entries, dict):
        raise PronkError(f"{path}: not a ros2 parameters file (no node entries)")
    keys = [key for key in (node, node.lstrip("/")) if key in entries]
    if not keys and not (use_wildcard and "/**" in entries):
        raise PronkError(f"{path} has no parameters for {node}, only for: "
                         f"{', '.join(map(str, entries)) or 'no node'}")
    try:
        found = parameter_dict_from_yaml_file(str(path), use_wildcard, target_nodes=keys[:1])
    except RuntimeError as exc:
        raise PronkError(f"{path}: {exc}") from None
    return list(found.values())
