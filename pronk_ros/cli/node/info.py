"""Print a node's subscriptions, publishers, services and actions (ros2 node info's layout).

The node's endpoints are discovered after the node itself: info waits until they have not
changed for SETTLE_TIME (or --spin-time passes).
"""

from __future__ import annotations

import argparse

from pronk_ros.cli.topic.arguments import add_spin_time_argument

SETTLE_TIME = 0.5  # s: the node's endpoints unchanged this long count as all discovered


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("node_name", help="fully qualified node name, e.g. /pronk_controller")
    parser.add_argument("--include-hidden", action="store_true",
                        help="display hidden topics, services, and actions as well")
    add_spin_time_argument(parser, what="longest wait for the node and its endpoints")


def run(args: argparse.Namespace) -> int:
    from rclpy.action.graph import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )

    from pronk_ros.cli.node_names import settled, wait_for_node
    from pronk_ros.cli.topic.graph import ToolNode, is_hidden

    with ToolNode("node_info") as tool:
        full_name = wait_for_node(tool, args.node_name, args.spin_time, include_hidden=True)
        namespace, name = full_name.rsplit("/", 1)
        namespace = namespace or "/"
        node = tool.node
        queries = {
            "Subscribers": node.get_subscriber_names_and_types_by_node,
            "Publishers": node.get_publisher_names_and_types_by_node,
            "Service Servers": node.get_service_names_and_types_by_node,
            "Service Clients": node.get_client_names_and_types_by_node,
            "Action Servers": lambda n, ns: get_action_server_names_and_types_by_node(
                node, n, ns),
            "Action Clients": lambda n, ns: get_action_client_names_and_types_by_node(
                node, n, ns),
        }
        sections = settled(tool, lambda: {title: sorted(query(name, namespace))
                                          for title, query in queries.items()},
                           SETTLE_TIME, args.spin_time)
    print(full_name)
    for title, entries in sections.items():
        print(f"  {title}:")
        for endpoint, types in entries:
            if args.include_hidden or not is_hidden(endpoint):
                print(f"    {endpoint}: {', '.join(types)}")
    return 0
