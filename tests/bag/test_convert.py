"""Convert: messages copied byte for byte with their times (as the mcap library and rosbags read
them), schemas, QoS, type hashes and custom data kept; topic and time selection exact; split
output readable file by file; bags from another tool; errors leave no output behind."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import pytest
from bag_samples import (
    LATENCY_NS,
    STEP_NS,
    T0_NS,
    TOPIC_NAMES,
    check_decoded,
    listed_files,
    mcap_records,
    read_anyreader,
    read_mcap_ros2,
    read_rosbags_file,
    receive_time,
    write_sample_bag,
)
from mcap.reader import make_reader
from test_export import write_probe_bag

from pronk_ros.bag.convert import ConvertError, ConvertOptions, convert_bag
from pronk_ros.bag.errors import BagExistsError, BagFormatError, BagNotFoundError, BagOutputError
from pronk_ros.bag.metadata import read_metadata_file

COUNT = 401
SCENARIO = {"pronk.scenario": "nominal", "recorder": "pronk_recorder"}


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_sample_bag(tmp_path_factory.mktemp("convert") / "run", COUNT, chunk_size=4096,
                            custom_data=SCENARIO)


def test_round_trip_through_every_compression_is_byte_exact(source: Path,
                                                            tmp_path: Path) -> None:
    original = mcap_records(source)
    assert original["compressions"] == [{""}]
    bag = source
    for compression in ("none", "zstd", "lz4"):
        out = tmp_path / compression
        result = convert_bag(bag, out, ConvertOptions(compression=compression,
                                                      chunk_size=4096))
        assert result.message_count == COUNT and result.files == (f"{compression}_0.mcap",)
        converted = mcap_records(out)
        assert converted["messages"] == original["messages"]  # bytes, log and publish times
        assert converted["schemas"] == original["schemas"]
        assert converted["channels"] == original["channels"]  # QoS YAML and type hash
        assert converted["compressions"] == [{"" if compression == "none" else compression}]
        metadata = read_metadata_file(out)
        assert metadata.custom_data == SCENARIO and metadata.ros_distro == "jazzy"
        assert metadata.topics_with_message_count == read_metadata_file(
            source).topics_with_message_count
        bag = out
    # rosbags decodes every message of the last bag (checking the RIHS01 hashes).
    seen = list(read_anyreader(bag))
    assert [d.log_time_ns for d in seen] == [receive_time(i) for i in range(COUNT)]
    for i, decoded in enumerate(seen):
        check_decoded(i, decoded.message)


def _counts(bag: Path) -> Counter[str]:
    return Counter(topic for topic, *_ in mcap_records(bag)["messages"])


def _expected(indices: range, topics: tuple[str, ...] = TOPIC_NAMES) -> Counter[str]:
    counts = Counter(TOPIC_NAMES[i % len(TOPIC_NAMES)] for i in indices)
    return Counter({t: n for t, n in counts.items() if t in topics})


@pytest.mark.parametrize(("options", "topics"), [
    ({"topics": ("/pose", "clock")}, ("/pose", "/clock")),  # a relative name is made absolute
    ({"exclude": "^/(header|diag)"}, ("/pose", "/clock")),
    ({"topics": ("/pose", "/header"), "exclude": "head"}, ("/pose",)),
])
def test_topic_selection(source: Path, tmp_path: Path, options: dict[str, Any],
                         topics: tuple[str, ...]) -> None:
    result = convert_bag(source, tmp_path / "out", ConvertOptions(**options))
    assert tuple(t for t, _ in result.topics) == topics
    assert _counts(tmp_path / "out") == _expected(range(COUNT), topics)
    assert set(mcap_records(tmp_path / "out")["schemas"]) == set(topics)


# Message i is logged at T0_NS + i * STEP_NS; both ends of a window are included.
@pytest.mark.parametrize(("options", "indices"), [
    ({"start_ns": receive_time(100), "end_ns": receive_time(199)}, range(100, 200)),
    ({"start_ns": receive_time(100) + 1, "end_ns": receive_time(199) - 1}, range(101, 199)),
    ({"start_offset_ns": 50 * STEP_NS, "duration_ns": 25 * STEP_NS}, range(50, 76)),
    ({"start_offset_ns": 390 * STEP_NS}, range(390, COUNT)),
    ({"end_ns": receive_time(9)}, range(0, 10)),
    ({"duration_ns": 9 * STEP_NS}, range(0, 10)),
    ({"start_ns": receive_time(300), "duration_ns": STEP_NS // 2}, range(300, 301)),
    ({"start_ns": T0_NS + 10**12}, range(0)),  # after the bag: topics without messages
])
def test_time_window(source: Path, tmp_path: Path, options: dict[str, Any],
                     indices: range) -> None:
    result = convert_bag(source, tmp_path / "out", ConvertOptions(**options))
    assert result.message_count == len(indices)
    assert len(result.topics) == len(TOPIC_NAMES)
    messages = mcap_records(tmp_path / "out")["messages"]
    assert [m[2] for m in messages] == [receive_time(i) for i in indices]
    assert [m[3] for m in messages] == [receive_time(i) - LATENCY_NS for i in indices]


def test_topics_and_window_together(source: Path, tmp_path: Path) -> None:
    options = ConvertOptions(topics=("/diagnostics",), start_offset_ns=10 * STEP_NS,
                             duration_ns=100 * STEP_NS, compression="zstd")
    result = convert_bag(source, tmp_path / "out", options)
    assert result.window == (receive_time(10), receive_time(110))
    assert _counts(tmp_path / "out") == _expected(range(10, 111), ("/diagnostics",))


@pytest.mark.parametrize("split", ["size", "duration"])
def test_split_output_gives_several_readable_files(source: Path, tmp_path: Path,
                                                   split: str) -> None:
    options = (ConvertOptions(split_size_bytes=30_000, chunk_size=4096, compression="zstd")
               if split == "size" else ConvertOptions(split_duration_s=0.1, compression="lz4"))
    result = convert_bag(source, tmp_path / "out", options)
    files = listed_files(tmp_path / "out")
    assert len(files) >= 3 and [f.name for f in files] == list(result.files)
    total = 0
    for path in files:
        counts, _ = read_rosbags_file(path)  # bare file: profile ros2 and a valid footer
        decoded = list(read_mcap_ros2(path))
        assert len(decoded) == sum(counts.values()) > 0
        times = [d.log_time_ns for d in decoded]
        if split == "size":
            assert path.stat().st_size <= 30_000
        else:
            assert times[-1] - times[0] <= 100_000_000
        total += len(decoded)
    assert total == COUNT
    assert mcap_records(tmp_path / "out")["messages"] == mcap_records(source)["messages"]
    seen = list(read_anyreader(tmp_path / "out"))
    for i, decoded in enumerate(seen):
        check_decoded(i, decoded.message)


def test_split_source_and_bare_file_source(source: Path, tmp_path: Path) -> None:
    split = convert_bag(source, tmp_path / "split", ConvertOptions(split_duration_s=0.05))
    assert len(split.files) > 3
    joined = convert_bag(tmp_path / "split", tmp_path / "joined", ConvertOptions())
    assert joined.files == ("joined_0.mcap",)
    assert mcap_records(tmp_path / "joined")["messages"] == mcap_records(source)["messages"]
    # A bare .mcap file: the custom data comes from its rosbag2 record.
    single = convert_bag(source / "run_0.mcap", tmp_path / "single", ConvertOptions())
    assert single.message_count == COUNT
    assert read_metadata_file(tmp_path / "single").custom_data == SCENARIO


def test_bag_from_another_tool(tmp_path: Path) -> None:
    source = write_probe_bag(tmp_path / "probe")
    convert_bag(source, tmp_path / "out", ConvertOptions(compression="zstd"))
    original, converted = mcap_records(source), mcap_records(tmp_path / "out")
    assert converted["messages"] == original["messages"]
    assert converted["schemas"] == original["schemas"]  # acme_msgs/Probe is not installed
    # rosbags keeps the type hashes only in the bag metadata; the new channels carry them.
    before = {t.topic_metadata.name: t.topic_metadata
              for t in read_metadata_file(source).topics_with_message_count}
    after = read_metadata_file(tmp_path / "out")
    assert {t.topic_metadata.name: t.topic_metadata
            for t in after.topics_with_message_count} == before
    assert after.ros_distro == "rosbags"
    for topic, (_, metadata) in converted["channels"].items():
        assert metadata["topic_type_hash"] == before[topic].type_description_hash
    from rosbags.highlevel import AnyReader  # checks the hashes against the schemas

    with AnyReader([tmp_path / "out"]) as reader:
        assert Counter(c.topic for c, _, _ in reader.messages()) == {"/chatter": 5, "/probe": 5}
    decoded = [d for d in read_mcap_ros2(tmp_path / "out" / "out_0.mcap") if d.topic == "/probe"]
    assert [d.message.label for d in decoded] == [f"p{i}" for i in range(5)]


def _leftovers(root: Path) -> list[str]:
    return sorted(p.name for p in root.iterdir())


def test_existing_output_is_refused_and_empty_directory_accepted(source: Path,
                                                                 tmp_path: Path) -> None:
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("mine")
    with pytest.raises(BagExistsError, match="already exists"):
        convert_bag(source, tmp_path / "full", ConvertOptions())
    with pytest.raises(BagOutputError, match="would write into the input bag"):
        convert_bag(source, source, ConvertOptions())
    (tmp_path / "file").write_text("mine")
    with pytest.raises(BagExistsError):
        convert_bag(source, tmp_path / "file", ConvertOptions())
    (tmp_path / "empty").mkdir()
    assert convert_bag(source, tmp_path / "empty", ConvertOptions()).message_count == COUNT
    assert _leftovers(tmp_path) == ["empty", "file", "full"]


def test_unreadable_source_leaves_no_output(source: Path, tmp_path: Path) -> None:
    with pytest.raises(BagNotFoundError):
        convert_bag(tmp_path / "nope", tmp_path / "out", ConvertOptions())
    # A chunk corrupt in the middle: found only while copying, after output was started.
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "metadata.yaml").write_text((source / "metadata.yaml").read_text())
    data = bytearray((source / "run_0.mcap").read_bytes())
    with (source / "run_0.mcap").open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    chunk = summary.chunk_indexes[len(summary.chunk_indexes) // 2]
    data[chunk.chunk_start_offset + 100] ^= 0xFF
    (bad / "run_0.mcap").write_bytes(bytes(data))
    (tmp_path / "root").mkdir()
    with pytest.raises(BagFormatError, match="corrupt"):
        convert_bag(bad, tmp_path / "root" / "out", ConvertOptions())
    assert _leftovers(tmp_path / "root") == []  # neither the output nor the staging directory


@pytest.mark.parametrize(("options", "message"), [
    ({"topics": ("/nope", "/pose", "/also_nope")}, r"unknown topics: /nope, /also_nope \(the "
                                                   r"bag has /header, /pose"),
    ({"exclude": "."}, "no topic left to convert"),
    ({"exclude": "("}, "invalid exclude regex"),
    ({"compression": "bz2"}, "compression must be one of none, zstd, lz4"),
    ({"start_ns": 5, "start_offset_ns": 5}, "not both"),
    ({"end_ns": 5, "duration_ns": 5}, "not both"),
    ({"start_ns": 10, "end_ns": 5}, "before the start"),
    ({"start_offset_ns": 10**12, "end_ns": T0_NS}, "before the start"),
    ({"duration_ns": 0}, "duration must be > 0"),
    ({"start_offset_ns": -1}, "must be >= 0"),
])
def test_option_errors(source: Path, tmp_path: Path, options: dict[str, Any],
                       message: str) -> None:
    with pytest.raises(ConvertError, match=message):
        convert_bag(source, tmp_path / "out", ConvertOptions(**options))
    assert _leftovers(tmp_path) == []
