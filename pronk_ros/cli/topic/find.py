"""Print the topics of a message type, one per line (like ros2 topic find).

TYPE is pkg/msg/Type or pkg/Type. A topic's types are those its publishers and subscriptions
announce in the graph, watched for --spin-time. A type no topic has prints nothing; it is an
error only if it is not installed either.
"""

from __future__ import annotations

import argparse

from pronk_ros.cli.topic.arguments import add_listing_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("message_type", metavar="TYPE",
                        help="pkg/msg/Type or pkg/Type, e.g. pronk_msgs/msg/ApexState")
    add_listing_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.topic.graph import watched_topics
    from pronk_ros.messages.introspection import canonical_type_name, message_class

    wanted = canonical_type_name(args.message_type)  # a misspelt name fails before the watch
    names = [name for name, types in watched_topics(args, "find").items() if wanted in types]
    if not names:
        message_class(args.message_type)  # UnknownTypeError if not installed either
    if args.count:
        print(len(names))
        return 0
    for name in names:
        print(name)
    return 0
