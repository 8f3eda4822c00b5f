"""Recovery: a SIGKILLed writer's bag comes back with every flushed message, no gaps.

The crash tests run `crash_writer.py` in a subprocess, which writes continuously with a short
flush interval and prints how many messages reached the file after each flush; the test kills
it with SIGKILL mid-run and recovers. Synthetic tests truncate or corrupt a finished file at
chosen offsets.
"""

from __future__ import annotations

import shutil
import signal
import struct
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from bag_samples import (
    TOPICS,
    add_sample_topics,
    check_decoded,
    read_anyreader,
    read_mcap_ros2,
    read_rosbags_file,
    receive_time,
    sample_index,
    write_sample_bag,
    write_samples,
)
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.rosbag2 import ReaderError

from pronk_ros.bag.errors import BagExistsError, BagFormatError
from pronk_ros.bag.metadata import parse_metadata_yaml
from pronk_ros.bag.reader import read_bag_summary, read_messages
from pronk_ros.bag.recover import EXIT_FULL, EXIT_NOTHING, EXIT_PARTIAL, recover_bag
from pronk_ros.bag.writer import BagWriter

CRASH_WRITER = Path(__file__).with_name("crash_writer.py")
FLUSH_INTERVAL_S = 0.05


def _check_prefix(bag: Path, count: int) -> None:
    """Independent readers see exactly samples 0..count-1: per topic no gap, fields right."""
    seen = list(read_anyreader(bag))
    assert len(seen) == count
    assert [d.log_time_ns for d in seen] == [receive_time(i) for i in range(count)]
    for i, decoded in enumerate(seen):
        check_decoded(i, decoded.message)
    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    assert metadata.storage_identifier == "mcap" and metadata.message_count == count
    next_sequence: Counter[str] = Counter()
    for name in metadata.relative_file_paths:
        counts, _ = read_rosbags_file(bag / name)
        assert sum(counts.values()) == next(f.message_count for f in metadata.files
                                            if f.path == name)
        for decoded in read_mcap_ros2(bag / name):
            assert decoded.sequence == next_sequence[decoded.topic]
            next_sequence[decoded.topic] += 1
            i = sample_index(decoded.topic, decoded.sequence)
            assert decoded.log_time_ns == receive_time(i)
            check_decoded(i, decoded.message)
    assert sum(next_sequence.values()) == count
    assert {t.topic_metadata.name: t.message_count
            for t in metadata.topics_with_message_count} == dict(next_sequence)


def _run_and_kill(bag: Path, compression: str, flushes: int, *extra: str) -> list[int]:
    """Run the crash writer until it announced `flushes` flushes, SIGKILL it; all announced."""
    process = subprocess.Popen(
        [sys.executable, str(CRASH_WRITER), str(bag), str(FLUSH_INTERVAL_S), compression,
         *extra],
        cwd=CRASH_WRITER.parent, stdout=subprocess.PIPE, text=True)
    announced: list[int] = []
    try:
        assert process.stdout is not None
        for line in process.stdout:
            announced.append(int(line.split()[1]))
            if len(announced) >= flushes:
                break
        process.send_signal(signal.SIGKILL)
        rest, _ = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == -signal.SIGKILL
    # What the child printed before it died is still in the pipe.
    announced += [int(line.split()[1]) for line in rest.splitlines()]
    assert len(announced) >= flushes
    return announced


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_sigkill_then_recover(tmp_path: Path, compression: str) -> None:
    bag = tmp_path / "crashed"
    announced = _run_and_kill(bag, compression, flushes=4)
    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(ReaderError, match="magic"):  # the seeking reader refuses the file
        RosbagsReader(bag / "crashed_0.mcap").open()
    with pytest.raises(BagFormatError, match="recover"):
        read_bag_summary(bag / "crashed_0.mcap")

    result = recover_bag(bag)
    assert result.exit_code in (EXIT_FULL, EXIT_PARTIAL)  # killed between or during a write
    kept = result.message_count
    # Every message announced as flushed is back; at most one more (unannounced) flush.
    assert kept >= announced[-1]
    assert result.topic_count == len(TOPICS)
    _check_prefix(bag, kept)
    assert (bag / "crashed_0.mcap.orig").exists()
    print(f"SIGKILL recovery ({compression}, flush {FLUSH_INTERVAL_S}s): kept {kept}, last "
          f"announced flush {announced[-1]}, flushes seen {len(announced)}, "
          f"exit {result.exit_code}: {result.account()}")


def test_sigkill_split_bag(tmp_path: Path) -> None:
    bag = tmp_path / "crashed"
    announced = _run_and_kill(bag, "zstd", 8, str(96 * 1024))
    files = sorted(bag.glob("*.mcap"))
    assert len(files) >= 2
    result = recover_bag(bag)
    statuses = [f.status for f in result.files]
    assert statuses[:-1] == ["intact"] * (len(files) - 1)  # closed at the split
    assert statuses[-1] in ("recovered", "partial")
    assert result.message_count >= announced[-1]
    _check_prefix(bag, result.message_count)


def test_a_killed_writers_bag_is_continued_in_a_new_split(tmp_path: Path) -> None:
    """What a respawned recorder does (`append`): the killed file is recovered, new messages go
    to the next split, metadata.yaml lists both with the counts summed and sequences go on.
    Before: the bag directory was refused (it is, without `append`)."""
    bag = tmp_path / "crashed"
    _run_and_kill(bag, "zstd", flushes=3)
    with pytest.raises(BagExistsError):
        BagWriter(bag)
    with BagWriter(bag, append=True) as writer:
        kept = read_bag_summary(bag / "crashed_0.mcap").message_count  # recovered by now
        add_sample_topics(writer)
        write_samples(writer, 50, start=kept)
    metadata = parse_metadata_yaml((bag / "metadata.yaml").read_text())
    assert metadata.relative_file_paths == ("crashed_0.mcap", "crashed_1.mcap")
    assert [f.message_count for f in metadata.files] == [kept, 50]
    assert (bag / "crashed_0.mcap.orig").exists()
    _check_prefix(bag, kept + 50)


def _chunk_ends(mcap_file: Path) -> list[tuple[int, int, int]]:
    """Per chunk: its offset, the end of its message indexes, messages up to and including it."""
    with mcap_file.open("rb") as stream:
        summary = make_reader(stream).get_summary()
        assert summary is not None
        ends = []
        total = 0
        for index in summary.chunk_indexes:
            stream.seek(index.chunk_start_offset)
            chunk = next(StreamReader(stream, skip_magic=True, emit_chunks=True).records)
            assert isinstance(chunk, Chunk)
            total += sum(isinstance(r, Message) for r in breakup_chunk(chunk))
            ends.append((index.chunk_start_offset, index.chunk_start_offset
                         + index.chunk_length + index.message_index_length, total))
    return ends


@pytest.fixture
def finished_bag(tmp_path: Path) -> Path:
    """A closed bag of 600 samples in 8 KiB chunks, metadata.yaml removed."""
    bag = write_sample_bag(tmp_path / "run", 600, chunk_size=8192, flush_interval_s=None)
    (bag / "metadata.yaml").unlink()
    return bag


def _truncate(path: Path, size: int) -> None:
    with path.open("r+b") as stream:
        stream.truncate(size)


def test_cut_inside_a_chunk_is_partial(finished_bag: Path) -> None:
    mcap_file = finished_bag / "run_0.mcap"
    chunks = _chunk_ends(mcap_file)
    assert len(chunks) >= 4
    start, _, _ = chunks[3]
    _truncate(mcap_file, start + 100)  # inside the 4th chunk
    result = recover_bag(finished_bag)
    assert result.exit_code == EXIT_PARTIAL
    assert result.message_count == chunks[2][2]
    assert "cut-off chunk" in result.account()
    _check_prefix(finished_bag, chunks[2][2])


def test_cut_record_header_counts_by_its_kind(finished_bag: Path) -> None:
    mcap_file = finished_bag / "run_0.mcap"
    chunks = _chunk_ends(mcap_file)
    _, end, count = chunks[2]
    _truncate(mcap_file, end + 5)  # 5 bytes of the 4th chunk's record header survive
    result = recover_bag(finished_bag)
    assert result.exit_code == EXIT_PARTIAL  # the opcode says a chunk was cut off
    assert result.message_count == count
    assert result.files[0].discarded_bytes == 5
    assert (finished_bag / "run_0.mcap.orig").stat().st_size == end + 5


def test_cut_in_message_index_is_full(finished_bag: Path) -> None:
    mcap_file = finished_bag / "run_0.mcap"
    chunks = _chunk_ends(mcap_file)
    _, end, count = chunks[2]
    _truncate(mcap_file, end - 3)  # inside the 3rd chunk's last message index
    result = recover_bag(finished_bag)
    assert result.exit_code == EXIT_FULL
    assert result.message_count == count
    _check_prefix(finished_bag, count)


def _message_offsets(mcap_file: Path, chunk_start: int) -> list[int]:
    """File offsets of the message records of the uncompressed chunk at ``chunk_start``."""
    data = mcap_file.read_bytes()
    compression_length = struct.unpack_from("<I", data, chunk_start + 1 + 8 + 28)[0]
    assert compression_length == 0  # an uncompressed chunk
    records = chunk_start + 1 + 8 + 28 + 4 + 8
    (end,) = struct.unpack_from("<Q", data, records - 8)
    offsets, offset = [], records
    while offset < records + end:
        opcode, length = struct.unpack_from("<BQ", data, offset)
        if opcode == 0x05:
            offsets.append(offset)
        offset += 9 + length
    return offsets


def _flip(path: Path, offset: int, mask: int = 0xFF) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= mask
    path.write_bytes(bytes(data))


def test_corrupt_chunk_is_salvaged_record_by_record(finished_bag: Path) -> None:
    """Before: the whole chunk of 70-odd messages was dropped for one flipped payload byte."""
    mcap_file = finished_bag / "run_0.mcap"
    chunks = _chunk_ends(mcap_file)
    messages = _message_offsets(mcap_file, chunks[1][0])
    _flip(mcap_file, messages[5] + 9 + 22 + 3)  # a payload byte: the chunk CRC breaks
    _truncate(mcap_file, chunks[-1][1])  # and drop the summary and footer
    result = recover_bag(finished_bag)
    assert result.exit_code == EXIT_PARTIAL
    assert result.message_count == 600
    (file,) = result.files
    assert file.chunks_lost == 1 and file.unverified_messages == len(messages)
    assert "kept record by record from 1 damaged chunk" in result.account()
    assert sum(1 for _ in read_anyreader(finished_bag)) == 600


def test_crc_damage_behind_an_intact_summary_is_found(finished_bag: Path) -> None:
    """Before: "kept 600 messages ... nothing lost on disk" (exit 0) for a bag whose chunk
    CRC was broken; every CRC-checking reader (export, convert, analyze, play) then failed."""
    mcap_file = finished_bag / "run_0.mcap"
    chunks = _chunk_ends(mcap_file)
    messages = _message_offsets(mcap_file, chunks[2][0])
    _flip(mcap_file, messages[-1] + 9 + 22 + 1)
    with pytest.raises(BagFormatError):
        list(read_messages(mcap_file))
    result = recover_bag(finished_bag)
    assert result.exit_code == EXIT_PARTIAL and result.changed
    assert result.files[0].unverified_messages == len(messages)
    assert len(list(read_messages(finished_bag))) == 600


def test_a_broken_record_loses_only_itself(finished_bag: Path) -> None:
    """A broken record header inside a chunk: the messages after it are found through the
    chunk's message indexes."""
    mcap_file = finished_bag / "run_0.mcap"
    chunks = _chunk_ends(mcap_file)
    messages = _message_offsets(mcap_file, chunks[1][0])
    _flip(mcap_file, messages[2], 0xEE)  # opcode 0x05 -> 0xeb: not a record
    result = recover_bag(finished_bag)
    assert result.exit_code == EXIT_PARTIAL
    assert result.message_count == 599
    assert "1 indexed message(s) there unreadable" in result.account()
    (file,) = result.files
    assert file.sequence_gaps == 1
    assert sum(1 for _ in read_anyreader(finished_bag)) == 599


def test_damaged_compressed_chunk_keeps_what_decompresses(tmp_path: Path) -> None:
    bag = write_sample_bag(tmp_path / "run", 600, chunk_size=8192, flush_interval_s=None,
                           compression="zstd")
    mcap_file = bag / "run_0.mcap"
    chunks = _chunk_ends(mcap_file)
    _flip(mcap_file, chunks[1][0] + 200)
    result = recover_bag(bag)
    assert result.exit_code == EXIT_PARTIAL
    assert chunks[-1][2] - (chunks[1][2] - chunks[0][2]) <= result.message_count <= 600
    assert len(list(read_messages(bag))) == result.message_count


def test_nothing_to_recover_leaves_the_bag_alone(finished_bag: Path) -> None:
    mcap_file = finished_bag / "run_0.mcap"
    chunks = _chunk_ends(mcap_file)
    _truncate(mcap_file, chunks[0][0] + 10)
    before = mcap_file.read_bytes()
    result = recover_bag(finished_bag)
    assert result.exit_code == EXIT_NOTHING and result.message_count == 0
    assert "nothing recovered" in result.account()
    assert mcap_file.read_bytes() == before
    assert sorted(p.name for p in finished_bag.iterdir()) == ["run_0.mcap"]


def test_intact_bag_only_gets_metadata(finished_bag: Path) -> None:
    before = (finished_bag / "run_0.mcap").read_bytes()
    result = recover_bag(finished_bag)
    assert result.exit_code == EXIT_FULL and not result.changed
    assert (finished_bag / "run_0.mcap").read_bytes() == before
    _check_prefix(finished_bag, 600)


def test_bare_file_and_existing_backup(finished_bag: Path) -> None:
    mcap_file = finished_bag / "run_0.mcap"
    chunks = _chunk_ends(mcap_file)
    _truncate(mcap_file, chunks[-1][1])
    copy = finished_bag.parent / "copy.mcap"
    shutil.copy(mcap_file, copy)
    result = recover_bag(copy)
    assert result.exit_code == EXIT_FULL and result.message_count == 600
    assert not result.metadata_written
    with RosbagsReader(copy) as reader:
        assert reader.message_count == 600
    (finished_bag / "run_0.mcap.orig").write_bytes(b"")
    with pytest.raises(BagExistsError):
        recover_bag(finished_bag)


def test_not_mcap_is_unreadable(tmp_path: Path) -> None:
    bag = tmp_path / "junk"
    bag.mkdir()
    (bag / "junk_0.mcap").write_bytes(b"not an mcap file at all")
    result = recover_bag(bag)
    assert result.exit_code == EXIT_NOTHING
    assert result.files[0].status == "unreadable"
