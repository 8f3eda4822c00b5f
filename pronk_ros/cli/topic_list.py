"""List the topics in the graph (-t: with their types)."""

from __future__ import annotations

import argparse

from pronk_ros.cli.topic import add_spin_time_argument

#: How long `list` watches the graph by default [s, wall].
LIST_SPIN_TIME = 3.5  # a new participant may wait for the next 3 s announcement


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-t", "--show-types", action="store_true",
                        help="also show each topic's type")
    add_listing_arguments(parser)


def run(args: argparse.Namespace) -> int:
    found = watched_topics(args, "list")
    if args.count_topics:
        print(len(found))
        return 0
    for name, types in found.items():
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def add_listing_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of a verb that lists topics from a watch of the graph (list, find)."""
    parser.add_argument("-c", "--count-topics", action="store_true",
                        help="only print the number of topics")
    parser.add_argument("--include-hidden-topics", action="store_true",
                        help="also list hidden topics (a name part starting with '_')")
    add_spin_time_argument(parser, LIST_SPIN_TIME, "time to watch the graph for discovery")


def watched_topics(args: argparse.Namespace, verb: str) -> dict[str, list[str]]:
    """Topic -> type names seen in --spin-time, sorted by name, hidden ones only if asked."""
    from pronk_ros.cli.topic_graph import ToolNode

    with ToolNode(verb) as tool:
        tool.spin_for(args.spin_time)
        found = tool.topic_types()
    return {name: found[name] for name in sorted(found)
            if args.include_hidden_topics or not is_hidden(name)}


def is_hidden(topic: str) -> bool:
    """True if a part of the name starts with '_' (hidden by ros2 topic list)."""
    return any(part.startswith("_") for part in topic.split("/"))
