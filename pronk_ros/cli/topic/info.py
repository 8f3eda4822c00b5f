"""Print a topic's type and publisher/subscriber counts (-v: every endpoint with its QoS)."""

from __future__ import annotations

import argparse

from pronk_ros.cli.topic.arguments import add_spin_time_argument


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topic", help="topic name, e.g. /pronk/apex")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="each endpoint: node, type, type hash, GID and QoS profile")
    add_spin_time_argument(parser)


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.topic.graph import ToolNode

    with ToolNode("info") as tool:
        topic = tool.resolve(args.topic)
        names = tool.wait_for_topic(topic, args.spin_time)
        publishers, subscribers = tool.endpoints(topic, args.spin_time)
    # The layout of `ros2 topic info [-v]`; an endpoint's str() is rclpy's own rendering.
    end = "\n\n" if args.verbose else "\n"
    print(f"Type: {'; '.join(names)}", end=end)
    print(f"Publisher count: {len(publishers)}", end=end)
    if args.verbose:
        for info in publishers:
            print(info, end=end)
    print(f"Subscription count: {len(subscribers)}", end=end)
    if args.verbose:
        for info in subscribers:
            print(info, end=end)
    return 0
