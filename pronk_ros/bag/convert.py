"""Rewrite a bag into a new rosbag2-convention bag (like `ros2 bag convert`): another chunk
compression, a subset of topics, a window of log time, storage files split by size or duration.

Every kept message is copied as recorded: the same bytes, log and publish times (sequence
numbers are BagWriter's per-topic counters). Each kept topic keeps its schema, offered QoS and
type hash, also when only the bag metadata has them; the bag keeps its custom data (e.g. the
scenario) and ROS distro. The new bag is written in a hidden staging directory beside the
output, read back, and only then renamed to the output: it appears complete or not at all.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from pronk_ros.bag.errors import BagError, BagExistsError
from pronk_ros.bag.protection import refuse_output_in_bag
from pronk_ros.bag.reader import (
    BagMessage,
    BagSummary,
    TopicSummary,
    read_bag_summary,
    read_messages,
    select_topics,
    unknown_names,
)
from pronk_ros.bag.writer import COMPRESSIONS, DEFAULT_CHUNK_SIZE, BagWriter

#: Wraps the messages read (and is told how many there are), e.g. in a progress bar.
Progress = Callable[[Iterable[BagMessage], int], Iterable[BagMessage]]

#: The smallest split size: below it each storage file would hold a message or two (rosbag2
#: has a minimum too).
MIN_SPLIT_SIZE_BYTES = 16 * 1024


class ConvertError(BagError, ValueError):
    """Conversion options that do not fit together or do not fit the bag."""


@dataclass(frozen=True)
class ConvertOptions:
    """What to keep and how to write it; times in ns, the window includes both ends.

    The window starts at `start_ns` (since the epoch) or `start_offset_ns` after the bag's first
    message, and ends at `end_ns` or `duration_ns` after its start; by default, the whole bag.
    """

    compression: str = "none"
    #: Keep only these topics; empty = all.
    topics: tuple[str, ...] = ()
    #: Drop topics this regex finds in the name.
    exclude: str = ""
    start_ns: int | None = None
    end_ns: int | None = None
    start_offset_ns: int | None = None
    duration_ns: int | None = None
    split_size_bytes: int | None = None
    split_duration_s: float | None = None
    chunk_size: int = DEFAULT_CHUNK_SIZE

    def __post_init__(self) -> None:
        if self.compression not in COMPRESSIONS:
            raise ConvertError(f"compression must be one of {', '.join(COMPRESSIONS)}; got "
                               f"{self.compression!r}")
        if self.start_ns is not None and self.start_offset_ns is not None:
            raise ConvertError("give a start time or a start offset, not both")
        if self.end_ns is not None and self.duration_ns is not None:
            raise ConvertError("give an end time or a duration, not both")
        for name in ("start_ns", "end_ns", "start_offset_ns"):
            value = getattr(self, name)
            if value is not None and value < 0:
                raise ConvertError(f"{name} must be >= 0; got {value}")
        if self.split_size_bytes is not None and self.split_size_bytes < MIN_SPLIT_SIZE_BYTES:
            raise ConvertError(f"the split size must be at least {MIN_SPLIT_SIZE_BYTES} bytes "
                               f"(0 = no split); got {self.split_size_bytes}")
        if self.duration_ns is not None and self.duration_ns <= 0:
            raise ConvertError(f"duration must be > 0; got {self.duration_ns} ns")
        if self.start_ns is not None and self.end_ns is not None and self.end_ns < self.start_ns:
            raise ConvertError(f"the end time {self.end_ns} ns is before the start time "
                               f"{self.start_ns} ns")
        try:
            re.compile(self.exclude)
        except re.error as exc:
            raise ConvertError(f"invalid exclude regex {self.exclude!r}: {exc}") from None


@dataclass(frozen=True)
class ConvertResult:
    """The new bag, as read back: its storage files and what they hold."""

    path: Path
    files: tuple[str, ...]
    #: (topic, messages) of every topic in the new bag, in the source bag's order.
    topics: tuple[tuple[str, int], ...]
    compression: str
    #: The window of log time that was kept (ns, both ends included); None = everything.
    window: tuple[int, int] | None

    @property
    def message_count(self) -> int:
        return sum(n for _, n in self.topics)


def selected_topics(summary: BagSummary, options: ConvertOptions) -> list[TopicSummary]:
    """The bag's topics that `options` keep, in the bag's order, with metadata completed."""
    by_name = {t.metadata.name: t for t in summary.topics}
    if unknown := unknown_names(summary.topics, options.topics):
        raise ConvertError(f"unknown topic{'s' if len(unknown) > 1 else ''}: "
                           f"{', '.join(unknown)} (the bag has {', '.join(by_name) or 'none'})")
    selected = select_topics(summary.topics, options.topics, options.exclude)
    if not selected:
        raise ConvertError(f"no topic left to convert (the bag has "
                           f"{', '.join(by_name) or 'none'})")
    for topic in selected:
        if topic.metadata.serialization_format != "cdr":
            raise ConvertError(f"{topic.metadata.name}: serialization format "
                               f"{topic.metadata.serialization_format!r} cannot be written "
                               f"(only cdr)")
    return selected


def time_window(summary: BagSummary, options: ConvertOptions) -> tuple[int, int] | None:
    """The window of log time to keep (ns, both ends included), or None for all of it."""
    if (options.start_ns, options.start_offset_ns, options.end_ns,
            options.duration_ns) == (None, None, None, None):
        return None
    if options.start_ns is not None:
        start = options.start_ns
    else:
        start = summary.start_ns + (options.start_offset_ns or 0) if summary.message_count else 0
    if options.end_ns is not None:
        end = options.end_ns
    elif options.duration_ns is not None:
        end = start + options.duration_ns
    else:
        end = max(summary.end_ns, start) if summary.message_count else start
    if end < start:
        raise ConvertError(f"the end time {end} ns is before the start time {start} ns")
    return start, end


def _check_target(target: Path) -> None:
    if target.exists() and (not target.is_dir() or any(target.iterdir())):
        raise BagExistsError(f"{target} already exists and is not an empty directory")


def convert_bag(source: Path, target: Path, options: ConvertOptions,
                progress: Progress | None = None) -> ConvertResult:
    """Write the messages of `source` (a bag directory or `.mcap` file) that `options` keep
    into the new bag directory `target` (which must not exist or be empty). `progress` wraps
    the messages read (with their number), e.g. in a progress bar."""
    source, target = Path(source), Path(target)
    refuse_output_in_bag(source, target, directory=True)
    _check_target(target)
    summary = read_bag_summary(source)
    topics = selected_topics(summary, options)
    window = time_window(summary, options)
    parent = target.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".converting",
                                    dir=parent))
    try:
        staged = staging / target.name
        written = 0
        with BagWriter(staged, compression=options.compression, chunk_size=options.chunk_size,
                       flush_interval_s=None, split_size_bytes=options.split_size_bytes,
                       split_duration_s=options.split_duration_s,
                       ros_distro=summary.metadata.ros_distro,
                       custom_data=summary.metadata.custom_data) as writer:
            for topic in topics:
                meta = topic.metadata
                writer.add_topic(meta.name, meta.type, meta.offered_qos_profiles,
                                 meta.type_description_hash, definition=topic.definition)
            lo, hi = window if window is not None else (0, 2**64)
            messages: Iterable[BagMessage] = read_messages(
                source, topics=[t.metadata.name for t in topics])
            if progress is not None:
                messages = progress(messages, sum(t.message_count for t in topics))
            for message in messages:
                if lo <= message.log_time_ns <= hi:
                    writer.write(message.topic, message.data, message.log_time_ns,
                                 message.publish_time_ns)
                    written += 1
        check = read_bag_summary(staged)
        if check.warnings or check.message_count != written:
            raise BagError(f"the converted bag does not read back: "
                           f"{'; '.join(check.warnings) or f'{check.message_count} messages'}"
                           f", {written} written")
        _check_target(target)  # nothing appeared there meanwhile
        os.rename(staged, target)  # onto an empty directory, too
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return ConvertResult(
        path=target,
        files=tuple(f.path.name for f in check.files),
        topics=tuple((t.metadata.name, t.message_count) for t in check.topics),
        compression=options.compression,
        window=window,
    )
