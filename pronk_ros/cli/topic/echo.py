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

from pronk_ros.cli.arguments import UsageError, positive_float, positive_int, refuse
from pronk_ros.cli.topic.arguments import add_qos_arguments, add_spin_time_argument
from pronk_ros.core.errors import PronkError

TRUNCATE_LENGTH = 128  # ros2 topic echo's default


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
    parser.add_argument("-l", "--truncate-length", type=positive_int, default=TRUNCATE_LENGTH,
                        metavar="N", help="cut arrays, sequences and strings longer than N to "
                        f"N items and '...' (default {TRUNCATE_LENGTH}, as ros2)")
    parser.add_argument("-f", "--full-length", action="store_true",
                        help="print arrays, sequences and strings whole (no --truncate-length)")
    parser.add_argument("--filter", metavar="EXPR", dest="filter_expr",
                        help="print only messages for which this Python expression of the "
                             "message m is true, e.g. 'm.stride %% 10 == 0'")
    parser.add_argument("-i", "--include-message-info", action="store_true",
                        help="after each message, its DDS message info (source and received "
                             "timestamps, sequence numbers)")
    add_qos_arguments(parser, adapted=True)
    add_spin_time_argument(parser)
    refuse(parser, "--raw", takes_value=False,
           reason="print the CDR bytes with `pronk bag export` of a recording instead")
    refuse(parser, "--flow-style", "--lost-messages", "--no-lost-messages", "--clear",
           takes_value=False, reason="not implemented in pronk topic echo")


def run(args: argparse.Namespace) -> int:
    from pronk_ros.cli.topic.graph import GraphTimeoutError, ToolNode, requested_qos
    from pronk_ros.messages.introspection import FieldIndexError, field_path_steps

    for text in args.field:  # the spelling, before waiting for the graph
        field_path_steps(text)
    selected = message_filter(args.filter_expr)
    with ToolNode("echo") as tool:
        topic = tool.resolve(args.topic)
        message_type = tool.topic_class(topic, args.message_type, args.spin_time)
        render = renderer(message_type, args)
        if args.qos_profile:
            qos = requested_qos(args, "reliable", "volatile")
        else:
            qos = tool.adapted_qos(topic, reliability=args.qos_reliability,
                                   durability=args.qos_durability,
                                   history=args.qos_history or "keep_last",
                                   depth=args.qos_depth or 10)
        inbox: list[tuple[Any, Any]] = []

        def receive(message: Any, info: Any) -> None:
            if selected(message):  # here, so that --timeout counts only the selected ones
                inbox.append((message, info))
        tool.node.create_subscription(message_type, topic, receive, qos)
        printed = skipped = 0
        try:
            while tool.spin_until(lambda: bool(inbox), args.timeout):
                for message, info in inbox:
                    try:
                        text = render(message)
                        if args.include_message_info:
                            text += "\n" + message_info_text(info)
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


def message_filter(expression: str | None) -> Callable[[Any], bool]:
    """--filter: the expression of ``m`` as a predicate (ros2's); UsageError if it does not
    compile, FilterError naming the message's stride if it fails on one."""
    if expression is None:
        return lambda message: True
    try:
        code = compile(expression, "--filter", "eval")
    except SyntaxError as exc:
        raise UsageError(f"--filter {expression!r}: {exc.msg}") from None

    def selected(message: Any) -> bool:
        try:
            return bool(eval(code, {}, {"m": message}))  # noqa: S307 - ros2's --filter
        except Exception as exc:
            raise PronkError(f"--filter {expression!r} failed on a message: "
                             f"{type(exc).__name__}: {exc}") from None
    return selected


def message_info_text(info: Any) -> str:
    """A message's DDS info as ros2 topic echo --include-message-info prints it."""
    fields = ("source_timestamp", "received_timestamp", "publication_sequence_number",
              "reception_sequence_number")
    return "\n".join(["Got new message, message info:",
                      *(f"  {name}: {info[name]}" for name in fields if name in info), "---"])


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
    options = DataOptions(no_arr=args.no_arr, no_str=args.no_str,
                          truncate_length=None if args.full_length else args.truncate_length)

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
