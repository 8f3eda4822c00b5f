"""Record live topics into a bag until Ctrl-C or SIGTERM (like `ros2 bag record`).

Runs pronk_recorder in this process: topics are discovered as they appear, each subscription
adapts its QoS to the publishers, and Ctrl-C/SIGTERM finalise the bag (exit 0). The bag is a
rosbag2-convention MCAP directory readable by `pronk bag info` and rosbag2-compatible tools.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from pronk_ros.bag.writer import COMPRESSIONS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record")
    parser.add_argument("-a", "--all", action="store_true", help="record every topic")
    parser.add_argument("-e", "--regex", default="",
                        help="also record topics this regex finds in the name")
    parser.add_argument("-x", "--exclude", default="",
                        help="do not record topics (selected by -a/--regex) this regex finds")
    parser.add_argument("--include-hidden-topics", action="store_true",
                        help="-a/--regex also select hidden topics (a name part starting '_')")
    parser.add_argument("-o", "--output", metavar="DIR",
                        help="bag directory (default rosbag2_<UTC time>)")
    parser.add_argument("--compression", choices=tuple(COMPRESSIONS), default="none",
                        help="MCAP chunk compression (default none)")
    parser.add_argument("--flush-interval", type=float, default=1.0, metavar="S",
                        help="write the open chunk at least every S seconds: bounds what a "
                             "crash loses (default 1)")
    parser.add_argument("--max-bag-size", type=int, default=0, metavar="BYTES",
                        help="split into a new storage file before this size (0 = never)")
    parser.add_argument("--max-bag-duration", type=float, default=0.0, metavar="S",
                        help="split after S seconds of log time (0 = never)")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="log times follow /clock instead of the receive time")


def yaml_string(text: str) -> str:
    """``text`` as a single-quoted YAML scalar, so --ros-args keeps it a string."""
    return "'" + text.replace("'", "''") + "'"


def ros_arguments(args: argparse.Namespace) -> list[str]:
    """The recorder's --ros-args for the parsed command line."""
    values: dict[str, str] = {
        "all": "true" if args.all else "false",
        "include_hidden": "true" if args.include_hidden_topics else "false",
        "compression": yaml_string(args.compression),
        "flush_interval": repr(float(args.flush_interval)),
        "max_bag_size": str(args.max_bag_size),
        "max_bag_duration": repr(float(args.max_bag_duration)),
        "use_sim_time": "true" if args.use_sim_time else "false",
    }
    for name in ("regex", "exclude", "output"):
        if getattr(args, name):
            values[name] = yaml_string(getattr(args, name))
    if args.topics:
        values["topics"] = "[" + ", ".join(yaml_string(t) for t in args.topics) + "]"
    out = ["--ros-args"]
    for name, value in values.items():
        out += ["-p", f"{name}:={value}"]
    return out


def run(args: argparse.Namespace) -> int:
    from pronk_ros.ros.recorder_node import NAME, main

    argv: Sequence[str] = [NAME, *ros_arguments(args)]
    return main(list(argv))
