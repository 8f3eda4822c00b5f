"""Print the messages of a topic as YAML documents or CSV rows (like ros2 topic echo).

QoS is adapted to the publishers unless a --qos-* flag says otherwise. Without a type the topic
must appear in the graph within --spin-time; with one, echo subscribes at once and waits.
--field paths are checked against the type before subscribing; a message whose sequence
is too short for an index is not printed, and stderr says why, once per message.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import Any

from pronk_ros.cli.arguments import positive_float
from pronk_ros.cli.topic.arguments import add_qos_arguments, add_spin_time_argument


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topic", help="topic name, e.g. /pronk/apex")
    parser.add_argument("message_type", nargs="?", metavar="TYPE",
                        help="pkg/msg/Type (default: the topic's type in the graph)")
    parser.add_argument("--once", action="store_true", help="print one message and exit")
    parser.add_argument("--timeout", type=positive_float, metavar="S",
                        help="stop when no message arrives for S seconds "
                             "(exit 1 if none was printed)")
    parser.add_argument("--field", action="append", default=[], metavar="PATH",
                        help="print only this field: a.b, with indices and slices into "
                             "arrays and sequences as in Python (leg_length[0], "
                             "leg_length[-1], leg_length[0:2], dim[1].size; a slice ends the "
                             "path); repeat for several, printed as a mapping of their paths "
                             "(CSV: their values in this order). A message whose sequence is "
                             "too short for an index is not printed: one warning on stderr "
                             "per such message")
    parser.add_argument("--csv", action="store_true",
                        help="one comma-separated line of values per message")
    parser.add_argument("--no-arr", action="store_true",
                        help="print arrays as their type and length (slices too; an "
                             "indexed element is printed as itself)")
    parser.add_argument("--no-str", action="store_true",
                        help="print strings as their length")
    add_qos_arguments(parser, adapted=True)
    add_spin_time_argument(parser)


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.topic.graph import GraphTimeoutError, ToolNode
    from pronk_ros.messages.introspection import FieldIndexError, field_path_steps

    for text in args.field:  # the spelling, before waiting for the graph
        field_path_steps(text)
    with ToolNode("echo") as tool:
        topic = tool.resolve(args.topic)
        message_type = tool.topic_class(topic, args.message_type, args.spin_time)
        render = renderer(message_type, args)
        qos = tool.adapted_qos(topic, reliability=args.qos_reliability,
                               durability=args.qos_durability, history=args.qos_history,
                               depth=args.qos_depth)
        inbox: list[Any] = []
        tool.node.create_subscription(message_type, topic, inbox.append, qos)
        printed = skipped = 0
        try:
            while tool.spin_until(lambda: bool(inbox), args.timeout):
                for message in inbox:
                    try:
                        text = render(message)
                    except FieldIndexError as exc:
                        skipped += 1
                        sys.stdout.flush()  # what was printed before it, before the warning
                        print(f"pronk topic echo: warning: message not printed: {exc}",
                              file=sys.stderr, flush=True)
                        continue
                    sys.stdout.write(text + "\n")
                    printed += 1
                    if args.once:
                        sys.stdout.flush()
                        return 0
                inbox.clear()
                sys.stdout.flush()
        except KeyboardInterrupt:
            return 0
    if printed == 0 and skipped:
        raise FieldIndexError(f"no message on {topic} had every field asked for "
                              f"({skipped} not printed)")
    if printed == 0:
        raise GraphTimeoutError(f"no message on {topic} within {args.timeout:g} s")
    return 0


def renderer(message_type: type, args: argparse.Namespace) -> Callable[[Any], str]:
    """Message -> its text: YAML document ending in `---`, or a CSV line.

    Raises FieldIndexError naming every --field a message is too short for.
    """
    from pronk_ros.messages.introspection import (
        DataOptions,
        FieldIndexError,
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
        values, missing = [], []
        for path in paths:
            try:
                values.append(path.data(message, options))
            except FieldIndexError as exc:
                missing.append(str(exc))
        if missing:
            raise FieldIndexError("; ".join(missing))
        if args.csv:
            return csv_row(values)
        if len(paths) == 1:
            return yaml_text(values[0]) + "\n---"
        named = {path.text: value for path, value in zip(paths, values, strict=True)}
        return yaml_text(named) + "\n---"

    return render
