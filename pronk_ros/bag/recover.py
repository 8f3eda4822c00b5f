"""Recover a bag whose writer died (SIGKILL, power cut): rebuild what its files lost.

A killed writer leaves each open storage file without summary and footer, and the bag without
`metadata.yaml`; a flipped bit leaves a chunk whose CRC no longer matches behind an intact
summary. Every file's chunks are therefore checked (decompressed to the declared size, CRC
compared when present) even when its summary reads. A damaged file is streamed record by record:
every schema, channel, message and `rosbag2` metadata record of each intact chunk is kept, and
inside a damaged chunk every record that still parses (in order up to the first that does not,
then each message its message index points to; a chunk with a bad CRC keeps its messages, which
are counted as unverified). The file is rewritten with chunk and message indexes, summary and
footer (the original is kept as `<file>.orig`), read back, and only then replaces the original.
Then `metadata.yaml` is rebuilt from all storage files (`storage_identifier` set, counts taken
from the files).

A file is *partial* when a chunk or message was cut off or corrupt (messages lost or kept
unverified); a cut-off message index or metadata record loses no messages, so that file counts
as fully recovered.
"""

from __future__ import annotations

import contextlib
import os
import struct
import zlib
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import BinaryIO, Protocol

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, MessageIndex, Metadata, Schema

from pronk_ros.bag.errors import BagError, BagExistsError, BagFormatError, BagNotFoundError
from pronk_ros.bag.metadata import (
    METADATA_RECORD_KEY,
    METADATA_RECORD_NAME,
    NO_MESSAGES_START_NS,
    BagMetadata,
    TopicInformation,
    TopicMetadata,
    parse_serialized_metadata,
    write_metadata_file,
)
from pronk_ros.bag.qos import parse_qos_profiles
from pronk_ros.bag.reader import (
    MAGIC,
    FileSummary,
    bag_metadata_of,
    merged_topics,
    read_file_summary,
    storage_files,
)
from pronk_ros.bag.schema import MessageDefinition
from pronk_ros.bag.writer import StorageFileWriter

#: Exit codes of `pronk bag recover`.
EXIT_FULL, EXIT_NOTHING, EXIT_PARTIAL = 0, 1, 3

_RECORD_HEAD = struct.Struct("<BQ")
# Records whose loss loses messages.
_MESSAGE_BEARING = {Opcode.CHUNK, Opcode.MESSAGE}
_VALID_OPCODES = {int(op) for op in Opcode}


class _StrictStream(ReadDataStream):
    """A ReadDataStream that treats a short read as the end of a malformed record."""

    def read(self, length: int) -> bytes:
        data = super().read(length)
        if len(data) != length:
            raise EndOfFile()
        return data


def _stream_of(body: bytes) -> _StrictStream:
    return _StrictStream(BytesIO(body))


class _Decompressor(Protocol):
    def decompress(self, data: bytes) -> bytes: ...


def _decompressor(compression: str) -> _Decompressor:
    if compression == "zstd":
        return zstandard.ZstdDecompressor().decompressobj()
    decompressor: _Decompressor = lz4.frame.LZ4FrameDecompressor()
    return decompressor


_SALVAGE_STEP = 4096  # bytes of compressed input fed at a time into a damaged chunk


def _chunk_data(chunk: Chunk) -> bytes:
    """The chunk's records, decompressed; BagFormatError if its size or CRC does not match."""
    if chunk.compression == "zstd":
        data = zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == "lz4":
        data = lz4.frame.decompress(chunk.data)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise BagFormatError(f"unknown chunk compression {chunk.compression!r}")
    if len(data) != chunk.uncompressed_size:
        raise BagFormatError("chunk size mismatch")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise BagFormatError("chunk CRC mismatch")
    return data


def _readable_prefix(chunk: Chunk) -> bytes:
    """As much of a damaged chunk's records as still decompresses."""
    if chunk.compression not in ("zstd", "lz4"):
        return chunk.data[:chunk.uncompressed_size]
    decompressor = _decompressor(chunk.compression)
    out = []
    for start in range(0, len(chunk.data), _SALVAGE_STEP):
        try:
            out.append(decompressor.decompress(chunk.data[start:start + _SALVAGE_STEP]))
        except (zstandard.ZstdError, RuntimeError, EOFError):
            break
    return b"".join(out)[:chunk.uncompressed_size]


def _record_at(data: bytes, offset: int) -> tuple[Schema | Channel | Message | None, int]:
    """The schema, channel or message record at ``offset`` of chunk data (None for another
    kind) and the offset after it; ValueError if it does not parse."""
    if offset + _RECORD_HEAD.size > len(data):
        raise ValueError("record header overruns the chunk")
    opcode, length = _RECORD_HEAD.unpack_from(data, offset)
    start = offset + _RECORD_HEAD.size
    if opcode not in _VALID_OPCODES or start + length > len(data):
        raise ValueError("unparsable record")
    inner = data[start:start + length]
    try:
        if opcode == Opcode.SCHEMA:
            record: Schema | Channel | Message | None = Schema.read(_stream_of(inner))
        elif opcode == Opcode.CHANNEL:
            record = Channel.read(_stream_of(inner))
        elif opcode == Opcode.MESSAGE:
            record = Message.read(_stream_of(inner), length)
        else:
            record = None
    except (EndOfFile, struct.error, UnicodeDecodeError) as exc:
        raise ValueError(f"unparsable record: {exc}") from None
    return record, start + length


def chunks_intact(path: Path) -> bool:
    """True if every chunk of the storage file decompresses to its size with a matching CRC."""
    with path.open("rb") as stream:
        if stream.read(len(MAGIC)) != MAGIC:
            return False
        while head := stream.read(_RECORD_HEAD.size):
            if len(head) < _RECORD_HEAD.size:
                return False
            opcode, length = _RECORD_HEAD.unpack(head)
            if opcode in (Opcode.DATA_END, Opcode.FOOTER):
                return True
            if opcode != Opcode.CHUNK:
                stream.seek(length, os.SEEK_CUR)
                continue
            body = stream.read(length)
            try:
                _chunk_data(Chunk.read(_stream_of(body)))
            except (BagFormatError, EndOfFile, struct.error, zstandard.ZstdError, RuntimeError):
                return False
    return False


@dataclass(frozen=True)
class FileRecovery:
    """What recovery did with one storage file."""

    path: Path
    #: "intact" (left alone), "recovered" (rewritten, nothing lost), "partial" (rewritten,
    #: a cut-off or corrupt chunk discarded) or "unreadable" (not MCAP; left alone, not listed).
    status: str
    message_count: int
    chunks_kept: int = 0
    chunks_lost: int = 0
    discarded_bytes: int = 0
    orphaned_messages: int = 0
    sequence_gaps: int = 0
    #: Messages kept from chunks whose CRC did not match: they parse, their bytes are unchecked.
    unverified_messages: int = 0
    note: str = ""


@dataclass(frozen=True)
class RecoveryResult:
    """The outcome of `recover_bag`; `exit_code` and `account()` are what the CLI reports."""

    path: Path
    files: tuple[FileRecovery, ...]
    topic_count: int
    metadata_written: bool
    changed: bool = field(default=False)

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.files)

    @property
    def exit_code(self) -> int:
        if all(f.status == "intact" for f in self.files):
            return EXIT_FULL
        if self.message_count == 0:
            return EXIT_NOTHING
        if any(f.status in ("partial", "unreadable") for f in self.files):
            return EXIT_PARTIAL
        return EXIT_FULL

    def account(self) -> str:
        """One line: what was kept and what was lost."""
        rebuilt = [f for f in self.files if f.status in ("recovered", "partial")]
        if self.exit_code == EXIT_NOTHING:
            return (f"{self.path}: nothing recovered: no intact message in "
                    f"{', '.join(f.path.name for f in self.files)}; left unchanged")
        kept = (f"{self.path}: kept {self.message_count} messages on {self.topic_count} topics "
                f"in {len(self.files)} file{'s' if len(self.files) != 1 else ''} "
                f"({len(rebuilt)} rebuilt, "
                f"{sum(f.status == 'intact' for f in self.files)} intact)")
        losses = [f"{f.path.name}: {f.note}" for f in self.files if f.note]
        tail = "; ".join(losses) if losses else "nothing lost on disk"
        suffix = "; metadata.yaml rebuilt" if self.metadata_written else ""
        return f"{kept}; {tail}{suffix}"


class _Salvage:
    """Stream one damaged storage file into a fresh StorageFileWriter."""

    def __init__(self, source: Path, target: Path) -> None:
        self.source = source
        self.target = target
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, int] = {}  # source channel id -> target channel id
        self.topics: dict[int, TopicMetadata] = {}
        self.counts: dict[str, int] = {}
        self.last_sequence: dict[int, int] = {}
        self.record_metadata: BagMetadata | None = None
        self.writer: StorageFileWriter | None = None
        self.compression = "none"
        self.chunks_kept = 0
        self.corrupt: dict[str, int] = {}  # record kind -> how many were corrupt
        self.discarded_bytes = 0
        self.orphaned = 0
        self.gaps = 0
        self.messages_lost = False
        self.unverified = 0
        #: A damaged chunk waiting for its message indexes: its data and the records parsed so
        #: far by offset; None when no damaged chunk is open.
        self.damaged: tuple[bytes, dict[int, Schema | Channel | Message]] | None = None
        self.damaged_chunks = 0
        self.indexed: set[int] = set()  # message offsets the open damaged chunk's indexes name
        self.unreadable = 0  # indexed messages of damaged chunks that did not parse
        self.note = ""

    # -- output ----------------------------------------------------------------------------

    def _metadata(self) -> BagMetadata:
        record = self.record_metadata
        writer = self.writer
        info = writer.information() if writer else None
        return BagMetadata(
            starting_time_ns=info.starting_time_ns if info else NO_MESSAGES_START_NS,
            duration_ns=info.duration_ns if info else 0,
            message_count=info.message_count if info else 0,
            topics_with_message_count=tuple(
                TopicInformation(t, self.counts.get(t.name, 0)) for t in self.topics.values()),
            relative_file_paths=(self.source.name,),
            files=(info,) if info else (),
            custom_data=dict(record.custom_data) if record else {},
            ros_distro=record.ros_distro if record else "",
        )

    def _writer(self) -> StorageFileWriter:
        if self.writer is None:
            self.writer = StorageFileWriter(self.target, open_metadata=self._metadata(),
                                            compression=self.compression)
        return self.writer

    # -- records ---------------------------------------------------------------------------

    def _schema(self, schema: Schema) -> None:
        self.schemas.setdefault(schema.id, schema)

    def _channel(self, channel: Channel) -> None:
        if channel.id in self.channels:
            return
        schema = self.schemas.get(channel.schema_id)
        if schema is None:
            return  # its schema was in a lost chunk: its messages are orphaned
        try:
            topic = TopicMetadata(
                name=channel.topic,
                type=schema.name,
                serialization_format=channel.message_encoding,
                offered_qos_profiles=parse_qos_profiles(
                    channel.metadata.get("offered_qos_profiles")),
                type_description_hash=channel.metadata.get("topic_type_hash", ""),
            )
            definition = MessageDefinition(schema.encoding, schema.data.decode("utf-8"))
        except ValueError:  # unreadable QoS YAML or schema text: its messages are orphaned
            self.corrupt["channel"] = self.corrupt.get("channel", 0) + 1
            return
        self.channels[channel.id] = self._writer().add_topic(topic, definition)
        self.topics[channel.id] = topic

    def _message(self, message: Message) -> None:
        target = self.channels.get(message.channel_id)
        if target is None:
            self.orphaned += 1
            return
        last = self.last_sequence.get(message.channel_id)
        if last is not None and message.sequence != (last + 1) & 0xFFFFFFFF:
            self.gaps += 1
        self.last_sequence[message.channel_id] = message.sequence
        self._writer().write(target, message.data, message.log_time, message.publish_time,
                             message.sequence)
        name = self.topics[message.channel_id].name
        self.counts[name] = self.counts.get(name, 0) + 1

    def _chunk_records(self, body: bytes) -> list[Schema | Channel | Message]:
        chunk = Chunk.read(_stream_of(body))
        self.compression = {"": "none"}.get(chunk.compression, chunk.compression)
        data = _chunk_data(chunk)
        records: list[Schema | Channel | Message] = []
        offset = 0
        while offset < len(data):
            try:
                record, offset = _record_at(data, offset)
            except ValueError as exc:
                raise BagFormatError(str(exc)) from None
            if record is not None:
                records.append(record)
        return records

    def _open_damaged(self, body: bytes) -> None:
        """Keep the records of a damaged chunk that parse, in order, up to the first that does
        not; its message indexes (the records after it) may point past that one."""
        try:
            chunk = Chunk.read(_stream_of(body))
        except (EndOfFile, struct.error, UnicodeDecodeError):
            return
        self.compression = {"": "none"}.get(chunk.compression, chunk.compression)
        data = _readable_prefix(chunk)
        parsed: dict[int, Schema | Channel | Message] = {}
        offset = 0
        with contextlib.suppress(ValueError):
            while offset < len(data):
                record, after = _record_at(data, offset)
                if record is not None:
                    parsed[offset] = record
                offset = after
        self.damaged = (data, parsed)
        self.damaged_chunks += 1

    def _index_damaged(self, body: bytes) -> None:
        assert self.damaged is not None
        data, parsed = self.damaged
        with contextlib.suppress(EndOfFile, struct.error):
            index = MessageIndex.read(_stream_of(body))
            for _, offset in index.records:
                self.indexed.add(offset)
                if offset not in parsed:
                    with contextlib.suppress(ValueError):
                        record, _ = _record_at(data, offset)
                        if isinstance(record, Message):
                            parsed[offset] = record

    def _close_damaged(self) -> None:
        if self.damaged is None:
            return
        _, parsed = self.damaged
        self.damaged = None
        self.unreadable += len(self.indexed - parsed.keys())
        self.indexed = set()
        before = self.writer.message_count if self.writer else 0
        for offset in sorted(parsed):
            self._dispatch(parsed[offset])
        self.unverified += (self.writer.message_count if self.writer else 0) - before

    def _dispatch(self, record: Schema | Channel | Message) -> None:
        if isinstance(record, Schema):
            self._schema(record)
        elif isinstance(record, Channel):
            self._channel(record)
        else:
            self._message(record)

    def _lose(self, opcode: int, size: int, what: str) -> None:
        self.discarded_bytes += size
        if opcode in _MESSAGE_BEARING or opcode not in _VALID_OPCODES:
            self.messages_lost = True
        self.note = what

    def run(self) -> FileRecovery:
        size = self.source.stat().st_size
        with self.source.open("rb") as stream:
            if stream.read(len(MAGIC)) != MAGIC:
                return FileRecovery(self.source, "unreadable", 0,
                                    note="not an MCAP file (bad start magic); left out")
            self._scan(stream, size)
            self._close_damaged()
        writer = self._writer()  # an empty but valid file if nothing was salvaged
        writer.close(self._metadata())
        lost = [f"{n} corrupt {kind} record(s) discarded" for kind, n in self.corrupt.items()]
        if self.note:
            lost.append(self.note)
        if self.orphaned:
            lost.append(f"{self.orphaned} message(s) without a channel dropped")
        if self.damaged_chunks:
            lost.append(f"{self.unverified} message(s) kept record by record from "
                        f"{self.damaged_chunks} damaged chunk(s) (bytes unverified), "
                        f"{self.unreadable} indexed message(s) there unreadable")
        return FileRecovery(
            self.source,
            status="partial" if self.messages_lost or self.orphaned else "recovered",
            message_count=writer.message_count,
            chunks_kept=self.chunks_kept,
            chunks_lost=self.damaged_chunks,
            discarded_bytes=self.discarded_bytes,
            orphaned_messages=self.orphaned,
            sequence_gaps=self.gaps,
            unverified_messages=self.unverified,
            note="; ".join(lost))

    def _scan(self, stream: BinaryIO, size: int) -> None:
        offset = len(MAGIC)
        while True:
            head = stream.read(_RECORD_HEAD.size)
            if not head:
                return
            if len(head) < _RECORD_HEAD.size:
                self._lose(head[0], len(head), f"cut-off {_name(head[0])} record header at "
                                               f"the end ({len(head)} bytes)")
                return
            opcode, length = _RECORD_HEAD.unpack(head)
            remaining = size - offset - _RECORD_HEAD.size
            if opcode not in _VALID_OPCODES or length > remaining:
                what = ("cut-off" if opcode in _VALID_OPCODES else "unparsable")
                self._lose(opcode, size - offset,
                           f"{what} {_name(opcode)} record at the end ({size - offset} bytes)")
                return
            body = stream.read(length)
            offset += _RECORD_HEAD.size + length
            if self.damaged is not None:
                if opcode == Opcode.MESSAGE_INDEX:
                    self._index_damaged(body)
                    continue
                self._close_damaged()
            if opcode in (Opcode.DATA_END, Opcode.FOOTER):
                return  # the data section ended: the summary is rebuilt, not read
            try:
                records = self._records(opcode, body)
            except (ValueError, EndOfFile, struct.error, zstandard.ZstdError, RuntimeError):
                # The framing is intact, so the next record can still be read.
                self.messages_lost |= opcode in _MESSAGE_BEARING
                if opcode == Opcode.CHUNK:
                    self._open_damaged(body)
                    continue
                self.corrupt[_name(opcode)] = self.corrupt.get(_name(opcode), 0) + 1
                self.discarded_bytes += _RECORD_HEAD.size + length
                self.messages_lost |= opcode in _MESSAGE_BEARING
                continue
            if opcode == Opcode.CHUNK:
                self.chunks_kept += 1
            for record in records:
                self._dispatch(record)

    def _records(self, opcode: int, body: bytes) -> list[Schema | Channel | Message]:
        """Parse one top-level record completely before anything of it is kept."""
        if opcode == Opcode.CHUNK:
            return self._chunk_records(body)
        if opcode == Opcode.SCHEMA:
            return [Schema.read(_stream_of(body))]
        if opcode == Opcode.CHANNEL:
            return [Channel.read(_stream_of(body))]
        if opcode == Opcode.MESSAGE:
            return [Message.read(_stream_of(body), len(body))]
        if opcode == Opcode.METADATA:
            metadata = Metadata.read(_stream_of(body))
            if metadata.name == METADATA_RECORD_NAME and METADATA_RECORD_KEY in metadata.metadata:
                self.record_metadata = parse_serialized_metadata(
                    metadata.metadata[METADATA_RECORD_KEY])
        return []


def _name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower().replace("_", " ")
    except ValueError:
        return f"opcode 0x{opcode:02x}"


def _summary_or_none(path: Path) -> FileSummary | None:
    try:
        return read_file_summary(path)
    except BagFormatError:
        return None


def recover_bag(path: Path) -> RecoveryResult:
    """Recover a bag directory (all its `.mcap` files, then `metadata.yaml`) or one `.mcap`.

    Intact files are left alone. Nothing is changed when no message can be recovered.
    """
    path = Path(path)
    if path.is_dir():
        sources = storage_files(path)
        if not sources:
            raise BagNotFoundError(f"{path} holds no .mcap storage files")
    elif path.is_file():
        sources = [path]
    else:
        raise BagNotFoundError(f"{path} does not exist")
    summaries = {p: _summary_or_none(p) for p in sources}
    summaries = {p: s if s is not None and chunks_intact(p) else None
                 for p, s in summaries.items()}
    damaged = [p for p, s in summaries.items() if s is None]
    for source in damaged:
        backup = source.with_name(source.name + ".orig")
        if backup.exists():
            raise BagExistsError(f"{backup} exists (from an earlier recovery?); move it away")
    outcomes: dict[Path, FileRecovery] = {
        p: FileRecovery(p, "intact", s.message_count) for p, s in summaries.items() if s}
    targets: dict[Path, Path] = {}
    try:
        for source in damaged:
            target = source.with_name(f".{source.name}.recovering")
            target.unlink(missing_ok=True)
            outcomes[source] = _Salvage(source, target).run()
            if outcomes[source].status != "unreadable":
                targets[source] = target
                summary = read_file_summary(target)  # the rewritten file must read back
                if summary.message_count != outcomes[source].message_count:
                    raise BagError(f"{target} reads back {summary.message_count} messages, "
                                   f"wrote {outcomes[source].message_count}")
                summaries[source] = summary
        files = tuple(outcomes[p] for p in sources)
        total = sum(f.message_count for f in files)
        if damaged and total == 0:
            return RecoveryResult(path, files, 0, metadata_written=False)
        for source, target in targets.items():
            os.replace(source, source.with_name(source.name + ".orig"))
            os.replace(target, source)
            summaries[source] = read_file_summary(source)
        targets.clear()
    finally:
        for target in targets.values():
            target.unlink(missing_ok=True)
    readable = [s for s in summaries.values() if s is not None]
    topic_count = len(merged_topics(readable))
    if not path.is_dir():
        return RecoveryResult(path, files, topic_count, metadata_written=False,
                              changed=bool(damaged))
    write_metadata_file(path, bag_metadata_of(readable))
    return RecoveryResult(path, files, topic_count, metadata_written=True, changed=bool(damaged))
