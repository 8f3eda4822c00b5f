"""The text of `pronk bag info`: `ros2 bag info`'s layout plus compression and offered QoS."""

from __future__ import annotations

import time

from pronk_ros.bag.reader import BagSummary

_INDENT = " " * 19  # the width of "Topic information: "


def file_size_text(size: int) -> str:
    """Bytes in rosbag2's style: `512 B`, `4.9 KiB`, `12.0 MiB`."""
    value = float(size)
    units = ("B", "KiB", "MiB", "GiB", "TiB")
    index = 0
    while value >= 1024 and index < len(units) - 1:
        value /= 1024
        index += 1
    return f"{value:.0f} {units[index]}" if index == 0 else f"{value:.1f} {units[index]}"


def _seconds_text(ns: int) -> str:
    seconds, nanoseconds = divmod(ns, 1_000_000_000)
    return f"{seconds}.{nanoseconds:09d}"


def time_point_text(ns: int) -> str:
    """`Apr 17 2024 12:35:37.123456789 (1713350137.123456789)`, local time."""
    seconds, nanoseconds = divmod(ns, 1_000_000_000)
    stamp = time.strftime("%b %e %Y %H:%M:%S", time.localtime(seconds))
    return f"{stamp}.{nanoseconds:09d} ({_seconds_text(ns)})"


def _lines(first: str, rest: list[str]) -> list[str]:
    return [first + (rest[0] if rest else ""), *(_INDENT + line for line in rest[1:])]


def format_bag_info(summary: BagSummary, *, verbose: bool = False) -> str:
    """The report: files, size, storage, distro, duration, start/end, counts, topics, QoS."""
    count = summary.message_count
    chunks = sum(f.chunk_count for f in summary.files)
    compression = ", ".join(summary.compressions) or "none"
    lines = [""]
    lines += _lines("Files:             ", [f.path.name for f in summary.files])
    lines += [
        f"Bag size:          {file_size_text(summary.size_bytes)}",
        f"Storage id:        {summary.metadata.storage_identifier}",
        f"ROS Distro:        {summary.metadata.ros_distro or 'unknown'}",
        f"Compression:       {compression} (MCAP chunks: {chunks})",
    ]
    if count:
        lines += [
            f"Duration:          {_seconds_text(summary.end_ns - summary.start_ns)}s",
            f"Start:             {time_point_text(summary.start_ns)}",
            f"End:               {time_point_text(summary.end_ns)}",
        ]
    else:
        lines += ["Duration:          0.000000000s", "Start:             (no messages)",
                  "End:               (no messages)"]
    lines.append(f"Messages:          {count}")
    topic_lines = []
    for topic in summary.topics:
        meta = topic.metadata
        topic_lines.append(f"Topic: {meta.name} | Type: {meta.type} | "
                           f"Count: {topic.message_count} | "
                           f"Serialization Format: {meta.serialization_format}")
        profiles = meta.offered_qos_profiles
        if verbose:
            topic_lines.append(f"  Type hash: {meta.type_description_hash or '(none)'}")
            topic_lines += [f"  Offered QoS: {p.describe()}" for p in profiles]
        elif profiles:
            distinct = list(dict.fromkeys(p.describe() for p in profiles))
            more = f" (+{len(distinct) - 1} other)" if len(distinct) > 1 else ""
            topic_lines.append(f"  Offered QoS: {len(profiles)} publisher"
                               f"{'s' if len(profiles) > 1 else ''}: {distinct[0]}{more}")
    lines += _lines("Topic information: ", topic_lines)
    return "\n".join(lines) + "\n"
