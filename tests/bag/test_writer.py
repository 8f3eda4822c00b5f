"""BagWriter: bags read back completely and correctly by independent readers.

Readers: rosbags' AnyReader on the directory (metadata.yaml, schemas, RIHS01 hash check),
rosbags' MCAP storage on each bare file, and the mcap library with mcap-ros2-support's decoder.
"""

from __future__ import annotations

import errno
import io
import subprocess
import sys
import threading
import time
import zlib
from collections import Counter
from pathlib import Path

import pytest
import yaml
import zstandard
from bag_samples import (
    LATENCY_NS,
    OFFERED_QOS,
    STEP_NS,
    TOPICS,
    add_sample_topics,
    check_decoded,
    read_anyreader,
    read_mcap_ros2,
    read_rosbags_file,
    receive_time,
    sample_index,
    sample_message,
    write_sample_bag,
    write_samples,
)
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Chunk, Footer, Message, SummaryOffset
from mcap.stream_reader import StreamReader
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer
from rclpy.serialization import serialize_message
from std_msgs.msg import Header

from pronk_ros.bag.errors import BagError, BagExistsError, UnknownTopicError
from pronk_ros.bag.metadata import (
    NO_MESSAGES_START_NS,
    parse_metadata_yaml,
    parse_serialized_metadata,
)
from pronk_ros.bag.qos import QosProfile, parse_qos_profiles, qos_profiles_yaml
from pronk_ros.bag.schema import message_definition, type_hash
from pronk_ros.bag.writer import LIBRARY, BagWriter

COUNT = 401  # not a multiple of the 4 topics: counts differ by topic


def _expected_counts(count: int, start: int = 0) -> Counter[str]:
    return Counter(sample_index_topic(i) for i in range(start, start + count))


def sample_index_topic(i: int) -> str:
    return list(TOPICS)[i % len(TOPICS)]


def _check_all_readers(bag: Path, count: int) -> None:
    """Every reader sees `count` samples, every field right, times monotonic."""
    expected = _expected_counts(count)
    # rosbags AnyReader on the directory.
    seen = list(read_anyreader(bag))
    assert Counter(d.topic for d in seen) == expected
    times = [d.log_time_ns for d in seen]
    assert times == sorted(times) == [receive_time(i) for i in range(count)]
    for i, decoded in enumerate(seen):
        check_decoded(i, decoded.message)
    # rosbags and mcap-ros2 on each bare storage file.
    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    per_topic_sequence: dict[str, int] = {}
    total = Counter[str]()
    for name in metadata.relative_file_paths:
        counts, _ = read_rosbags_file(bag / name)
        total.update(counts)
        for decoded in read_mcap_ros2(bag / name):
            # The sequence counts per topic across split files, from 0, without gaps.
            sequence = per_topic_sequence.get(decoded.topic, 0)
            assert decoded.sequence == sequence
            per_topic_sequence[decoded.topic] = sequence + 1
            i = sample_index(decoded.topic, sequence)
            assert decoded.log_time_ns == receive_time(i)
            assert decoded.publish_time_ns == receive_time(i) - LATENCY_NS
            check_decoded(i, decoded.message)
    assert total == expected
    assert sum(per_topic_sequence.values()) == count


@pytest.mark.parametrize("compression", ["none", "zstd", "lz4"])
def test_independent_readers_read_everything(tmp_path: Path, compression: str) -> None:
    bag = write_sample_bag(tmp_path / "run", COUNT, compression=compression, chunk_size=8192)
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    _check_all_readers(bag, COUNT)
    with (bag / "run_0.mcap").open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and len(summary.chunk_indexes) > 1
    expected = {"none": "", "zstd": "zstd", "lz4": "lz4"}[compression]
    assert {c.compression for c in summary.chunk_indexes} == {expected}


def _samples(count: int) -> list[tuple[str, bytes, int, int]]:
    """Sample messages serialized once (rclpy leaves CDR padding bytes undefined)."""
    out = []
    for i in range(count):
        topic, msg = sample_message(i)
        out.append((topic, serialize_message(msg), receive_time(i), receive_time(i) - LATENCY_NS))
    return out


@pytest.mark.parametrize("compression", ["none", "lz4"])
def test_file_is_what_the_mcap_writer_writes(tmp_path: Path, compression: str) -> None:
    # Cross-check: the records packed here against the mcap library's Writer, fed the same
    # records and closing its chunks at the same points (its chunk_size is exclusive).
    chunk_size, flush_at, extra = 4096, 150, "/header_again"
    samples = _samples(COUNT)
    with BagWriter(tmp_path / "run", compression=compression, chunk_size=chunk_size,
                   flush_interval_s=None) as writer:
        add_sample_topics(writer)
        for i, (topic, data, log_time, publish_time) in enumerate(samples):
            writer.write(topic, data, log_time, publish_time)
            if i == flush_at:
                writer.flush()
                writer.add_topic(extra, TOPICS["/header"], [QosProfile()], "")
                writer.write(extra, data, log_time, publish_time)
    ours = (tmp_path / "run" / "run_0.mcap").read_bytes()
    rosbag2_records = [r.metadata for r in make_reader(io.BytesIO(ours)).iter_metadata()]

    output = io.BytesIO()
    mcap = Writer(output, chunk_size=chunk_size - 1, compression={
        "none": CompressionType.NONE, "lz4": CompressionType.LZ4}[compression])
    mcap.start(profile="ros2", library=LIBRARY)
    mcap.add_metadata("rosbag2", rosbag2_records[0])
    schemas: dict[str, int] = {}
    channels: dict[str, int] = {}

    def add_channel(topic: str, type_name: str, qos: tuple[QosProfile, ...], hash_: str) -> None:
        if type_name not in schemas:
            schemas[type_name] = mcap.register_schema(
                type_name, "ros2msg", message_definition(type_name).text.encode())
        channels[topic] = mcap.register_channel(topic, "cdr", schemas[type_name], {
            "offered_qos_profiles": qos_profiles_yaml(qos), "topic_type_hash": hash_})

    for topic, type_name in TOPICS.items():
        add_channel(topic, type_name, OFFERED_QOS[topic], type_hash(type_name))
    sequences = Counter[str]()
    for i, (topic, data, log_time, publish_time) in enumerate(samples):
        mcap.add_message(channels[topic], log_time, data, publish_time, sequences[topic])
        sequences[topic] += 1
        if i == flush_at:
            mcap.flush()
            add_channel(extra, TOPICS["/header"], (QosProfile(),), "")
            mcap.add_message(channels[extra], log_time, data, publish_time, 0)
    mcap.flush()
    mcap.add_metadata("rosbag2", rosbag2_records[1])
    mcap.finish()
    # The library also writes a summary offset to the empty attachment index group; we do not.
    theirs = [r for r in StreamReader(io.BytesIO(output.getvalue())).records
              if not (isinstance(r, SummaryOffset) and r.group_opcode == Opcode.ATTACHMENT_INDEX)]
    mine = list(StreamReader(io.BytesIO(ours)).records)
    assert [r for r in mine if not isinstance(r, Footer)] == [
        r for r in theirs if not isinstance(r, Footer)]
    assert not [r for r in mine if isinstance(r, SummaryOffset) and r.group_length == 0]


@pytest.mark.parametrize("compression", ["none", "zstd", "lz4"])
def test_chunk_and_summary_crcs_validate(tmp_path: Path, compression: str) -> None:
    # (rosbags checks the chunk CRCs too, in test_independent_readers_read_everything.)
    bag = write_sample_bag(tmp_path / "run", COUNT, compression=compression, chunk_size=8192)
    data = (bag / "run_0.mcap").read_bytes()
    # The mcap library checks every chunk CRC that is not 0 ("none"): check none is 0.
    records = list(StreamReader(io.BytesIO(data), emit_chunks=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    assert len(chunks) > 1 and all(c.uncompressed_crc for c in chunks)
    if compression == "zstd":  # at rosbag2's default level (mcap's Default: zstd level 1)
        for chunk in chunks:
            raw = zstandard.ZstdDecompressor().decompress(chunk.data)
            assert chunk.data == zstandard.ZstdCompressor(level=1).compress(raw)
    messages = [r for r in StreamReader(io.BytesIO(data), validate_crcs=True).records
                if isinstance(r, Message)]
    assert len(messages) == COUNT
    # The summary CRC covers the summary section and the footer up to the CRC itself.
    footer = next(r for r in records if isinstance(r, Footer))
    assert footer.summary_crc == zlib.crc32(data[footer.summary_start:-len(MCAP0_MAGIC) - 4])


def test_mcap_records_follow_rosbag2(tmp_path: Path) -> None:
    bag = write_sample_bag(tmp_path / "run", COUNT, compression="zstd")
    with (bag / "run_0.mcap").open("rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None
        schemas = {s.name: s for s in summary.schemas.values()}
        assert sorted(schemas) == sorted(TOPICS.values())
        for type_name, schema in schemas.items():
            assert schema.encoding == "ros2msg"
            assert schema.data.decode() == message_definition(type_name).text
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            assert channel.metadata["topic_type_hash"] == type_hash(TOPICS[channel.topic])
            assert parse_qos_profiles(channel.metadata["offered_qos_profiles"]) == \
                OFFERED_QOS[channel.topic]
        records = [m for m in reader.iter_metadata()]
    # A rosbag2 record at open (empty) and at close (what metadata.yaml says).
    assert [r.name for r in records] == ["rosbag2", "rosbag2"]
    at_open = parse_serialized_metadata(records[0].metadata["serialized_metadata"])
    at_close = parse_serialized_metadata(records[1].metadata["serialized_metadata"])
    assert at_open.message_count == 0 and at_open.relative_file_paths == ("run_0.mcap",)
    assert at_close == parse_metadata_yaml((bag / "metadata.yaml").read_text())


def test_metadata_yaml_content(tmp_path: Path) -> None:
    bag = write_sample_bag(tmp_path / "run", COUNT, custom_data={"robot": "slimpod"})
    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    assert metadata.version == 9 and metadata.storage_identifier == "mcap"
    assert metadata.ros_distro == "jazzy" and metadata.custom_data == {"robot": "slimpod"}
    assert metadata.message_count == COUNT
    assert metadata.starting_time_ns == receive_time(0)
    assert metadata.duration_ns == (COUNT - 1) * STEP_NS
    counts = {t.topic_metadata.name: t.message_count for t in metadata.topics_with_message_count}
    assert counts == dict(_expected_counts(COUNT))
    for info in metadata.topics_with_message_count:
        topic = info.topic_metadata
        assert topic.type == TOPICS[topic.name] and topic.serialization_format == "cdr"
        assert topic.offered_qos_profiles == OFFERED_QOS[topic.name]
        assert topic.type_description_hash == type_hash(topic.type)
    assert [f.message_count for f in metadata.files] == [COUNT]
    raw = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert raw["compression_format"] == "" and raw["compression_mode"] == ""


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_split_by_size(tmp_path: Path, compression: str) -> None:
    split = 48 * 1024
    bag = write_sample_bag(tmp_path / "run", 1500, compression=compression,
                           chunk_size=16 * 1024, split_size_bytes=split)
    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    names = [f"run_{i}.mcap" for i in range(len(metadata.files))]
    assert len(names) >= 3 and list(metadata.relative_file_paths) == names
    assert sorted(p.name for p in bag.glob("*.mcap")) == sorted(names)
    assert sum(f.message_count for f in metadata.files) == 1500
    sizes = [(bag / name).stat().st_size for name in names]
    assert max(sizes) <= split
    if compression == "none":  # the open chunk is estimated uncompressed: tight only here
        assert min(sizes[:-1]) > 0.9 * split
    starts = [f.starting_time_ns for f in metadata.files]
    assert starts == sorted(starts)
    _check_all_readers(bag, 1500)


def test_split_by_duration(tmp_path: Path) -> None:
    bag = write_sample_bag(tmp_path / "run", 1000, split_duration_s=0.25)
    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    # 1 ms per message: a file spans at most 250 ms, so 1000 messages need 4 files.
    assert [f.message_count for f in metadata.files] == [251, 251, 251, 247]
    assert all(f.duration_ns <= 250 * STEP_NS for f in metadata.files)
    _check_all_readers(bag, 1000)


def test_empty_bag_is_valid(tmp_path: Path) -> None:
    bag = write_sample_bag(tmp_path / "empty", 0)
    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    assert metadata.message_count == 0 and metadata.starting_time_ns == NO_MESSAGES_START_NS
    assert list(read_anyreader(bag)) == []
    counts, messages = read_rosbags_file(bag / "empty_0.mcap")
    assert messages == [] and set(counts.values()) <= {0}


def test_time_flush_puts_messages_on_disk(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / "run", flush_interval_s=0.02)
    size_before = (tmp_path / "run" / "run_0.mcap").stat().st_size  # header and rosbag2 record
    add_sample_topics(writer)
    write_samples(writer, 10)
    deadline = time.monotonic() + 30.0
    while writer.flushed_message_count < 10 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert writer.flushed_message_count == 10 == writer.message_count
    assert (tmp_path / "run" / "run_0.mcap").stat().st_size > size_before
    writer.close()


def test_chunks_close_at_chunk_size_without_timer(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / "run", flush_interval_s=None, chunk_size=16384)
    add_sample_topics(writer)
    write_samples(writer, 3)
    assert writer.flushed_message_count == 0
    write_samples(writer, 500, start=3)
    assert 0 < writer.flushed_message_count < 503
    writer.close()
    assert writer.flushed_message_count == 503


def test_a_full_disk_while_writing_a_chunk_stops_the_writer_with_the_cause(
        small_disk: Path) -> None:
    """Before: the OSError of a chunk written by write() escaped raw and close() then wrote
    the same chunk again behind the partial one."""
    writer = BagWriter(small_disk / "run", flush_interval_s=None, chunk_size=16384)
    add_sample_topics(writer)
    with pytest.raises(BagError, match=r"No space left on device \(ENOSPC\)") as raised:
        write_samples(writer, 100_000)
    assert isinstance(writer.failure, OSError) and writer.failure.errno == errno.ENOSPC
    assert raised.value.__cause__ is writer.failure
    with pytest.raises(BagError, match="failed earlier") as closing:
        writer.close()
    assert closing.value.__cause__ is writer.failure
    assert [p.name for p in (small_disk / "run").iterdir()] == ["run_0.mcap"]


def test_concurrent_writers(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / "run", chunk_size=4096, flush_interval_s=0.005)
    payload = serialize_message(Header(frame_id="x"))
    topics = [f"/t{k}" for k in range(4)]
    for topic in topics:
        writer.add_topic(topic, "std_msgs/msg/Header", [QosProfile()],
                         type_hash("std_msgs/msg/Header"))

    def run(topic: str) -> None:
        for n in range(500):
            writer.write(topic, payload, receive_time(n), receive_time(n))

    threads = [threading.Thread(target=run, args=(t,)) for t in topics]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    writer.close()
    with (tmp_path / "run" / "run_0.mcap").open("rb") as stream:
        sequences: dict[str, list[int]] = {}
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            sequences.setdefault(channel.topic, []).append(message.sequence)
    assert {t: sorted(s) for t, s in sequences.items()} == {t: list(range(500)) for t in topics}


def test_api_errors(tmp_path: Path) -> None:
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(BagExistsError):
        BagWriter(tmp_path / "full")
    with pytest.raises(BagError, match="compression"):
        BagWriter(tmp_path / "a", compression="bz2")
    writer = BagWriter(tmp_path / "run")
    header_hash = type_hash("std_msgs/msg/Header")
    with pytest.raises(BagError, match="absolute"):
        writer.add_topic("header", "std_msgs/msg/Header", [], header_hash)
    with pytest.raises(BagError, match="pkg/msg/Type"):
        writer.add_topic("/h", "std_msgs/Header", [], header_hash)
    with pytest.raises(BagError, match="RIHS01"):
        writer.add_topic("/h", "std_msgs/msg/Header", [], "RIHS01_xyz")
    writer.add_topic("/h", "std_msgs/msg/Header", [QosProfile()], header_hash)
    writer.add_topic("/h", "std_msgs/msg/Header", [QosProfile()], header_hash)  # idempotent
    with pytest.raises(BagError, match="already added"):
        writer.add_topic("/h", "std_msgs/msg/Header", [], header_hash)
    with pytest.raises(UnknownTopicError, match="/nope"):
        writer.write("/nope", b"", 0, 0)
    with pytest.raises(BagError, match="times"):
        writer.write("/h", serialize_message(Header()), -1, 0)
    writer.write("/h", serialize_message(Header()), 5, 4)
    writer.close()
    writer.close()
    with pytest.raises(BagError, match="closed"):
        writer.write("/h", b"", 6, 6)
    assert writer.message_count == 1


def test_anyreader_hash_check_is_live(tmp_path: Path) -> None:
    # A well-formed but wrong hash must be caught: the readers' checks are not vacuous.
    from rosbags.highlevel import AnyReaderError

    with BagWriter(tmp_path / "run") as writer:
        writer.add_topic("/pose", "geometry_msgs/msg/PoseStamped", [QosProfile()],
                         type_hash("std_msgs/msg/Header"))
    with pytest.raises(AnyReaderError, match="hash mismatch"):
        list(read_anyreader(tmp_path / "run"))


def test_library_imports_no_rclpy() -> None:
    # info/recover (and the writer) must run without ROS: rclpy is only the tests' message source.
    code = ("import sys, pronk_ros.bag.writer, pronk_ros.cli.bag.info, "
            "pronk_ros.cli.bag.recover; sys.exit('rclpy' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
