"""Decoded messages of one bag topic as CSV or JSON Lines rows, without a ROS graph.

Decoding: a type installed here (with the recorded type hash, when the bag has one) is
deserialized by rclpy into its generated class and rendered by `pronk_ros.messages.introspection`;
any other type (a bag from another machine or tool) is decoded from the bag's own schema
(`ros2msg` or `ros2idl` text) with `rosbags.typesys`, rendered in the same plain-data
convention (nested dicts in field order, lists, octets as integers 0-255, chars as strings).

Rows: `log_time` and `publish_time` (ns since the epoch), then the message's top-level fields
or the selected field paths. CSV flattens nested values into columns named by their path
(`header.stamp.sec`, `values[2]`); the header names the first message's columns, and a message
whose columns differ (a sequence of another length) is an error naming the way out. JSON
Lines keeps the nesting; non-finite floats are written as NaN/Infinity, as Python's json does.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, TextIO

from pronk_ros.bag.errors import BagError, BagFormatError, DefinitionNotFoundError
from pronk_ros.bag.reader import BagSummary, TopicSummary, read_bag_summary, read_messages
from pronk_ros.bag.schema import MessageDefinition, type_hash
from pronk_ros.messages.introspection import (
    FieldPathError,
    UnknownTypeError,
    csv_row,
    field_path,
    message_class,
    message_to_data,
)

TIME_COLUMNS = ("log_time", "publish_time")
_IDL_SEPARATOR = "=" * 80 + "\n"
# rosbags' IDL grammar has no preprocessor; each included file is a section of its own anyway.
_IDL_INCLUDE = re.compile(r"^#include[^\n]*$", re.MULTILINE)


class ExportError(BagError, ValueError):
    """A topic that is not in the bag, cannot be decoded, or does not fit the output format."""


class TopicDecoder(Protocol):
    """CDR bytes -> plain data of a message or of selected fields of it."""

    #: Where the type definition came from: "the installed type" or "the bag's schema".
    source: str

    def message_data(self, cdr: bytes) -> dict[str, Any]:
        """Plain data of the whole message (top-level fields in order)."""
        ...

    def field_reader(self, path: str) -> Callable[[bytes], Any]:
        """A function of CDR bytes returning the plain data of field `path` (checked now)."""
        ...


class InstalledDecoder:
    """Decodes with rclpy into the installed generated class."""

    source = "the installed type"

    def __init__(self, message_type: type) -> None:
        from rclpy.serialization import deserialize_message

        self._type = message_type
        self._deserialize = deserialize_message
        self._fields: dict[str, Callable[[Any], Any]] = {}

    def _decode(self, cdr: bytes) -> Any:
        return self._deserialize(cdr, self._type)

    def message_data(self, cdr: bytes) -> dict[str, Any]:
        return message_to_data(self._decode(cdr))

    def field_reader(self, path: str) -> Callable[[bytes], Any]:
        selected = field_path(self._type, path)
        return lambda cdr: selected.data(self._decode(cdr))


class SchemaDecoder:
    """Decodes from the bag's own message definition (rosbags' type system)."""

    source = "the bag's schema"

    def __init__(self, type_name: str, definition: MessageDefinition) -> None:
        from rosbags.typesys import (
            Stores,
            TypesysError,
            get_types_from_idl,
            get_types_from_msg,
            get_typestore,
        )

        self._store = get_typestore(Stores.EMPTY)
        self._type_name = type_name
        try:
            if definition.encoding == "ros2msg":
                types = get_types_from_msg(definition.text, type_name)
            elif definition.encoding == "ros2idl":
                types = {}
                for section in definition.text.split(_IDL_SEPARATOR):
                    idl = section.split("\n", 1)[1] if section.startswith("IDL: ") else section
                    if idl.strip():
                        types.update(get_types_from_idl(_IDL_INCLUDE.sub("", idl)))
            else:
                raise ExportError(f"cannot decode {type_name}: schema encoding "
                                  f"{definition.encoding!r} is neither ros2msg nor ros2idl")
            self._store.register(types)
        except TypesysError as exc:
            raise ExportError(f"cannot decode {type_name} from the bag's schema: "
                              f"{str(exc).splitlines()[0]}") from None
        if type_name not in self._store.fielddefs:
            raise ExportError(f"the bag's schema of {type_name} does not define it")

    def _decode(self, cdr: bytes) -> Any:
        try:
            return self._store.deserialize_cdr(cdr, self._type_name)
        except Exception as exc:  # rosbags raises assorted errors on CDR that does not fit
            raise BagFormatError(f"a {self._type_name} message does not decode with the "
                                 f"bag's schema ({type(exc).__name__}: {exc})") from None

    def message_data(self, cdr: bytes) -> dict[str, Any]:
        return self._struct_data(self._decode(cdr), self._type_name)

    def field_reader(self, path: str) -> Callable[[bytes], Any]:
        names = path.split(".")
        type_name: str | None = self._type_name
        desc: Any = None
        for depth, name in enumerate(names):
            if type_name is None:
                raise FieldPathError(f"field {path!r}: {'.'.join(names[:depth])!r} has no "
                                     "fields")
            fields = dict(self._store.fielddefs[type_name][1])
            if name not in fields:
                raise FieldPathError(f"field {path!r}: {type_name} has no field {name!r} "
                                     f"(fields: {', '.join(fields)})")
            desc = fields[name]
            type_name = desc[1] if desc[0] == _NAME else None
        attributes = [_attribute(n) for n in names]

        def read(cdr: bytes) -> Any:
            value = self._decode(cdr)
            for attribute in attributes:
                value = getattr(value, attribute)
            return self._value_data(value, desc)

        return read

    def _struct_data(self, message: Any, type_name: str) -> dict[str, Any]:
        return {name: self._value_data(getattr(message, _attribute(name)), desc)
                for name, desc in self._store.fielddefs[type_name][1]}

    def _value_data(self, value: Any, desc: Any) -> Any:
        kind, detail = desc
        if kind == _NAME:
            return self._struct_data(value, detail)
        if kind in (_ARRAY, _SEQUENCE):
            element = detail[0]
            if hasattr(value, "tolist"):  # numpy array of a primitive
                items = value.tolist()
                return [chr(x) for x in items] if element == (_BASE, ("char", 0)) else items
            return [self._value_data(item, element) for item in value]
        primitive = detail[0]
        if primitive == "char":
            return chr(value)
        return value.item() if hasattr(value, "item") else value


# rosbags' Nodetype values (imported lazily with rosbags itself).
_BASE, _NAME, _ARRAY, _SEQUENCE = 1, 2, 3, 4


def _attribute(name: str) -> str:
    from rosbags.typesys.base import normalize_fieldname

    return normalize_fieldname(name)


def topic_decoder(topic: TopicSummary) -> TopicDecoder:
    """The installed type if it is the recorded one, else the bag's schema."""
    type_name = topic.metadata.type
    if topic.metadata.serialization_format != "cdr":
        raise ExportError(f"cannot decode {topic.metadata.name}: serialization format "
                          f"{topic.metadata.serialization_format!r} is not cdr")
    try:
        message_type = message_class(type_name)
    except UnknownTypeError:
        return SchemaDecoder(type_name, topic.definition)
    recorded = topic.metadata.type_description_hash
    if recorded:
        try:
            if type_hash(type_name) != recorded:
                return SchemaDecoder(type_name, topic.definition)
        except DefinitionNotFoundError:
            pass
    return InstalledDecoder(message_type)


@dataclass(frozen=True)
class ExportedRow:
    """One message: its times [ns since the epoch] and column name -> plain data."""

    log_time_ns: int
    publish_time_ns: int
    values: Mapping[str, Any]


@dataclass(frozen=True)
class TopicExport:
    """The rows of one topic, decoded lazily as they are iterated."""

    topic: TopicSummary
    decoder: TopicDecoder
    fields: tuple[str, ...]
    rows: Iterable[ExportedRow]


def topic_export(bag: Path | BagSummary, topic: str, fields: Sequence[str] = (),
                 decoder: TopicDecoder | None = None) -> TopicExport:
    """The rows of `topic` in log-time order; field paths are checked before any is read."""
    summary = bag if isinstance(bag, BagSummary) else read_bag_summary(bag)
    by_name = {t.metadata.name: t for t in summary.topics}
    name = topic if topic.startswith("/") else "/" + topic
    if name not in by_name:
        raise ExportError(f"topic {name} is not in {summary.path} (topics: "
                          f"{', '.join(by_name) or 'none'})")
    chosen = decoder or topic_decoder(by_name[name])
    readers = {path: chosen.field_reader(path) for path in dict.fromkeys(fields)}

    def rows() -> Iterator[ExportedRow]:
        for message in read_messages(summary.path, topics=[name]):
            values = ({path: read(message.data) for path, read in readers.items()} if readers
                      else chosen.message_data(message.data))
            yield ExportedRow(message.log_time_ns, message.publish_time_ns, values)

    return TopicExport(by_name[name], chosen, tuple(readers), rows())


def column_names(values: Mapping[str, Any]) -> list[str]:
    """CSV column names of plain data, in the order `introspection.flattened` yields values."""
    names: list[str] = []

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, Mapping):
            for key, item in value.items():
                walk(f"{prefix}.{key}" if prefix else str(key), item)
        elif isinstance(value, list):
            for index, item in enumerate(value):
                walk(f"{prefix}[{index}]", item)
        else:
            names.append(prefix)

    walk("", values)
    return names


def write_csv(export: TopicExport, stream: TextIO) -> int:
    """Write a header and one row per message; the number of messages."""
    header: list[str] | None = None
    count = 0
    for row in export.rows:
        columns = column_names(row.values)
        if header is None:
            header = columns
            stream.write(csv_row([*TIME_COLUMNS, *header]) + "\n")
        elif columns != header:
            raise ExportError(
                f"message {count} of {export.topic.metadata.name} has {len(columns)} columns, "
                f"the first had {len(header)} (a sequence changed length); select fixed-size "
                f"fields with --field or use --format jsonl")
        stream.write(csv_row([row.log_time_ns, row.publish_time_ns, *row.values.values()])
                     + "\n")
        count += 1
    return count


def write_jsonl(export: TopicExport, stream: TextIO) -> int:
    """Write one JSON object per message; the number of messages."""
    count = 0
    for row in export.rows:
        stream.write(json.dumps({TIME_COLUMNS[0]: row.log_time_ns,
                                 TIME_COLUMNS[1]: row.publish_time_ns, **row.values},
                                ensure_ascii=False) + "\n")
        count += 1
    return count


WRITERS: dict[str, Callable[[TopicExport, TextIO], int]] = {"csv": write_csv,
                                                            "jsonl": write_jsonl}
