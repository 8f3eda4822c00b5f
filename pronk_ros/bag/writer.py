"""Write rosbag2-convention MCAP bags: a directory with `metadata.yaml` and `<name>_<i>.mcap`.

Layout of each storage file (as rosbag2_storage_mcap writes it): header profile `ros2`; a
`rosbag2` metadata record; chunks holding schemas, channels and messages, each chunk followed by
its message indexes; at close a second `rosbag2` metadata record (readers use the last), then the
summary (schemas, channels, statistics, chunk and metadata indexes) and the footer. Chunks carry
the CRC of their uncompressed data; zstd compresses at level 1 and lz4 at its default, the levels
of rosbag2's MCAP writer (`compressionLevel: Default`).

Crash safety: a chunk is written (and the stream flushed to the OS) when it is full and at least
every `flush_interval_s` by a background thread, so a SIGKILL loses at most the messages written
in the last `flush_interval_s` (plus the time to compress one chunk). `pronk bag recover` rebuilds
indexes, summary, footer and `metadata.yaml` from what reached the file.
"""

from __future__ import annotations

import contextlib
import errno
import re
import struct
import threading
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import BinaryIO

import lz4.frame
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import LIBRARY_IDENTIFIER, MCAP0_MAGIC

from pronk_ros import __version__
from pronk_ros.bag.errors import BagError, BagExistsError, BagFormatError, UnknownTopicError
from pronk_ros.bag.metadata import (
    METADATA_RECORD_KEY,
    METADATA_RECORD_NAME,
    NO_MESSAGES_START_NS,
    BagMetadata,
    FileInformation,
    TopicInformation,
    TopicMetadata,
    serialized_metadata,
    write_metadata_file,
)
from pronk_ros.bag.qos import QosProfile, qos_profiles_yaml
from pronk_ros.bag.reader import FileSummary, merged_topics, read_file_summary, storage_files
from pronk_ros.bag.schema import TYPE_NAME_PATTERN, MessageDefinition, message_definition

#: rosbag2's default MCAP chunk size [bytes].
DEFAULT_CHUNK_SIZE = 768 * 1024
#: Chunk compressions by name, and what a chunk record says of each.
COMPRESSIONS: dict[str, str] = {"none": "", "zstd": "zstd", "lz4": "lz4"}
#: zstd level of chunk compression: rosbag2's (mcap's C++ writer maps `Default` to 1).
ZSTD_LEVEL = 1
LIBRARY = f"pronk_ros/{__version__}; {LIBRARY_IDENTIFIER}"
TYPE_HASH_PATTERN = re.compile(r"(RIHS01_[0-9a-f]{64})?")

# Records packed here, up to their variable part; a record's length field counts the bytes
# after the opcode and itself (_PREFIX). Message: opcode, length, channel id, sequence, log and
# publish time (what a message adds to a chunk beyond its payload). Chunk: opcode, length, start
# and end time, uncompressed size and CRC, length of the compression name (then the name and the
# compressed size). Message index: opcode, length, channel id, length of the entries.
_PREFIX = 9
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_OVERHEAD = _MESSAGE_HEAD.size
_OP_MESSAGE, _MESSAGE_FIELDS = int(Opcode.MESSAGE), _MESSAGE_OVERHEAD - _PREFIX
_pack_message_head = _MESSAGE_HEAD.pack
_CHUNK_HEAD = struct.Struct("<BQQQQII")
_INDEX_HEAD = struct.Struct("<BQHI")
_FOOTER_HEAD = struct.Struct("<BQQQ")
_U64_FIELD = struct.Struct("<Q")
# Bytes a message adds to its chunk's message index (log time, offset).
_INDEX_ENTRY = 16
# Upper bounds of what closing a file adds besides the repeated schemas and channels: data end,
# statistics, metadata index, summary offsets, footer, magic; per chunk its chunk index; per
# topic its entry in the closing rosbag2 record (plus its QoS YAML).
_CLOSE_BASE, _CLOSE_PER_CHUNK, _CLOSE_PER_TOPIC = 512, 128, 320
# A chunk record's fields besides its data, and a message index record's besides its entries.
_CHUNK_FIELDS, _INDEX_FIELDS = 64, _INDEX_HEAD.size
_U64 = 2**64
_U32_MASK = 2**32 - 1


def _record(record: McapRecord) -> bytes:
    """One record serialized by the mcap library."""
    builder = RecordBuilder()
    record.write(builder)
    data: bytes = builder.end()
    return data


class StorageFileWriter:
    """One MCAP storage file in the rosbag2 convention; chunk boundaries are chosen here.

    `open_metadata` is embedded as the `rosbag2` record at open; `close(metadata)` embeds the
    final one. Thread-unsafe: `BagWriter` serializes access.

    The per-message records (message, chunk, message index) are packed here, as one struct each,
    because the mcap library's `Writer` spends most of a small message's write in building them;
    every other record is the library's. The file is what that `Writer` writes when it is
    flushed at the same chunk boundaries (tests/bag/test_writer.py compares them byte for byte).
    """

    def __init__(self, path: Path, *, open_metadata: BagMetadata, compression: str = "none",
                 chunk_size: int = DEFAULT_CHUNK_SIZE) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(f"compression must be one of {', '.join(COMPRESSIONS)}; "
                           f"got {compression!r}")
        if chunk_size <= 0:
            raise BagError(f"chunk_size must be > 0 bytes; got {chunk_size}")
        try:
            self._stream: BinaryIO = open(path, "xb")  # closed in close()
        except FileExistsError:
            raise BagExistsError(f"{path} already exists") from None
        self.path = path
        self.chunk_size = chunk_size
        self._compression = COMPRESSIONS[compression].encode()
        self._compress = _compressor(compression)
        self._chunk = bytearray()  # the open chunk's records, uncompressed
        self._chunk_start_ns, self._chunk_end_ns = _U64, -1
        # Per channel id (index 0 unused): the open chunk's message index, flat (time, offset).
        self._indexes: list[list[int]] = [[]]
        self._indexed: list[int] = []  # channel ids in the order of their first message
        self._schemas: list[Schema] = []
        self._schema_ids: dict[str, tuple[int, MessageDefinition]] = {}
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._channel_counts: dict[int, int] = {}
        self.message_count = 0
        self._flushed_count = 0
        self._flushed_start_ns, self._flushed_end_ns = _U64, -1
        self._stream.write(MCAP0_MAGIC)
        self._stream.write(_record(Header(profile="ros2", library=LIBRARY)))
        self._add_metadata_record(open_metadata)
        self._stream.flush()
        self.flushed_bytes = self._stream.tell()
        # What close() will add; the closing rosbag2 record is at least the opening one.
        self._close_reserve = _CLOSE_BASE + self.flushed_bytes
        self.closed = False

    def _add_metadata_record(self, metadata: BagMetadata) -> None:
        record = _record(Metadata(name=METADATA_RECORD_NAME, metadata={
            METADATA_RECORD_KEY: serialized_metadata(metadata)}))
        self._metadata_indexes.append(MetadataIndex(offset=self._stream.tell(),
                                                    length=len(record),
                                                    name=METADATA_RECORD_NAME))
        self._stream.write(record)

    def add_topic(self, topic: TopicMetadata, definition: MessageDefinition) -> int:
        """Register the schema (once per type) and the channel; return the channel id."""
        known = self._schema_ids.get(topic.type)
        if known is None:
            schema = Schema(id=len(self._schemas) + 1, name=topic.type,
                            encoding=definition.encoding,
                            data=definition.text.encode("utf-8"))
            self._schemas.append(schema)
            self._schema_ids[topic.type] = (schema.id, definition)
            record = _record(schema)
            self._chunk += record
            self._close_reserve += len(record)  # repeated in the summary
            schema_id = schema.id
        elif known[1] != definition:
            raise BagError(f"type {topic.type} is already in {self.path.name} with another "
                           f"definition")
        else:
            schema_id = known[0]
        metadata = {"offered_qos_profiles": qos_profiles_yaml(topic.offered_qos_profiles),
                    "topic_type_hash": topic.type_description_hash}
        channel = Channel(id=len(self._channels) + 1, topic=topic.name,
                          message_encoding=topic.serialization_format, schema_id=schema_id,
                          metadata=metadata)
        self._channels.append(channel)
        self._indexes.append([])
        record = _record(channel)
        self._chunk += record
        self._close_reserve += len(record) + _CLOSE_PER_TOPIC + len(topic.name) + len(
            topic.type) + len(metadata["offered_qos_profiles"])
        return channel.id

    def write(self, channel_id: int, data: bytes, log_time_ns: int, publish_time_ns: int,
              sequence: int) -> None:
        """Append one message to the open chunk; write the chunk once it reaches chunk_size."""
        chunk = self._chunk
        offset = len(chunk)
        try:
            chunk += _pack_message_head(_OP_MESSAGE, _MESSAGE_FIELDS + len(data), channel_id,
                                        sequence, log_time_ns, publish_time_ns)
        except struct.error:
            raise BagError(f"message times must be in [0, 2**64) ns; got log {log_time_ns}, "
                           f"publish {publish_time_ns}") from None
        chunk += data
        index = self._indexes[channel_id]
        if not index:
            self._indexed.append(channel_id)
        index += (log_time_ns, offset)
        if log_time_ns < self._chunk_start_ns:
            self._chunk_start_ns = log_time_ns
        if log_time_ns > self._chunk_end_ns:
            self._chunk_end_ns = log_time_ns
        self.message_count += 1
        if len(chunk) >= self.chunk_size:
            self.flush()

    def flush(self) -> None:
        """Write the open chunk (if it holds messages) and its indexes; flush to the OS."""
        if self.message_count == self._flushed_count:
            return
        stream, data = self._stream, self._chunk
        start, end = self._chunk_start_ns, self._chunk_end_ns
        compressed = self._compress(data)
        chunk_start = stream.tell()
        name = self._compression
        length = _CHUNK_HEAD.size - _PREFIX + len(name) + _U64_FIELD.size + len(compressed)
        stream.write(_CHUNK_HEAD.pack(Opcode.CHUNK, length, start, end, len(data),
                                      zlib.crc32(data), len(name))
                     + name + _U64_FIELD.pack(len(compressed)))
        stream.write(compressed)
        index_start = stream.tell()
        offsets: dict[int, int] = {}
        indexes = bytearray()
        for channel_id in self._indexed:
            entries = self._indexes[channel_id]
            size = 8 * len(entries)
            offsets[channel_id] = index_start + len(indexes)
            indexes += _INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, _INDEX_HEAD.size - _PREFIX + size,
                                        channel_id, size)
            indexes += struct.pack(f"<{len(entries)}Q", *entries)
            self._channel_counts[channel_id] = (self._channel_counts.get(channel_id, 0)
                                                + len(entries) // 2)
            self._indexes[channel_id] = []
        stream.write(indexes)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_start,
            chunk_length=index_start - chunk_start, message_index_offsets=offsets,
            message_index_length=len(indexes), compression=self._compression.decode(),
            compressed_size=len(compressed), uncompressed_size=len(data)))
        stream.flush()
        self.flushed_bytes = stream.tell()
        self._chunk = bytearray()
        self._indexed = []
        self._flushed_start_ns = min(self._flushed_start_ns, start)
        self._flushed_end_ns = max(self._flushed_end_ns, end)
        self._chunk_start_ns, self._chunk_end_ns = _U64, -1
        self._flushed_count = self.message_count
        self._close_reserve += _CLOSE_PER_CHUNK + 10 * len(self._channels)

    @property
    def pending_messages(self) -> int:
        """Messages in the open chunk."""
        return self.message_count - self._flushed_count

    @property
    def pending_bytes(self) -> int:
        """Uncompressed bytes of the open chunk."""
        return len(self._chunk)

    @property
    def start_ns(self) -> int:
        """The earliest log time written (0 before the first message)."""
        start = min(self._flushed_start_ns, self._chunk_start_ns)
        return 0 if start == _U64 else start

    @property
    def end_ns(self) -> int:
        """The latest log time written (0 before the first message)."""
        return max(self._flushed_end_ns, self._chunk_end_ns, 0)

    @property
    def size_estimate(self) -> int:
        """The file's size if closed now, estimated high (the open chunk uncompressed)."""
        open_chunk = 0
        pending = self.message_count - self._flushed_count
        if pending:
            channels = len(self._channels)
            open_chunk = (len(self._chunk) + _INDEX_ENTRY * pending + _CHUNK_FIELDS
                          + _INDEX_FIELDS * channels + _CLOSE_PER_CHUNK + 10 * channels)
        return self.flushed_bytes + open_chunk + self._close_reserve

    def information(self) -> FileInformation:
        """This file's entry in the bag metadata `files` list."""
        if self.message_count == 0:
            return FileInformation(self.path.name, NO_MESSAGES_START_NS, 0, 0)
        return FileInformation(self.path.name, self.start_ns, self.end_ns - self.start_ns,
                               self.message_count)

    def close(self, metadata: BagMetadata) -> None:
        """Write the last chunk, the final `rosbag2` record, the summary and the footer."""
        if self.closed:
            return
        self.closed = True
        try:
            self.flush()
            self._add_metadata_record(metadata)
            self._finish()
        finally:
            self._stream.close()

    def abandon(self) -> None:
        """Close the file as it is, after a failed write (`pronk bag recover` rebuilds it)."""
        self.closed = True
        with contextlib.suppress(OSError):  # the write that failed is the error reported
            self._stream.close()

    def _finish(self) -> None:
        """Data end, the summary (as the mcap library's `Writer.finish` lays it out, without
        offsets to empty groups), footer."""
        stream = self._stream
        stream.write(_record(DataEnd(data_section_crc=0)))
        summary_start = stream.tell()
        summary = RecordBuilder()
        offsets: list[SummaryOffset] = []
        statistics = Statistics(
            message_count=self.message_count, schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=0,
            metadata_count=len(self._metadata_indexes), chunk_count=len(self._chunk_indexes),
            message_start_time=self.start_ns, message_end_time=self.end_ns,
            channel_message_counts=self._channel_counts)
        groups: list[tuple[Opcode, Sequence[McapRecord]]] = [
            (Opcode.SCHEMA, self._schemas), (Opcode.CHANNEL, self._channels),
            (Opcode.STATISTICS, [statistics]), (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, []), (Opcode.METADATA_INDEX, self._metadata_indexes)]
        for opcode, records in groups:
            if not records:  # no offset to an empty group (the mcap library writes one, its
                continue     # C++ library does not; pymcap-cli's doctor flags it)
            group_start = summary.count
            for record in records:
                record.write(summary)
            offsets.append(SummaryOffset(group_opcode=opcode,
                                         group_start=summary_start + group_start,
                                         group_length=summary.count - group_start))
        offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        crc = zlib.crc32(_FOOTER_HEAD.pack(Opcode.FOOTER, 20, summary_start, offset_start),
                         zlib.crc32(data))
        stream.write(data)
        stream.write(_record(Footer(summary_start=summary_start,
                                    summary_offset_start=offset_start, summary_crc=crc)))
        stream.write(MCAP0_MAGIC)


def _compressor(compression: str) -> Callable[[bytearray], bytes | bytearray]:
    """Chunk compression: zstd with one reused context, lz4 frames, or none."""
    if compression == "zstd":
        return zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress
    if compression == "lz4":
        compress: Callable[[bytearray], bytes] = lz4.frame.compress
        return compress
    return lambda data: data


class _Topic:
    """Per-topic state of a BagWriter (mutable, slots for a cheap `write`)."""

    __slots__ = ("metadata", "definition", "channel_id", "message_count")

    def __init__(self, metadata: TopicMetadata, definition: MessageDefinition) -> None:
        self.metadata = metadata
        self.definition = definition
        self.channel_id = 0
        #: All files (with the earlier splits' when appending): the next message's sequence
        #: number, mod 2**32.
        self.message_count = 0


def describe_failure(exc: BaseException) -> str:
    """An exception as one line; an OSError with its errno name (``... (ENOSPC)``)."""
    if isinstance(exc, OSError) and exc.errno is not None:
        return f"{exc.strerror or exc} ({errno.errorcode.get(exc.errno, exc.errno)})"
    return str(exc) or type(exc).__name__


def earlier_splits(path: Path) -> tuple[FileSummary, ...]:
    """The storage files already in the bag directory ``path`` that a new split follows, ()
    when it holds none. Files a killed writer left unfinished are recovered first (as `pronk
    bag recover` does: the original kept as `<file>.orig`); one with no message to recover is
    moved aside to `<file>.orig`, so that every remaining file reads."""
    from pronk_ros.bag.recover import recover_bag

    if not path.is_dir() or not storage_files(path):
        return ()
    recover_bag(path)
    summaries = []
    for file in storage_files(path):
        try:
            summaries.append(read_file_summary(file))
        except BagFormatError:
            backup = file.with_name(file.name + ".orig")
            if backup.exists():
                raise BagExistsError(f"{backup} exists (from an earlier recovery?); move it "
                                     f"away") from None
            file.replace(backup)
    return tuple(summaries)


def create_bag_directory(path: Path) -> None:
    """Create the directory of a new bag (or accept an empty one); BagExistsError if it holds
    anything, BagError with the reason if it cannot be created or written."""
    path = Path(path)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise BagExistsError(f"{path} already exists and is not an empty directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".pronk_write_probe"
        probe.touch()
        probe.unlink()
    except OSError as exc:
        raise BagError(f"cannot write a bag at {path}: {exc.strerror or exc}") from None


class BagWriter:
    """Record serialized CDR messages into a new rosbag2-convention bag directory.

    Parameters
    ----------
    path
        The bag directory `.../<name>/`; it must not exist or be empty. Storage files are
        `<name>_0.mcap`, `<name>_1.mcap`, ...
    compression
        MCAP chunk compression: "none" (rosbag2's default), "zstd" or "lz4".
    chunk_size
        Uncompressed chunk size [bytes] at which a chunk is written.
    flush_interval_s
        A background thread writes the open chunk at least this often [s], which bounds what a
        SIGKILL loses; None writes chunks only when full.
    split_size_bytes, split_duration_s
        Start a new storage file before a message would make the current one exceed this size
        once closed (the open chunk counted uncompressed, so compressed files end up smaller), or
        when a message's receive time is more than this after the file's first message (rosbag2's
        `max_bagfile_size` and `max_bagfile_duration`). A file holds at least one message.
    ros_distro, custom_data
        Stored in the bag metadata.
    append
        A bag directory that already holds storage files (a recorder killed mid-run and
        respawned) is continued instead of refused: its files are recovered if unfinished
        (`earlier_splits`) and new messages go to a new split after them; `metadata.yaml` then
        lists every file and sums the counts.

    `write` is safe to call from several threads. Call `close` from normal control flow (after
    `spin` returns on SIGINT/SIGTERM), not from inside a signal handler.
    """

    def __init__(self, path: Path, *, compression: str = "none",
                 chunk_size: int = DEFAULT_CHUNK_SIZE, flush_interval_s: float | None = 1.0,
                 split_size_bytes: int | None = None, split_duration_s: float | None = None,
                 ros_distro: str = "jazzy", custom_data: Mapping[str, str] | None = None,
                 append: bool = False) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(f"compression must be one of {', '.join(COMPRESSIONS)}; "
                           f"got {compression!r}")
        for name, value in (("chunk_size", chunk_size), ("flush_interval_s", flush_interval_s),
                            ("split_size_bytes", split_size_bytes),
                            ("split_duration_s", split_duration_s)):
            if value is not None and not value > 0:
                raise BagError(f"{name} must be > 0; got {value!r}")
        path = Path(path)
        self._earlier = earlier_splits(path) if append else ()
        self._earlier_counts = {t.metadata.name: t.message_count
                                for t in merged_topics(self._earlier)}
        if not self._earlier:
            create_bag_directory(path)
        self.path = path
        self.compression = compression
        self.chunk_size = chunk_size
        self.flush_interval_s = flush_interval_s
        self.split_size_bytes = split_size_bytes
        self._split_duration_ns = (None if split_duration_s is None
                                   else round(split_duration_s * 1e9))
        self._splitting = split_size_bytes is not None or split_duration_s is not None
        self.ros_distro = ros_distro
        self.custom_data = dict(custom_data or {})
        self._topics: dict[str, _Topic] = {}
        self._files: list[FileInformation] = []
        self._lock = threading.Lock()
        self._closed = False
        self._failure: BaseException | None = None
        self._file = self._open_file()
        self._stop = threading.Event()
        self._flusher: threading.Thread | None = None
        if flush_interval_s is not None:
            self._flusher = threading.Thread(target=self._flush_periodically, daemon=True,
                                             name=f"BagWriter flush {path.name}")
            self._flusher.start()

    # -- public API -------------------------------------------------------------------------

    def add_topic(self, name: str, type_name: str, offered_qos: Iterable[QosProfile],
                  type_hash: str, *, definition: MessageDefinition | None = None) -> None:
        """Add a topic: its publishers' QoS and `RIHS01_` type hash ("" if they disagree).

        The schema is the installed definition of `type_name` unless `definition` is given.
        Adding the same topic again with the same description does nothing.
        """
        if not name.startswith("/"):
            raise BagError(f"topic name must be absolute (start with '/'); got {name!r}")
        if not TYPE_NAME_PATTERN.fullmatch(type_name):
            raise BagError(f"type name must look like pkg/msg/Type; got {type_name!r}")
        if not TYPE_HASH_PATTERN.fullmatch(type_hash):
            raise BagError(f"type hash must be RIHS01_ and 64 hex digits, or empty; "
                           f"got {type_hash!r}")
        if definition is None:
            definition = message_definition(type_name)
        topic = _Topic(TopicMetadata(name, type_name, "cdr", tuple(offered_qos), type_hash),
                       definition)
        with self._lock:
            self._check_usable()
            known = self._topics.get(name)
            if known is not None:
                if (known.metadata, known.definition) != (topic.metadata, definition):
                    raise BagError(f"topic {name} was already added with another type, QoS, "
                                   f"hash or definition")
                return
            topic.channel_id = self._file.add_topic(topic.metadata, definition)
            topic.message_count = self._earlier_counts.get(name, 0)
            self._topics[name] = topic

    def write(self, topic: str, serialized_cdr: bytes, receive_time_ns: int,
              publish_time_ns: int) -> None:
        """Record one serialized message: log time = receive time, publish time = source time."""
        with self._lock:
            if self._closed or self._failure is not None:
                self._check_usable()
            try:
                state = self._topics[topic]
            except KeyError:
                raise UnknownTopicError(f"topic {topic!r} was not added to the bag") from None
            file = self._file
            try:
                if self._splitting and file.message_count and self._split_due(
                        file, len(serialized_cdr), receive_time_ns):
                    file = self._roll_over()
                file.write(state.channel_id, serialized_cdr, receive_time_ns, publish_time_ns,
                           state.message_count & _U32_MASK)
            except OSError as exc:  # a full chunk is written here, not only by the flusher
                self._failure = exc
                raise BagError(f"the bag writer failed: {describe_failure(exc)}") from exc
            state.message_count += 1

    def flush(self) -> None:
        """Write the open chunk now."""
        with self._lock:
            self._check_usable()
            self._file.flush()

    def close(self) -> None:
        """Finish the last storage file and write `metadata.yaml`. Idempotent."""
        if self._flusher is not None:
            self._stop.set()
            self._flusher.join()
            self._flusher = None
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self._failure is not None:
                # The file ends in a partly written chunk: finishing it would index garbage.
                self._file.abandon()
                self._check_usable()
            self._close_file()
            write_metadata_file(self.path, self._metadata(include_open_file=False))

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()

    @property
    def failure(self) -> BaseException | None:
        """The error that stopped writing (a full disk, ...), or None."""
        return self._failure

    @property
    def message_count(self) -> int:
        """Messages written so far (all files)."""
        with self._lock:
            return sum(f.message_count for f in self._files) + (
                0 if self._file.closed else self._file.message_count)

    @property
    def flushed_message_count(self) -> int:
        """Messages that have reached the storage files (what a SIGKILL now would keep)."""
        with self._lock:
            return sum(f.message_count for f in self._files) + (
                0 if self._file.closed
                else self._file.message_count - self._file.pending_messages)

    @property
    def file_paths(self) -> tuple[Path, ...]:
        """Storage files created so far."""
        with self._lock:
            closed = [self.path / f.path for f in self._files]
            return tuple(closed if self._file.closed else [*closed, self._file.path])

    # -- internals --------------------------------------------------------------------------

    def _check_usable(self) -> None:
        if self._failure is not None:
            raise BagError(f"the bag writer failed earlier: {describe_failure(self._failure)}"
                           ) from self._failure
        if self._closed:
            raise BagError(f"bag {self.path} is closed")

    def _split_due(self, file: StorageFileWriter, size: int, receive_time_ns: int) -> bool:
        if (self.split_size_bytes is not None
                and file.size_estimate + size + _MESSAGE_OVERHEAD + _INDEX_ENTRY
                > self.split_size_bytes):
            return True
        return (self._split_duration_ns is not None
                and receive_time_ns - file.start_ns > self._split_duration_ns)

    def _open_file(self) -> StorageFileWriter:
        path = self.path / f"{self.path.name}_{len(self._earlier) + len(self._files)}.mcap"
        self._file = StorageFileWriter(
            path, open_metadata=self._metadata(include_open_file=False, opening=path.name),
            compression=self.compression, chunk_size=self.chunk_size)
        for topic in self._topics.values():
            topic.channel_id = self._file.add_topic(topic.metadata, topic.definition)
        return self._file

    def _close_file(self) -> None:
        self._file.flush()
        self._files.append(self._file.information())
        self._file.close(self._metadata(include_open_file=False))

    def _roll_over(self) -> StorageFileWriter:
        self._close_file()
        return self._open_file()

    def _metadata(self, *, include_open_file: bool, opening: str | None = None) -> BagMetadata:
        files = [*(f.information() for f in self._earlier), *self._files]
        if include_open_file:
            files.append(self._file.information())
        if opening is not None:
            files.append(FileInformation(opening, NO_MESSAGES_START_NS, 0, 0))
        counted = [f for f in files if f.message_count]
        start = min((f.starting_time_ns for f in counted), default=NO_MESSAGES_START_NS)
        end = max((f.starting_time_ns + f.duration_ns for f in counted), default=start)
        return BagMetadata(
            starting_time_ns=start,
            duration_ns=end - start,
            message_count=sum(f.message_count for f in files),
            topics_with_message_count=self._topic_counts(),
            relative_file_paths=tuple(f.path for f in files),
            files=tuple(files),
            custom_data=self.custom_data,
            ros_distro=self.ros_distro,
        )

    def _topic_counts(self) -> tuple[TopicInformation, ...]:
        """Each topic with its messages in every file: the earlier splits' topics first."""
        counts = {t.metadata.name: TopicInformation(t.metadata, t.message_count)
                  for t in merged_topics(self._earlier)}
        for name, topic in self._topics.items():
            known = counts.get(name)
            counts[name] = TopicInformation(known.topic_metadata if known else topic.metadata,
                                            topic.message_count)
        return tuple(counts.values())

    def _flush_periodically(self) -> None:
        assert self.flush_interval_s is not None
        while not self._stop.wait(self.flush_interval_s):
            with self._lock:
                if self._closed or self._failure is not None:
                    return
                try:
                    self._file.flush()
                except Exception as exc:  # reported by the next write/close
                    self._failure = exc
                    return
