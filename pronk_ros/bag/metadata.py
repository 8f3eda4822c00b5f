"""The rosbag2 bag metadata (version 9): `metadata.yaml` and the MCAP `rosbag2` metadata record.

Both hold the same YAML; `metadata.yaml` nests it under `rosbag2_bagfile_information:`.
`compression_format`/`compression_mode` describe rosbag2's own file/message compression and stay
empty for MCAP chunk compression (which is what rosbag2 writes for the mcap storage presets).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from pronk_ros.bag.errors import BagFormatError, BagNotFoundError
from pronk_ros.bag.qos import SAFE_LOADER, QosProfile, parse_qos_profiles

METADATA_VERSION = 9
METADATA_FILENAME = "metadata.yaml"
#: Key of the MCAP metadata record and of its single entry.
METADATA_RECORD_NAME = "rosbag2"
METADATA_RECORD_KEY = "serialized_metadata"
#: rosbag2's starting_time of a bag without messages (time_point::max()).
NO_MESSAGES_START_NS = 2**63 - 1
_ROOT_KEY = "rosbag2_bagfile_information"


@dataclass(frozen=True)
class TopicMetadata:
    """A topic as rosbag2 records it; `type_description_hash` is `RIHS01_...` or empty."""

    name: str
    type: str
    serialization_format: str = "cdr"
    offered_qos_profiles: tuple[QosProfile, ...] = ()
    type_description_hash: str = ""


@dataclass(frozen=True)
class TopicInformation:
    """A topic and how many messages the bag holds of it."""

    topic_metadata: TopicMetadata
    message_count: int


@dataclass(frozen=True)
class FileInformation:
    """One storage file: its path relative to the bag directory, times in ns since the epoch."""

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass(frozen=True)
class BagMetadata:
    """What `metadata.yaml` says of a bag (times in ns)."""

    starting_time_ns: int = NO_MESSAGES_START_NS
    duration_ns: int = 0
    message_count: int = 0
    topics_with_message_count: tuple[TopicInformation, ...] = ()
    relative_file_paths: tuple[str, ...] = ()
    files: tuple[FileInformation, ...] = ()
    custom_data: Mapping[str, str] = field(default_factory=dict)
    ros_distro: str = "jazzy"
    storage_identifier: str = "mcap"
    compression_format: str = ""
    compression_mode: str = ""
    version: int = METADATA_VERSION

    def to_dict(self) -> dict[str, Any]:
        """The YAML node, keys in rosbag2's order."""
        return {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": self.duration_ns},
            "starting_time": {"nanoseconds_since_epoch": self.starting_time_ns},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.topic_metadata.name,
                        "type": t.topic_metadata.type,
                        "serialization_format": t.topic_metadata.serialization_format,
                        "offered_qos_profiles": [
                            q.to_dict() for q in t.topic_metadata.offered_qos_profiles],
                        "type_description_hash": t.topic_metadata.type_description_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in self.topics_with_message_count
            ],
            "compression_format": self.compression_format,
            "compression_mode": self.compression_mode,
            "relative_file_paths": list(self.relative_file_paths),
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": f.starting_time_ns},
                    "duration": {"nanoseconds": f.duration_ns},
                    "message_count": f.message_count,
                }
                for f in self.files
            ],
            "custom_data": dict(self.custom_data) or None,
            "ros_distro": self.ros_distro,
        }

    @classmethod
    def from_dict(cls, node: Mapping[str, Any]) -> BagMetadata:
        """Parse a metadata node of any version rosbag2 reads (1 to 9)."""
        try:
            version = int(node["version"])
            topics = tuple(
                TopicInformation(
                    TopicMetadata(
                        name=str(t["topic_metadata"]["name"]),
                        type=str(t["topic_metadata"]["type"]),
                        serialization_format=str(t["topic_metadata"]["serialization_format"]),
                        offered_qos_profiles=parse_qos_profiles(
                            t["topic_metadata"].get("offered_qos_profiles")),
                        type_description_hash=str(
                            t["topic_metadata"].get("type_description_hash") or ""),
                    ),
                    int(t["message_count"]),
                )
                for t in node["topics_with_message_count"] or ()
            )
            files = tuple(
                FileInformation(
                    path=str(f["path"]),
                    starting_time_ns=int(f["starting_time"]["nanoseconds_since_epoch"]),
                    duration_ns=int(f["duration"]["nanoseconds"]),
                    message_count=int(f["message_count"]),
                )
                for f in node.get("files") or ()
            )
            return cls(
                version=version,
                storage_identifier=str(node["storage_identifier"] or ""),
                duration_ns=int(node["duration"]["nanoseconds"]),
                starting_time_ns=int(node["starting_time"]["nanoseconds_since_epoch"]),
                message_count=int(node["message_count"]),
                topics_with_message_count=topics,
                compression_format=str(node.get("compression_format") or ""),
                compression_mode=str(node.get("compression_mode") or ""),
                relative_file_paths=tuple(str(p) for p in node["relative_file_paths"] or ()),
                files=files,
                custom_data={str(k): str(v) for k, v in (node.get("custom_data") or {}).items()},
                ros_distro=str(node.get("ros_distro") or ""),
            )
        except BagFormatError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise BagFormatError(f"invalid bag metadata: {type(exc).__name__}: {exc}") from None


class _IndentedDumper(yaml.SafeDumper):
    """Indents list items under their key, as yaml-cpp (rosbag2) does."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        super().increase_indent(flow, False)


def _dump(node: object) -> str:
    return yaml.dump(node, Dumper=_IndentedDumper, sort_keys=False, default_flow_style=False,
                     allow_unicode=True)


def serialized_metadata(metadata: BagMetadata) -> str:
    """The value of the `serialized_metadata` key of the MCAP `rosbag2` metadata record."""
    return _dump(metadata.to_dict())


def parse_serialized_metadata(text: str) -> BagMetadata:
    """Parse the value of a `rosbag2` metadata record."""
    return BagMetadata.from_dict(_load_mapping(text, "the rosbag2 metadata record"))


def metadata_yaml(metadata: BagMetadata) -> str:
    """The text of `metadata.yaml`."""
    return _dump({_ROOT_KEY: metadata.to_dict()})


def parse_metadata_yaml(text: str, source: str = METADATA_FILENAME) -> BagMetadata:
    """Parse the text of a `metadata.yaml`."""
    root = _load_mapping(text, source)
    if not isinstance(root.get(_ROOT_KEY), Mapping):
        raise BagFormatError(f"{source} has no {_ROOT_KEY} mapping")
    return BagMetadata.from_dict(root[_ROOT_KEY])


def _load_mapping(text: str, source: str) -> Mapping[str, Any]:
    try:
        node = yaml.load(text, Loader=SAFE_LOADER)
    except yaml.YAMLError as exc:
        raise BagFormatError(f"{source} is not valid YAML: {exc}".replace("\n", " ")) from None
    if not isinstance(node, Mapping):
        raise BagFormatError(f"{source} is not a YAML mapping")
    return node


def read_metadata_file(bag_dir: Path) -> BagMetadata:
    """Read `<bag_dir>/metadata.yaml`."""
    path = bag_dir / METADATA_FILENAME
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise BagNotFoundError(f"{bag_dir} has no {METADATA_FILENAME} (was the writer killed? "
                               f"try `pronk bag recover {bag_dir}`)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BagFormatError(f"cannot read {path}: {exc}") from None
    return parse_metadata_yaml(text, str(path))


def write_metadata_file(bag_dir: Path, metadata: BagMetadata) -> Path:
    """Write `<bag_dir>/metadata.yaml` atomically (a reader never sees half a file)."""
    path = bag_dir / METADATA_FILENAME
    partial = path.with_name(f".{METADATA_FILENAME}.partial")
    partial.write_text(metadata_yaml(metadata), encoding="utf-8")
    os.replace(partial, path)
    return path
