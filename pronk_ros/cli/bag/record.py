"""Record live topics into a bag until Ctrl-C or SIGTERM (like `ros2 bag record`).

Runs pronk_recorder in this process: topics are discovered as they appear, each subscription
adapts its QoS to the publishers, and Ctrl-C/SIGTERM finalise the bag (exit 0). The bag is a
rosbag2-convention MCAP directory readable by `pronk bag info` and rosbag2-compatible tools.
"""

from __future__ import annotations

import argparse
import signal
from collections.abc import Sequence

from pronk_ros.bag.writer import COMPRESSIONS
from pronk_ros.cli.arguments import exact_names, refuse

#: The standalone recorder's node name (a launch's recorder is pronk_recorder, whose
#: diagnostics the launch summary reads).
NODE_NAME = "pronk_bag_recorder"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record")
    parser.add_argument("--topics", nargs="+", default=[], dest="listed_topics", metavar="T",
                        help="topics to record (ros2 Jazzy's spelling of TOPIC ...)")
    parser.add_argument("-a", "--all", "--all-topics", action="store_true",
                        help="record every topic")
    parser.add_argument("-e", "--regex", default="",
                        help="also record topics this regex finds in the name")
    parser.add_argument("-x", "--exclude", "--exclude-regex", dest="exclude", default="",
                        metavar="REGEX",
                        help="do not record topics (selected by -a/--regex) this regex finds")
    parser.add_argument("--exclude-topics", nargs="+", default=[], metavar="T",
                        help="do not record these topics (selected by -a/--regex)")
    parser.add_argument("--include-hidden-topics", action="store_true",
                        help="-a/--regex also select hidden topics (a name part starting '_')")
    parser.add_argument("-o", "--output", metavar="DIR",
                        help="bag directory (default rosbag2_<UTC time>)")
    parser.add_argument("-s", "--storage", choices=("mcap",), default="mcap",
                        help="storage plugin: mcap only (rosbag2's default)")
    parser.add_argument("-f", "--serialization-format", choices=("cdr",), default="cdr",
                        help="cdr only (rosbag2's default)")
    parser.add_argument("--node-name", default=NODE_NAME,
                        help=f"the recorder's node name (default {NODE_NAME}; a launch's own "
                             "recorder is pronk_recorder)")
    parser.add_argument("--custom-data", nargs="+", default=[], metavar="KEY=VALUE",
                        type=key_value,
                        help="store these pairs in the bag's metadata")
    parser.add_argument("--compression", choices=tuple(COMPRESSIONS), default="none",
                        help="MCAP chunk compression (default none)")
    parser.add_argument("--flush-interval", type=float, default=1.0, metavar="S",
                        help="write the open chunk at least every S seconds: bounds what a "
                             "crash loses (default 1)")
    parser.add_argument("-b", "--max-bag-size", type=int, default=0, metavar="BYTES",
                        help="split into a new storage file before this size (0 = never)")
    parser.add_argument("-d", "--max-bag-duration", type=float, default=0.0, metavar="S",
                        help="split after S seconds of log time (0 = never)")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="log times follow /clock instead of the receive time")
    refuse(parser, "--start-paused", takes_value=False,
           reason="the recorder has no pause: it records from the start until Ctrl-C")
    refuse(parser, "--qos-profile-overrides-path",
           reason="each subscription adapts its QoS to the offered profiles")
    refuse(parser, "--snapshot-mode", takes_value=False,
           reason="no in-memory snapshot buffer: the recorder writes continuously")
    refuse(parser, "--compression-mode", "--compression-format",
           reason="rosbag2 file/message compression is not written; --compression zstd|lz4 "
                  "compresses the MCAP chunks")
    refuse(parser, "--max-cache-size",
           reason="chunks are written when full and every --flush-interval")
    refuse(parser, "--storage-preset-profile", "--storage-config-file",
           reason="the writer has no storage options beyond --compression")
    refuse(parser, "--services", "--exclude-services", reason="service events are not recorded")
    refuse(parser, "--all-services", takes_value=False, reason="service events are not recorded")
    refuse(parser, "--no-discovery", "--include-unpublished-topics", takes_value=False,
           reason="topics are discovered as they appear, and recorded once published")
    refuse(parser, "-p", "--polling-interval",
           reason="topics are discovered as they appear, and recorded once published")


def yaml_string(text: str) -> str:
    """``text`` as a single-quoted YAML scalar, so --ros-args keeps it a string."""
    return "'" + text.replace("'", "''") + "'"


def key_value(text: str) -> str:
    """argparse type: KEY=VALUE with a non-empty KEY."""
    if not text.partition("=")[0] or "=" not in text:
        raise argparse.ArgumentTypeError(f"not KEY=VALUE: {text!r}")
    return text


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
    exclude = "|".join(filter(None, [args.exclude, exact_names(args.exclude_topics)]))
    for name, value in (("regex", args.regex), ("exclude", exclude), ("output", args.output)):
        if value:
            values[name] = yaml_string(value)
    for name, items in (("topics", [*args.topics, *args.listed_topics]),
                        ("custom_data", args.custom_data)):
        if items:
            values[name] = "[" + ", ".join(yaml_string(t) for t in items) + "]"
    out = ["--ros-args", "-r", f"__node:={args.node_name}"]
    for name, value in values.items():
        out += ["-p", f"{name}:={value}"]
    return out


def run(args: argparse.Namespace) -> int:
    from pronk_ros.ros.recorder_node import NAME, main

    argv: Sequence[str] = [NAME, *ros_arguments(args)]
    interrupt = signal.getsignal(signal.SIGINT)
    try:
        return main(list(argv))
    finally:
        # The recorder leaves SIGINT ignored for its process's exit; this process goes on
        # (and its children would inherit the ignored SIGINT).
        signal.signal(signal.SIGINT, interrupt)
