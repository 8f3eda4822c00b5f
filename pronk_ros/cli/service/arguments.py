"""What the `pronk service` verbs share: the graph watch and the services it saw."""

from __future__ import annotations

import argparse

from pronk_ros.cli.topic.arguments import add_listing_arguments as add_topic_listing_arguments


def add_listing_arguments(parser: argparse.ArgumentParser) -> None:
    add_topic_listing_arguments(parser, "service")


def watched_services(args: argparse.Namespace, verb: str) -> dict[str, list[str]]:
    """Service -> type names seen in --spin-time, sorted by name, hidden ones only if asked."""
    from pronk_ros.cli.topic.graph import ToolNode, is_hidden

    with ToolNode(f"service_{verb}") as tool:
        tool.spin_for(args.spin_time)
        found = dict(tool.node.get_service_names_and_types())
    hidden = getattr(args, "include_hidden", False)
    return {name: found[name] for name in sorted(found) if hidden or not is_hidden(name)}
