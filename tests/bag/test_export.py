"""Export of decoded messages: CSV and JSONL round trips, field selection, decoding from the
bag's own schema (cross-checked against the installed types), and errors."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Header

from pronk_ros.bag.export import (
    ExportError,
    InstalledDecoder,
    SchemaDecoder,
    column_names,
    topic_decoder,
    topic_export,
    write_csv,
    write_jsonl,
)
from pronk_ros.bag.qos import QosProfile
from pronk_ros.bag.reader import read_bag_summary
from pronk_ros.bag.schema import MessageDefinition, package_share_directory
from pronk_ros.bag.writer import BagWriter
from pronk_ros.messages.introspection import FieldPathError, flattened, message_to_data
from tests.bag.bag_samples import (
    LATENCY_NS,
    TOPIC_NAMES,
    receive_time,
    sample_index,
    sample_message,
    write_sample_bag,
)

COUNT = 24
#: A type that is not installed here, as another tool would store it (root, then dependency).
PROBE_MSG = """# A probe reading from some other robot.
std_msgs/Header header
float64[3] gains
string label
uint8[] blob
char grade
Sample[] samples
================================================================================
MSG: acme_msgs/Sample
int32 k
float32 v
"""


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_sample_bag(tmp_path_factory.mktemp("export") / "run", COUNT)


def expected_data(i: int) -> dict[str, Any]:
    return message_to_data(sample_message(i)[1])


def exported(bag: Path, topic: str, fmt: str, fields: tuple[str, ...] = ()) -> str:
    stream = io.StringIO()
    {"csv": write_csv, "jsonl": write_jsonl}[fmt](topic_export(bag, topic, fields), stream)
    return stream.getvalue()


def parsed_cell(cell: str, like: Any) -> Any:
    """A CSV cell read back as the type of the recorded value."""
    if isinstance(like, bool):
        return cell == "True"
    return type(like)(cell)


@pytest.mark.parametrize("topic", ["/header", "/pose", "/clock"])
def test_csv_round_trips_every_recorded_value(bag: Path, topic: str) -> None:
    rows = list(csv.reader(io.StringIO(exported(bag, topic, "csv"))))
    header, body = rows[0], rows[1:]
    first = sample_index(topic, 0)
    assert header == ["log_time", "publish_time", *column_names(expected_data(first))]
    assert len(body) == COUNT // len(TOPIC_NAMES)
    for sequence, row in enumerate(body):
        i = sample_index(topic, sequence)
        assert int(row[0]) == receive_time(i)
        assert int(row[1]) == receive_time(i) - LATENCY_NS
        values = list(flattened(expected_data(i)))
        assert [parsed_cell(c, v) for c, v in zip(row[2:], values, strict=True)] == values


@pytest.mark.parametrize("topic", TOPIC_NAMES)
def test_jsonl_round_trips_every_recorded_value(bag: Path, topic: str) -> None:
    lines = exported(bag, topic, "jsonl").splitlines()
    assert len(lines) == COUNT // len(TOPIC_NAMES)
    for sequence, line in enumerate(lines):
        i = sample_index(topic, sequence)
        row = json.loads(line)
        assert list(row)[:2] == ["log_time", "publish_time"]
        assert (row.pop("log_time"), row.pop("publish_time")) == (receive_time(i),
                                                                   receive_time(i) - LATENCY_NS)
        assert row == expected_data(i)


def test_field_selection_names_and_orders_columns(bag: Path) -> None:
    fields = ("pose.position", "header.frame_id")
    rows = list(csv.reader(io.StringIO(exported(bag, "/pose", "csv", fields))))
    assert rows[0] == ["log_time", "publish_time", "pose.position.x", "pose.position.y",
                       "pose.position.z", "header.frame_id"]
    for sequence, row in enumerate(rows[1:]):
        message = sample_message(sample_index("/pose", sequence))[1]
        position = message.pose.position
        assert [float(x) for x in row[2:5]] == [position.x, position.y, position.z]
        assert row[5] == message.header.frame_id
    first = json.loads(exported(bag, "/pose", "jsonl", fields).splitlines()[0])
    assert list(first) == ["log_time", "publish_time", *fields]
    assert first["pose.position"] == {"x": 0.5, "y": -1.0, "z": 0.001}


def test_bad_field_is_a_one_line_error_before_any_output(bag: Path) -> None:
    with pytest.raises(FieldPathError) as raised:
        topic_export(bag, "/pose", ("pose.positoin.x",))
    text = str(raised.value)
    assert "has no field 'positoin'" in text and "\n" not in text


def test_unknown_topic_lists_the_bag_topics(bag: Path) -> None:
    with pytest.raises(ExportError, match=r"topic /nope is not in .* \(topics: /header, "):
        topic_export(bag, "/nope")


def test_csv_refuses_rows_whose_columns_change_but_jsonl_keeps_them(bag: Path) -> None:
    # /diagnostics holds 1, 2, then 3 statuses per message.
    with pytest.raises(ExportError, match="a sequence changed length"):
        exported(bag, "/diagnostics", "csv")
    rows = list(csv.reader(io.StringIO(exported(bag, "/diagnostics", "csv",
                                                ("header.frame_id",)))))
    assert rows[1][2:] == ["robot"]


def test_schema_decoder_agrees_with_the_installed_types(bag: Path) -> None:
    # Two independent decoders of the same bytes: rclpy's generated classes and rosbags
    # reading the schema stored in the bag.
    summary = read_bag_summary(bag)
    for topic in summary.topics:
        installed = topic_decoder(topic)
        assert isinstance(installed, InstalledDecoder)
        schema = SchemaDecoder(topic.metadata.type, topic.definition)
        a = list(topic_export(summary, topic.metadata.name, decoder=installed).rows)
        b = list(topic_export(summary, topic.metadata.name, decoder=schema).rows)
        assert a == b and len(a) == COUNT // len(TOPIC_NAMES)
    field = SchemaDecoder("geometry_msgs/msg/PoseStamped",
                          summary.topics[1].definition).field_reader("header.stamp")
    assert field(serialize_message(sample_message(1)[1])) == expected_data(1)["header"]["stamp"]


def test_schema_decoder_reads_ros2idl_definitions() -> None:
    separator = "=" * 80 + "\n"
    header = (package_share_directory("std_msgs") / "msg" / "Header.idl").read_text()
    time = (package_share_directory("builtin_interfaces") / "msg" / "Time.idl").read_text()
    text = (f"{separator}IDL: std_msgs/msg/Header\n{header}\n{separator}"
            f"IDL: builtin_interfaces/msg/Time\n{time}")
    decoder = SchemaDecoder("std_msgs/msg/Header", MessageDefinition("ros2idl", text))
    message = Header(frame_id="base")
    message.stamp.sec, message.stamp.nanosec = 12, 345
    assert decoder.message_data(serialize_message(message)) == {
        "stamp": {"sec": 12, "nanosec": 345}, "frame_id": "base"}


def test_recorded_type_that_differs_from_the_installed_one_is_decoded_by_schema(
        tmp_path: Path) -> None:
    # A bag from a machine whose std_msgs/String had another definition (and hash).
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    other = MessageDefinition("ros2msg", "string data\nint32 extra\n")
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(other.text, "std_msgs/msg/String"))
    cdr = bytes(store.serialize_cdr(store.types["std_msgs/msg/String"](data="hi", extra=7),
                                    "std_msgs/msg/String"))
    with BagWriter(tmp_path / "other") as writer:
        writer.add_topic("/s", "std_msgs/msg/String", [QosProfile()], "RIHS01_" + "0" * 64,
                         definition=other)
        writer.write("/s", cdr, 10, 10)
    export = topic_export(tmp_path / "other", "/s")
    assert isinstance(export.decoder, SchemaDecoder)
    assert [r.values for r in export.rows] == [{"data": "hi", "extra": 7}]


def write_probe_bag(path: Path) -> Path:
    """A bag written by rosbags with std_msgs/String and the uninstalled acme_msgs/Probe."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(PROBE_MSG, "acme_msgs/msg/Probe"))
    types = store.types
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        chatter = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        probe = writer.add_connection("/probe", "acme_msgs/msg/Probe", typestore=store)
        for i in range(5):
            t = 1_000_000_000 + i * 100_000_000
            writer.write(chatter, t, store.serialize_cdr(
                types["std_msgs/msg/String"](data=f"hello {i}"), "std_msgs/msg/String"))
            header = types["std_msgs/msg/Header"](
                stamp=types["builtin_interfaces/msg/Time"](sec=i, nanosec=7), frame_id="lab")
            message = types["acme_msgs/msg/Probe"](
                header=header, gains=np.array([i, 0.5, -2.0]), label=f"p{i}",
                blob=np.array([1, 2, 250], dtype=np.uint8), grade=ord("A") + i,
                samples=[types["acme_msgs/msg/Sample"](k=k, v=np.float32(0.25 * k))
                         for k in range(2)])
            writer.write(probe, t + 50, store.serialize_cdr(message, "acme_msgs/msg/Probe"))
    return path


def probe_data(i: int) -> dict[str, Any]:
    return {"header": {"stamp": {"sec": i, "nanosec": 7}, "frame_id": "lab"},
            "gains": [float(i), 0.5, -2.0], "label": f"p{i}", "blob": [1, 2, 250],
            "grade": chr(ord("A") + i), "samples": [{"k": 0, "v": 0.0}, {"k": 1, "v": 0.25}]}


def test_bag_from_another_tool_exports_uninstalled_types_from_its_schema(
        tmp_path: Path) -> None:
    bag = write_probe_bag(tmp_path / "probe")
    export = topic_export(bag, "/probe")
    assert export.decoder.source == "the bag's schema"
    rows = list(export.rows)
    assert [r.values for r in rows] == [probe_data(i) for i in range(5)]
    assert [r.log_time_ns for r in rows] == [1_000_000_050 + i * 100_000_000 for i in range(5)]
    chatter = topic_export(bag, "/chatter")
    assert chatter.decoder.source == "the installed type"
    assert [r.values for r in chatter.rows] == [{"data": f"hello {i}"} for i in range(5)]
    csv_rows = list(csv.reader(io.StringIO(exported(bag, "/probe", "csv",
                                                    ("samples", "grade")))))
    assert csv_rows[0][2:] == ["samples[0].k", "samples[0].v", "samples[1].k", "samples[1].v",
                               "grade"]
    assert csv_rows[3][2:] == ["0", "0.0", "1", "0.25", "C"]
    with pytest.raises(FieldPathError, match="std_msgs/msg/Header has no field 'w'"):
        topic_export(bag, "/probe", ("header.w",))
    with pytest.raises(FieldPathError, match="'label' has no fields"):
        topic_export(bag, "/probe", ("label.x",))


def test_undecodable_schema_is_an_export_error(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "bad") as writer:
        writer.add_topic("/x", "acme_msgs/msg/Broken", [QosProfile()], "",
                         definition=MessageDefinition("ros2msg", "int32[ broken\n"))
        writer.write("/x", b"\x00\x01\x00\x00", 1, 1)
    with pytest.raises(ExportError, match="cannot decode acme_msgs/msg/Broken"):
        topic_export(tmp_path / "bad", "/x")
