"""Real serialized messages and the independent readers the bag tests check against.

Message `i` of a sample stream is a function of `i` alone, so a reader's output can be checked
field by field without keeping what was written.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from pronk_ros.bag.qos import QosProfile
from pronk_ros.bag.schema import type_hash
from pronk_ros.bag.writer import BagWriter

#: topic -> type; sample message i goes to TOPICS[i % len(TOPICS)].
TOPICS: dict[str, str] = {
    "/header": "std_msgs/msg/Header",
    "/pose": "geometry_msgs/msg/PoseStamped",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/clock": "rosgraph_msgs/msg/Clock",
}
TOPIC_NAMES = tuple(TOPICS)
#: Receive time of message i [ns]: 1.7e9 s epoch plus 1 ms per message.
T0_NS = 1_700_000_000_000_000_000
STEP_NS = 1_000_000
#: What the publisher reports: source time lags the receive time by 50 us.
LATENCY_NS = 50_000

RELIABLE = QosProfile(depth=0, reliability="reliable", durability="volatile")
LATCHED = QosProfile(depth=0, reliability="reliable", durability="transient_local",
                     deadline_ns=2_500_000_000)
BEST_EFFORT = QosProfile(depth=0, reliability="best_effort", durability="volatile")
OFFERED_QOS: dict[str, tuple[QosProfile, ...]] = {
    "/header": (RELIABLE,),
    "/pose": (RELIABLE, BEST_EFFORT),
    "/diagnostics": (LATCHED,),
    "/clock": (BEST_EFFORT,),
}


def receive_time(i: int) -> int:
    return T0_NS + i * STEP_NS


def sample_message(i: int) -> tuple[str, Any]:
    """Topic and rclpy message of sample i."""
    topic = TOPIC_NAMES[i % len(TOPIC_NAMES)]
    stamp_sec, stamp_nsec = divmod(receive_time(i) - LATENCY_NS, 1_000_000_000)
    if topic == "/header":
        msg = Header(frame_id=f"frame {i}")
        msg.stamp.sec, msg.stamp.nanosec = stamp_sec, stamp_nsec
    elif topic == "/pose":
        msg = PoseStamped()
        msg.header.frame_id = f"map {i}"
        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp_sec, stamp_nsec
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = i * 0.5, -1.0 * i, 1e-3 * i
        msg.pose.orientation.w = 1.0 / (1 + i)
    elif topic == "/diagnostics":
        msg = DiagnosticArray()
        msg.header.frame_id = "robot"
        msg.status = [DiagnosticStatus(level=bytes([i % 3]), name=f"leg {k}", message="ok",
                                       hardware_id=f"hw{i}",
                                       values=[KeyValue(key="i", value=str(i))])
                      for k in range(i % 3 + 1)]
    else:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = stamp_sec, stamp_nsec
    return topic, msg


def add_sample_topics(writer: BagWriter) -> None:
    for topic, type_name in TOPICS.items():
        writer.add_topic(topic, type_name, OFFERED_QOS[topic], type_hash(type_name))


def write_samples(writer: BagWriter, count: int, start: int = 0) -> None:
    for i in range(start, start + count):
        topic, msg = sample_message(i)
        writer.write(topic, serialize_message(msg), receive_time(i), receive_time(i) - LATENCY_NS)


def sample_index(topic: str, sequence: int) -> int:
    """The i of the `sequence`-th message on `topic`."""
    return sequence * len(TOPIC_NAMES) + TOPIC_NAMES.index(topic)


def write_sample_bag(path: Path, count: int, **options: Any) -> Path:
    with BagWriter(path, **options) as writer:
        add_sample_topics(writer)
        write_samples(writer, count)
    return path


def _field(msg: Any, *names: str) -> Any:
    for name in names:
        msg = getattr(msg, name)
    return msg


def check_decoded(i: int, decoded: Any) -> None:
    """Assert an independently decoded message equals sample i, field by field."""
    topic, expected = sample_message(i)
    if topic == "/header":
        assert decoded.frame_id == expected.frame_id
        assert (decoded.stamp.sec, decoded.stamp.nanosec) == (expected.stamp.sec,
                                                              expected.stamp.nanosec)
    elif topic == "/pose":
        assert decoded.header.frame_id == expected.header.frame_id
        assert _field(decoded, "header", "stamp", "nanosec") == expected.header.stamp.nanosec
        for axis in "xyz":
            assert getattr(decoded.pose.position, axis) == getattr(expected.pose.position, axis)
        assert decoded.pose.orientation.w == expected.pose.orientation.w
    elif topic == "/diagnostics":
        assert len(decoded.status) == len(expected.status)
        for got, want in zip(decoded.status, expected.status, strict=True):
            assert got.name == want.name and got.hardware_id == want.hardware_id
            assert int(got.level if not isinstance(got.level, bytes) else got.level[0]) == \
                want.level[0]
            assert [(v.key, v.value) for v in got.values] == [("i", str(i))]
    else:
        assert (decoded.clock.sec, decoded.clock.nanosec) == (expected.clock.sec,
                                                              expected.clock.nanosec)


@dataclass(frozen=True)
class Decoded:
    """One message as an independent reader saw it."""

    topic: str
    log_time_ns: int
    publish_time_ns: int | None
    sequence: int | None
    message: Any


def read_anyreader(bag_dir: Path) -> Iterator[Decoded]:
    """rosbags AnyReader on the bag directory: metadata.yaml, schemas, RIHS01 hash check."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag_dir]) as reader:
        for connection, timestamp, raw in reader.messages():
            yield Decoded(connection.topic, timestamp, None, None,
                          reader.deserialize(raw, connection.msgtype))


def read_rosbags_file(mcap_file: Path) -> tuple[dict[str, int], list[tuple[str, int]]]:
    """rosbags' MCAP storage on a bare file (needs profile ros2 and a valid footer)."""
    from rosbags.rosbag2 import Reader

    with Reader(mcap_file) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        return counts, [(c.topic, t) for c, t, _ in reader.messages()]


def read_mcap_ros2(mcap_file: Path) -> Iterator[Decoded]:
    """The mcap library's seeking reader with mcap-ros2-support's decoder."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with mcap_file.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            yield Decoded(channel.topic, message.log_time, message.publish_time,
                          message.sequence, decoded)


def listed_files(bag: Path) -> list[Path]:
    """The storage files metadata.yaml lists, read with PyYAML (not our metadata code)."""
    node = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return [bag / p for p in node["relative_file_paths"]]


def mcap_records(bag: Path) -> dict[str, Any]:
    """What the mcap library sees: messages (topic, bytes, log, publish time) in order, the
    schemas and channel metadata by topic, and the chunk compressions of each file."""
    messages, schemas, channels, compressions = [], {}, {}, []
    for path in listed_files(bag):
        with path.open("rb") as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            assert summary is not None
            compressions.append({c.compression for c in summary.chunk_indexes})
            for _schema, channel, message in reader.iter_messages(log_time_order=True):
                messages.append((channel.topic, message.data, message.log_time,
                                 message.publish_time))
            for channel in summary.channels.values():
                schema = summary.schemas[channel.schema_id]
                schemas[channel.topic] = (schema.name, schema.encoding, schema.data)
                channels[channel.topic] = (channel.message_encoding, channel.metadata)
    return {"messages": messages, "schemas": schemas, "channels": channels,
            "compressions": compressions}
