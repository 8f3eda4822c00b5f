"""Print the messages of a topic as YAML documents or CSV rows (like ros2 topic echo).

QoS is adapted to the publishers unless a --qos-* flag says otherwise. Without a type the topic
must appear in the graph within --spin-time; with one, echo subscribes at once and waits.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import Any

from pronk_ros.cli.topic import add_qos_arguments, add_spin_time_argument, positive_float


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topic", help="topic name, e.g. /pronk/apex")
    parser.add_argument("message_type", nargs="?", metavar="TYPE",
                        help="pkg/msg/Type (default: the topic's type in the graph)")
    parser.add_argument("--once", action="store_true", help="print one message and exit")
    parser.add_argument("--timeout", type=positive_float, metavar="S",
                        help="stop when no message arrives for S seconds "
                             "(exit 1 if none arrived at all)")
    parser.add_argument("--field", action="append", default=[], metavar="a.b",
                        help="print only this field; repeat for several, printed as a "
                             "mapping of their paths (CSV: their values in this order)")
    parser.add_argument("--csv", action="store_true",
                        help="one comma-separated line of values per message")
    parser.add_argument("--no-arr", action="store_true",
                        help="print arrays as their type and length")
    parser.add_argument("--no-str", action="store_true",
                        help="print strings as their length")
    add_qos_arguments(parser, adapted=True)
    add_spin_time_argument(parser)


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.topic_graph import GraphTimeoutError, ToolNode

    with ToolNode("echo") as tool:
        topic = tool.resolve(args.topic)
        message_type = tool.topic_class(topic, args.message_type, args.spin_time)
        render = renderer(message_type, args)
        qos = tool.adapted_qos(topic, reliability=args.qos_reliability,
                               durability=args.qos_durability, history=args.qos_history,
                               depth=args.qos_depth)
        inbox: list[Any] = []
        tool.node.create_subscription(message_type, topic, inbox.append, qos)
        printed = 0
        try:
            while tool.spin_until(lambda: bool(inbox), args.timeout):
                for message in inbox:
                    sys.stdout.write(render(message) + "\n")
                    printed += 1
                    if args.once:
                        sys.stdout.flush()
                        return 0
                inbox.clear()
                sys.stdout.flush()
        except KeyboardInterrupt:
            return 0
    if printed == 0:
        raise GraphTimeoutError(f"no message on {topic} within {args.timeout:g} s")
    return 0


def renderer(message_type: type, args: argparse.Namespace) -> Callable[[Any], str]:
    """Message -> its text: YAML document ending in `---`, or a CSV line."""
    from pronk_ros.ros.introspection import (
        DataOptions,
        csv_row,
        field_path,
        message_to_data,
        yaml_text,
    )

    # A field asked for twice is printed once, in YAML and CSV alike.
    paths = [field_path(message_type, text) for text in dict.fromkeys(args.field)]
    options = DataOptions(no_arr=args.no_arr, no_str=args.no_str)

    def render(message: Any) -> str:
        if not paths:
            data = message_to_data(message, options)
            return csv_row([data]) if args.csv else yaml_text(data) + "\n---"
        values = [path.data(message, options) for path in paths]
        if args.csv:
            return csv_row(values)
        if len(paths) == 1:
            return yaml_text(values[0]) + "\n---"
        named = {path.text: value for path, value in zip(paths, values, strict=True)}
        return yaml_text(named) + "\n---"

    return render
