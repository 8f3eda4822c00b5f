"""Publish a message built from YAML values (like ros2 topic pub).

VALUES is a YAML mapping of field names, e.g. '{stride: 3, height: 0.42, header: auto}'
(`auto` for a Header and `now` for a Time field take the current time). With --once or
--times, pub first waits for a matching subscription (-w) and, when reliable, for every
subscriber to acknowledge the messages.
"""

from __future__ import annotations

import argparse
import sys
import time

from pronk_ros.cli.arguments import positive_float, positive_int
from pronk_ros.cli.topic.arguments import add_qos_arguments

ACK_TIMEOUT = 5.0  # s: longest wait for reliable subscribers to acknowledge before exiting


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topic", help="topic name, e.g. /pronk/apex")
    parser.add_argument("message_type", metavar="TYPE", help="pkg/msg/Type")
    parser.add_argument("values", nargs="?", default="{}", metavar="VALUES",
                        help="YAML mapping of field values (default '{}')")
    parser.add_argument("-1", "--once", action="store_true",
                        help="publish one message and exit")
    parser.add_argument("-t", "--times", type=positive_int, metavar="N",
                        help="publish N messages and exit")
    parser.add_argument("-r", "--rate", type=positive_float, default=1.0, metavar="HZ",
                        help="publishing rate (default 1)")
    parser.add_argument("-w", "--wait-matching-subscriptions", type=int, metavar="N",
                        help="wait for N matching subscriptions first (default 1 with "
                             "--once/--times, else 0)")
    parser.add_argument("--max-wait-time-secs", type=positive_float, default=10.0, metavar="S",
                        help="longest wait for the subscriptions (default 10; then exit 1)")
    parser.add_argument("-p", "--print", type=int, default=1, metavar="N", dest="print_nth",
                        help="print every Nth message, 0 = none (default 1)")
    add_qos_arguments(parser, adapted=False)


def run(args: argparse.Namespace) -> int:
    from pronk_ros.messages.introspection import (
        message_class,
        message_from_data,
        parse_yaml_values,
    )

    # Everything the user typed is checked before any DDS traffic.
    message_type = message_class(args.message_type)
    values = parse_yaml_values(args.values)
    message_from_data(message_type, values, now_ns=0)
    times = 1 if args.once else args.times
    wanted = args.wait_matching_subscriptions
    if wanted is None:
        wanted = 1 if times else 0

    from rclpy.duration import Duration
    from rclpy.qos import ReliabilityPolicy

    from pronk_ros.cli.topic.graph import GraphTimeoutError, ToolNode, requested_qos
    from pronk_ros.core.errors import PronkError
    from pronk_ros.messages.introspection import message_type_name

    with ToolNode("pub") as tool:
        topic = tool.resolve(args.topic)
        # ros2 topic pub's default, system_default, is reliable and volatile in Fast DDS.
        qos = requested_qos(args, "reliable", "volatile")
        publisher = tool.node.create_publisher(message_type, topic, qos)
        if not tool.spin_until(lambda: publisher.get_subscription_count() >= wanted,
                               args.max_wait_time_secs):
            raise GraphTimeoutError(f"{publisher.get_subscription_count()} of {wanted} "
                                    f"matching subscription(s) on {topic} after "
                                    f"{args.max_wait_time_secs:g} s")
        ours = message_type_name(message_type)
        others = [name for name in tool.topic_types().get(topic, []) if name != ours]
        if others:
            raise PronkError(f"topic {topic} has type {', '.join(others)}, not {ours}")
        print("publisher: beginning loop", flush=True)
        start = time.monotonic()
        count = 0
        try:
            while times is None or count < times:
                now_ns = tool.node.get_clock().now().nanoseconds
                message = message_from_data(message_type, values, now_ns=now_ns)
                publisher.publish(message)
                count += 1
                if args.print_nth > 0 and count % args.print_nth == 0:
                    print(f"publishing #{count}: {message!r}\n", flush=True)
                if times is None or count < times:
                    tool.spin_for(max(start + count / args.rate - time.monotonic(), 0.0))
        except KeyboardInterrupt:
            return 0
        if qos.reliability == ReliabilityPolicy.RELIABLE and not publisher.wait_for_all_acked(
                Duration(seconds=ACK_TIMEOUT)):
            print(f"pronk topic pub: warning: not every subscriber acknowledged within "
                  f"{ACK_TIMEOUT:g} s", file=sys.stderr)
    return 0
