"""Open a bag directory or a bare `.mcap` file for the project's own tools (info, play, export).

Every storage file is checked before use: start and end magic, the footer, the summary CRC and
the statistics record. A file a killed writer left behind (no footer) is refused with a hint to
run `pronk bag recover`; any other damage becomes a one-line BagFormatError.
"""

from __future__ import annotations

import re
import struct
import zlib
from collections.abc import Collection, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from functools import cached_property
from itertools import chain
from pathlib import Path
from typing import BinaryIO

from mcap.reader import SeekingReader
from mcap.records import Header
from mcap.summary import Summary

from pronk_ros.bag.errors import BagError, BagFormatError, BagNotFoundError
from pronk_ros.bag.metadata import (
    METADATA_FILENAME,
    METADATA_RECORD_KEY,
    METADATA_RECORD_NAME,
    NO_MESSAGES_START_NS,
    BagMetadata,
    FileInformation,
    TopicInformation,
    TopicMetadata,
    parse_serialized_metadata,
    read_metadata_file,
)
from pronk_ros.bag.qos import parse_qos_profiles
from pronk_ros.bag.schema import MessageDefinition

MAGIC = b"\x89MCAP0\r\n"
# Footer record: opcode, length 20, summary start, summary offset start, summary CRC.
_FOOTER = struct.Struct("<BQQQI")
_FOOTER_OPCODE = 0x02
_HEADER_OPCODE = 0x01
_SPLIT_INDEX = re.compile(r"_(\d+)\.mcap$")


@dataclass(frozen=True)
class TopicSummary:
    """A topic of a bag: what was recorded about it, how many messages, and its schema."""

    metadata: TopicMetadata
    message_count: int
    definition: MessageDefinition


@dataclass(frozen=True)
class FileSummary:
    """One storage file, from its summary section (times in ns since the epoch)."""

    path: Path
    size_bytes: int
    profile: str
    library: str
    message_count: int
    start_ns: int
    end_ns: int
    chunk_count: int
    #: Distinct chunk compressions ("none", "zstd", "lz4"), in first-use order.
    compressions: tuple[str, ...]
    topics: tuple[TopicSummary, ...]
    #: The text of the file's last `rosbag2` metadata record, if it has one (parsed only when
    #: asked for: a split bag has one per file, each listing the files before it).
    record_text: str | None

    @cached_property
    def record_metadata(self) -> BagMetadata | None:
        """The file's last `rosbag2` metadata record, if it has one."""
        return None if self.record_text is None else parse_serialized_metadata(self.record_text)

    def information(self) -> FileInformation:
        """This file's entry in a bag metadata `files` list."""
        if self.message_count == 0:
            return FileInformation(self.path.name, NO_MESSAGES_START_NS, 0, 0)
        return FileInformation(self.path.name, self.start_ns, self.end_ns - self.start_ns,
                               self.message_count)


@dataclass(frozen=True)
class BagSummary:
    """A whole bag: its metadata, its storage files and its topics (counts from the files)."""

    path: Path
    metadata: BagMetadata
    files: tuple[FileSummary, ...]
    topics: tuple[TopicSummary, ...]
    #: Disagreements between metadata.yaml and the storage files.
    warnings: tuple[str, ...] = ()

    @property
    def size_bytes(self) -> int:
        return sum(f.size_bytes for f in self.files)

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.files)

    @property
    def start_ns(self) -> int:
        return min((f.start_ns for f in self.files if f.message_count),
                   default=NO_MESSAGES_START_NS)

    @property
    def end_ns(self) -> int:
        return max((f.end_ns for f in self.files if f.message_count), default=self.start_ns)

    @property
    def compressions(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(c for f in self.files for c in f.compressions))


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: serialized CDR `data`, receive (log) and source (publish) times."""

    topic: str
    type_name: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    sequence: int


@contextmanager
def _corruption_as_format_error(path: Path) -> Iterator[None]:
    """Turn whatever a damaged file makes the mcap library raise into one BagFormatError."""
    try:
        yield
    except BagError:
        raise
    except OSError as exc:
        raise BagFormatError(f"cannot read {path}: {exc.strerror or exc}") from None
    except Exception as exc:  # a corrupt record can fail in struct, zstd, lz4, utf-8, ...
        text = str(exc).splitlines()[0] if str(exc) else ""
        raise BagFormatError(f"{path} is corrupt ({type(exc).__name__}: {text})") from None


def _check_framing(path: Path, stream: BinaryIO) -> None:
    """Refuse a file without MCAP magic at both ends or whose footer/summary CRC is wrong."""
    size = stream.seek(0, 2)
    stream.seek(0)
    if stream.read(len(MAGIC)) != MAGIC:
        raise BagFormatError(f"{path} is not an MCAP file (bad start magic)")
    if size < 2 * len(MAGIC) + _FOOTER.size:
        raise BagFormatError(f"{path} is truncated ({size} bytes, no footer); if its writer "
                             f"was killed, run `pronk bag recover`")
    footer_start = size - len(MAGIC) - _FOOTER.size
    stream.seek(footer_start)
    tail = stream.read(_FOOTER.size + len(MAGIC))
    opcode, length, summary_start, _summary_offset, crc = _FOOTER.unpack(tail[:_FOOTER.size])
    if tail[_FOOTER.size:] != MAGIC or opcode != _FOOTER_OPCODE or length != 20:
        raise BagFormatError(f"{path} has no valid footer (truncated? if its writer was "
                             f"killed, run `pronk bag recover`)")
    if not (0 == summary_start or len(MAGIC) < summary_start <= footer_start):
        raise BagFormatError(f"{path} has an invalid summary offset {summary_start}")
    if crc:
        covered_start = summary_start or footer_start
        stream.seek(covered_start)
        covered = stream.read(footer_start + _FOOTER.size - 4 - covered_start)
        if zlib.crc32(covered) != crc:
            raise BagFormatError(f"{path} has a corrupt summary (CRC mismatch)")
    stream.seek(0)  # SeekingReader expects the start magic next


def _topic_summaries(summary: Summary) -> list[TopicSummary]:
    assert summary.statistics is not None
    counts = summary.statistics.channel_message_counts
    topics = []
    for channel_id, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        if schema is None:
            raise BagFormatError(f"channel {channel.topic} has no schema (id "
                                 f"{channel.schema_id})")
        metadata = TopicMetadata(
            name=channel.topic,
            type=schema.name,
            serialization_format=channel.message_encoding,
            offered_qos_profiles=parse_qos_profiles(channel.metadata.get("offered_qos_profiles")),
            type_description_hash=channel.metadata.get("topic_type_hash", ""),
        )
        definition = MessageDefinition(schema.encoding, schema.data.decode("utf-8"))
        topics.append(TopicSummary(metadata, counts.get(channel_id, 0), definition))
    return topics


def read_file_summary(path: Path) -> FileSummary:
    """Summarize one storage file from its summary section (nothing else is read)."""
    path = Path(path)
    if not path.is_file():
        raise BagNotFoundError(f"{path} does not exist or is not a file")
    with _corruption_as_format_error(path), path.open("rb") as stream:
        _check_framing(path, stream)
        reader = SeekingReader(stream, validate_crcs=True)
        header = reader.get_header()
        assert isinstance(header, Header)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise BagFormatError(f"{path} has no summary statistics; run `pronk bag recover`")
        records = [m for m in reader.iter_metadata() if m.name == METADATA_RECORD_NAME]
        record_text = records[-1].metadata.get(METADATA_RECORD_KEY) if records else None
        stats = summary.statistics
        return FileSummary(
            path=path,
            size_bytes=stream.seek(0, 2),
            profile=header.profile,
            library=header.library,
            message_count=stats.message_count,
            start_ns=stats.message_start_time,
            end_ns=stats.message_end_time,
            chunk_count=len(summary.chunk_indexes),
            compressions=tuple(dict.fromkeys(c.compression or "none"
                                             for c in summary.chunk_indexes)),
            topics=tuple(_topic_summaries(summary)),
            record_text=record_text,
        )


def storage_files(bag_dir: Path) -> list[Path]:
    """The `.mcap` files of a bag directory, in split order (`_0`, `_1`, ..., then by name)."""
    def key(path: Path) -> tuple[int, str]:
        match = _SPLIT_INDEX.search(path.name)
        return (int(match[1]) if match else 2**31, path.name)

    return sorted((p for p in bag_dir.glob("*.mcap") if p.is_file()), key=key)


def merged_topics(files: Collection[FileSummary]) -> list[TopicSummary]:
    """Topics of several storage files, by first appearance, message counts summed."""
    merged: dict[str, TopicSummary] = {}
    for file in files:
        for topic in file.topics:
            known = merged.get(topic.metadata.name)
            if known is None:
                merged[topic.metadata.name] = topic
            else:
                merged[topic.metadata.name] = TopicSummary(
                    known.metadata, known.message_count + topic.message_count, known.definition)
    return list(merged.values())


def absolute_name(name: str) -> str:
    """A topic name made absolute (`a/b` -> `/a/b`)."""
    return name if name.startswith("/") else "/" + name


def unknown_names(topics: Iterable[TopicSummary], names: Iterable[str]) -> list[str]:
    """The (absolute) `names` that are not topics of `topics`."""
    known = {t.metadata.name for t in topics}
    return [n for n in map(absolute_name, names) if n not in known]


def select_topics(topics: Iterable[TopicSummary], names: Collection[str],
                  exclude: str = "") -> list[TopicSummary]:
    """`topics` (in their order) named in `names` (all when empty) whose name does not match
    the regex `exclude`."""
    listed = {absolute_name(n) for n in names}
    return [t for t in topics if (not listed or t.metadata.name in listed)
            and not (exclude and re.search(exclude, t.metadata.name))]


def completed_topics(topics: Iterable[TopicSummary],
                     described: Iterable[BagMetadata | None]) -> list[TopicSummary]:
    """`topics` whose empty type hash or offered QoS is filled from the first of `described`
    (bag metadata, read only if a topic lacks one) that has it for the same topic and type.

    rosbags, for one, keeps the type hash out of its MCAP channels: only metadata.yaml and the
    `rosbag2` record carry it.
    """
    topics = list(topics)
    if all(t.metadata.type_description_hash and t.metadata.offered_qos_profiles
           for t in topics):
        return topics  # nothing to fill: `described` (maybe parsed lazily) is not looked at
    known: dict[tuple[str, str], list[TopicMetadata]] = {}
    for metadata in described:
        for info in metadata.topics_with_message_count if metadata else ():
            meta = info.topic_metadata
            known.setdefault((meta.name, meta.type), []).append(meta)
    completed = []
    for topic in topics:
        meta = topic.metadata
        others = known.get((meta.name, meta.type), [])
        type_hash = meta.type_description_hash or next(
            (o.type_description_hash for o in others if o.type_description_hash), "")
        qos = meta.offered_qos_profiles or next(
            (o.offered_qos_profiles for o in others if o.offered_qos_profiles), ())
        completed.append(replace(topic, metadata=replace(
            meta, type_description_hash=type_hash, offered_qos_profiles=qos)))
    return completed


def bag_metadata_of(files: Collection[FileSummary],
                    fallback: BagMetadata | None = None) -> BagMetadata:
    """The metadata.yaml content that describes these storage files.

    The ROS distro and custom data come from the files' last `rosbag2` record, else from
    `fallback` (e.g. an old metadata.yaml); a type hash or QoS missing from the channels from
    the records (newest first), then `fallback`.
    """
    infos = [f.information() for f in files]
    counted = [f for f in files if f.message_count]
    start = min((f.start_ns for f in counted), default=NO_MESSAGES_START_NS)
    end = max((f.end_ns for f in counted), default=start)
    records = [f.record_metadata for f in files if f.record_metadata is not None]
    origin = records[-1] if records else fallback
    topics = completed_topics(merged_topics(files), [*reversed(records), fallback])
    return BagMetadata(
        starting_time_ns=start,
        duration_ns=end - start,
        message_count=sum(f.message_count for f in files),
        topics_with_message_count=tuple(TopicInformation(t.metadata, t.message_count)
                                        for t in topics),
        relative_file_paths=tuple(i.path for i in infos),
        files=tuple(infos),
        custom_data=dict(origin.custom_data) if origin else {},
        ros_distro=origin.ros_distro if origin else "",
    )


def _consistency_warnings(metadata: BagMetadata, files: Collection[FileSummary],
                          topics: Collection[TopicSummary]) -> list[str]:
    warnings = []
    actual = sum(f.message_count for f in files)
    if metadata.message_count != actual:
        warnings.append(f"{METADATA_FILENAME} says {metadata.message_count} messages, the "
                        f"storage files hold {actual}")
    counts = {t.metadata.name: t.message_count for t in topics}
    for info in metadata.topics_with_message_count:
        have = counts.get(info.topic_metadata.name, 0)
        if info.message_count != have:
            warnings.append(f"{METADATA_FILENAME} says {info.message_count} messages on "
                            f"{info.topic_metadata.name}, the storage files hold {have}")
    return warnings


def read_bag_summary(path: Path) -> BagSummary:
    """Summarize a bag directory (via its metadata.yaml) or a bare `.mcap` file."""
    path = Path(path)
    if path.is_dir():
        metadata = read_metadata_file(path)
        if metadata.storage_identifier != "mcap":
            raise BagFormatError(f"{path}: storage {metadata.storage_identifier!r} is not "
                                 f"supported (only mcap)")
        if metadata.compression_mode:
            raise BagFormatError(f"{path}: rosbag2 {metadata.compression_mode} compression "
                                 f"is not supported (only MCAP chunk compression)")
        paths = [path / Path(p).name for p in metadata.relative_file_paths]
        if missing := [p.name for p in paths if not p.is_file()]:
            raise BagNotFoundError(f"{path}: storage files listed in {METADATA_FILENAME} are "
                                   f"missing: {', '.join(missing)}")
        files = tuple(read_file_summary(p) for p in paths)
        by_name = {t.metadata.name: t for t in merged_topics(files)}
        # metadata.yaml's topic order (what ros2 bag info shows), then topics only in files.
        ordered = [by_name.pop(t.topic_metadata.name) for t in metadata.topics_with_message_count
                   if t.topic_metadata.name in by_name]
        records = (f.record_metadata for f in reversed(files))  # parsed only if needed
        topics = tuple(completed_topics((*ordered, *by_name.values()),
                                        chain([metadata], records)))
        warnings = _consistency_warnings(metadata, files, topics)
        return BagSummary(path, metadata, files, topics, tuple(warnings))
    if not path.exists():
        raise BagNotFoundError(f"{path} does not exist")
    file = read_file_summary(path)
    return BagSummary(path, bag_metadata_of([file]), (file,),
                      tuple(completed_topics(file.topics, [file.record_metadata])))


def read_messages(path: Path, topics: Collection[str] | None = None) -> Iterator[BagMessage]:
    """Messages of a bag directory or `.mcap` file: file by file, each in log-time order."""
    summary = read_bag_summary(path)
    wanted = None if topics is None else set(topics)
    for file in summary.files:
        with _corruption_as_format_error(file.path), file.path.open("rb") as stream:
            reader = SeekingReader(stream, validate_crcs=True)
            for schema, channel, message in reader.iter_messages(topics=wanted):
                yield BagMessage(channel.topic, schema.name if schema else "", message.data,
                                 message.log_time, message.publish_time, message.sequence)
