"""The arguments several `pronk topic` verbs share: discovery wait, QoS, listing, streams."""

from __future__ import annotations

import argparse

from pronk_ros.cli.arguments import positive_float, positive_int

#: Longest wait for a topic to appear in the graph [s, wall] (--spin-time's default). A new
#: participant may learn of the others only from their next announcement (every 1 s: the
#: loopback profile's ANNOUNCEMENT_PERIOD_S).
DISCOVERY_TIMEOUT = 5.0
#: How long the `list` and `find` verbs (topic, node, service, param) watch the graph by
#: default [s, wall]: one announcement period and the endpoints' exchange after it (ros2's
#: 0.5 s missed publishers here in 15 of 15 runs, 1.5 s in none).
LIST_SPIN_TIME = 1.5


def add_spin_time_argument(parser: argparse.ArgumentParser, default: float = DISCOVERY_TIMEOUT,
                           what: str = "longest wait for the topic to appear") -> None:
    parser.add_argument("--spin-time", type=positive_float, default=default, metavar="S",
                        help=f"{what} [s] (default {default:g})")
    parser.add_argument("--no-daemon", action="store_true",
                        help="taken as ros2 takes it: pronk has no graph daemon, every verb "
                             "watches the graph itself")


#: ros2's QoS preset profiles (rclpy's QoSPresetProfiles short keys), for --qos-profile.
QOS_PRESETS = ("system_default", "sensor_data", "services_default", "parameters",
               "parameter_events", "action_status_default", "best_available")


def add_qos_arguments(parser: argparse.ArgumentParser, *, adapted: bool) -> None:
    """The `--qos-*` flags of ros2 topic echo/pub."""
    origin = ("adapted to the publishers" if adapted
              else "reliable, volatile: system_default as Fast DDS makes it")
    parser.add_argument("--qos-profile", choices=QOS_PRESETS, metavar="PRESET",
                        help="start from this preset profile, the --qos-* flags override it "
                             f"({', '.join(QOS_PRESETS)}; default: {origin})")
    parser.add_argument("--qos-reliability", choices=("reliable", "best_effort",
                                                      "system_default"),
                        help=f"reliability (default: {origin})")
    parser.add_argument("--qos-durability", choices=("volatile", "transient_local",
                                                     "system_default"),
                        help=f"durability (default: {origin})")
    parser.add_argument("--qos-history", choices=("keep_last", "keep_all", "system_default"),
                        help="history (default keep_last)")
    parser.add_argument("--qos-depth", type=positive_int, metavar="N",
                        help="queue depth for keep_last (default 10)")


def add_listing_arguments(parser: argparse.ArgumentParser, noun: str = "topic",
                          spin_time: float = LIST_SPIN_TIME) -> None:
    """The arguments of a verb that lists ``noun``s (topics, services) from a watch of the
    graph (list, find): ros2's -c/--count-<noun>s and --include-hidden-<noun>s."""
    parser.add_argument("-c", f"--count-{noun}s", dest="count", action="store_true",
                        help=f"only print the number of {noun}s")
    parser.add_argument(f"--include-hidden-{noun}s", dest="include_hidden", action="store_true",
                        help=f"also list hidden {noun}s (a name part starting with '_')")
    add_spin_time_argument(parser, spin_time, "time to watch the graph for discovery")


def print_listing(found: dict[str, list[str]], args: argparse.Namespace) -> int:
    """What list prints of the names it found: their number (-c), or each name, with its types
    if asked (-t: `name [type, ...]`)."""
    if args.count:
        print(len(found))
        return 0
    for name, types in found.items():
        print(f"{name} [{', '.join(types)}]" if getattr(args, "show_types", False) else name)
    return 0


def add_stream_arguments(parser: argparse.ArgumentParser, *, window: int) -> None:
    """The arguments of a verb that reports on a live stream (hz, bw)."""
    parser.add_argument("topic", help="topic name, e.g. /pronk/body_state")
    parser.add_argument("-w", "--window", type=positive_int, default=window, metavar="N",
                        help=f"messages the statistics cover (default {window})")
    parser.add_argument("--duration", type=positive_float, metavar="S",
                        help="stop after S seconds, print the final report (exit 1 if fewer "
                             "than two messages arrived); default: until Ctrl-C")
    add_spin_time_argument(parser)
