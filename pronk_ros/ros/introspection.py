"""Message introspection: types by name, messages <-> plain data, YAML-like text and CSV rows.

What ``ros2 topic echo|pub`` users expect of a message, without rosidl_runtime_py (not
available as a wheel): the field layout comes from each generated class's ``SLOT_TYPES``
(rosidl_parser definitions), in the order of ``get_fields_and_field_types()``.

Plain data is what YAML can hold: dicts in field order, lists, bool, int, float, str. Octets
(``byte``) become integers 0-255; ``--no-arr``/``--no-str`` replace arrays and strings by a
placeholder naming their type and length.
"""

from __future__ import annotations

import csv
import difflib
import importlib
import io
import math
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml
from rosidl_parser.definition import (
    AbstractGenericString,
    AbstractNestedType,
    AbstractType,
    AbstractWString,
    Array,
    BasicType,
    BoundedSequence,
    BoundedString,
    BoundedWString,
    NamespacedType,
)

from pronk_ros.core.errors import PronkError


class UnknownTypeError(PronkError, LookupError):
    """A message type name that is malformed or not installed."""


class FieldPathError(PronkError, LookupError):
    """A field path (``a.b``) that does not name a field of the message type."""


class MessageValueError(PronkError, ValueError):
    """Values that cannot fill a message: unknown field, wrong type, out of range, bad YAML."""


_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_TYPE_NAME = re.compile(rf"({_NAME})/(?:(msg)/)?({_NAME})")

_FLOATS = frozenset({"float", "double", "long double"})
_INTEGER_BITS = {"int8": (True, 8), "int16": (True, 16), "int32": (True, 32),
                 "int64": (True, 64), "uint8": (False, 8), "uint16": (False, 16),
                 "uint32": (False, 32), "uint64": (False, 64), "short": (True, 16),
                 "long": (True, 32), "long long": (True, 64), "unsigned short": (False, 16),
                 "unsigned long": (False, 32), "unsigned long long": (False, 64),
                 "octet": (False, 8)}
_TIME = ("builtin_interfaces", "msg", "Time")
_HEADER = ("std_msgs", "msg", "Header")


# -- types by name ------------------------------------------------------------------------
def message_class(name: str) -> type:
    """The generated message class of ``pkg/msg/Type`` (or ``pkg/Type``).

    Raises UnknownTypeError naming what is wrong: the spelling, the package or the type.
    """
    package, type_name = _type_name_parts(name)
    try:
        module = importlib.import_module(f"{package}.msg")
    except ModuleNotFoundError:
        raise UnknownTypeError(f"unknown message type {name!r}: no message package "
                               f"{package!r} is installed") from None
    except ImportError as exc:
        raise UnknownTypeError(f"message package {package!r} cannot be loaded: {exc}") from None
    cls = getattr(module, type_name, None)
    if not (isinstance(cls, type) and hasattr(cls, "SLOT_TYPES")
            and hasattr(cls, "get_fields_and_field_types")):
        known = [n for n, v in vars(module).items()
                 if isinstance(v, type) and hasattr(v, "SLOT_TYPES")]
        close = difflib.get_close_matches(type_name, known, n=3)
        hint = f" (did you mean {', '.join(f'{package}/msg/{c}' for c in close)}?)" if close \
            else ""
        raise UnknownTypeError(f"unknown message type {name!r}: package {package!r} has no "
                               f"message {type_name!r}{hint}")
    return cls


def canonical_type_name(name: str) -> str:
    """``pkg/msg/Type`` for ``pkg/msg/Type`` or ``pkg/Type``, installed or not.

    Raises UnknownTypeError if ``name`` is not spelled as a message type.
    """
    package, type_name = _type_name_parts(name)
    return f"{package}/msg/{type_name}"


def _type_name_parts(name: str) -> tuple[str, str]:
    match = _TYPE_NAME.fullmatch(name.strip())
    if match is None:
        raise UnknownTypeError(f"invalid message type {name!r}: expected pkg/msg/Type")
    package, _, type_name = match.groups()
    return package, type_name


def message_type_name(message_type: type) -> str:
    """``pkg/msg/Type`` of a generated message class."""
    package = message_type.__module__.split(".", 1)[0]
    return f"{package}/msg/{message_type.__name__}"


def message_fields(message_type: type) -> tuple[tuple[str, AbstractType], ...]:
    """(field name, rosidl type) of every field, in definition order."""
    return tuple(zip(message_type.get_fields_and_field_types(), message_type.SLOT_TYPES,
                     strict=True))


def _nested_class(slot: NamespacedType) -> type:
    return message_class("/".join((*slot.namespaces, slot.name)))


def type_text(slot: AbstractType) -> str:
    """A rosidl type as ``get_fields_and_field_types()`` spells it (``sequence<double, 3>``)."""
    if isinstance(slot, BasicType):
        return slot.typename
    if isinstance(slot, NamespacedType):
        return "/".join((*slot.namespaces[:-1], slot.name))  # without the interface kind
    if isinstance(slot, AbstractGenericString):
        base = "wstring" if isinstance(slot, AbstractWString) else "string"
        bounded = isinstance(slot, (BoundedString, BoundedWString))
        return f"{base}<={slot.maximum_size}" if bounded else base
    if isinstance(slot, Array):
        return f"{type_text(slot.value_type)}[{slot.size}]"
    if isinstance(slot, BoundedSequence):
        return f"sequence<{type_text(slot.value_type)}, {slot.maximum_size}>"
    if isinstance(slot, AbstractNestedType):
        return f"sequence<{type_text(slot.value_type)}>"
    raise TypeError(f"unsupported rosidl type {slot!r}")


# -- message -> data ----------------------------------------------------------------------
@dataclass(frozen=True)
class DataOptions:
    """How to render values: ``no_arr``/``no_str`` replace arrays/strings by a placeholder."""

    no_arr: bool = False
    no_str: bool = False


def message_to_data(message: Any, options: DataOptions = DataOptions()) -> dict[str, Any]:
    """Plain data of a message: a dict in field order holding lists and scalars."""
    return {name: value_to_data(getattr(message, name), slot, options)
            for name, slot in message_fields(type(message))}


def value_to_data(value: Any, slot: AbstractType, options: DataOptions = DataOptions()) -> Any:
    """Plain data of one field value of rosidl type ``slot``."""
    if isinstance(slot, NamespacedType):
        return message_to_data(value, options)
    if isinstance(slot, AbstractNestedType):
        if options.no_arr:
            if isinstance(slot, Array):
                return f"<array type: {type_text(slot)}>"
            return f"<sequence type: {type_text(slot.value_type)}, length: {len(value)}>"
        return [value_to_data(item, slot.value_type, options) for item in value]
    if isinstance(slot, AbstractGenericString):
        return f"<string length: {len(value)}>" if options.no_str else str(value)
    if isinstance(value, bytes):  # octet
        return value[0]
    if hasattr(value, "item"):  # numpy scalar of a fixed-size array
        return value.item()
    return value


# -- data -> message ----------------------------------------------------------------------
def message_from_data(message_type: type, data: Mapping[str, Any] | None, *,
                      now_ns: int | None = None) -> Any:
    """A ``message_type`` message with the fields given in ``data``, the rest defaults.

    ``data`` maps field names to plain values (nested mappings for nested messages). As in
    ``ros2 topic pub``, a ``builtin_interfaces/Time`` field may be ``now`` and a
    ``std_msgs/Header`` field ``auto`` (stamp = ``now_ns``, a wall or ROS time in ns).
    Raises MessageValueError naming the field path and what was expected.
    """
    return _fill(message_type, data, "", now_ns)


def _fill(message_type: type, data: Any, where: str, now_ns: int | None) -> Any:
    message = message_type()
    if data is None:
        return message
    if not isinstance(data, Mapping):
        raise MessageValueError(f"{where or 'the message'}: expected a mapping of field names "
                                f"to values for {message_type_name(message_type)}, got "
                                f"{data!r}")
    fields = dict(message_fields(message_type))
    for name, value in data.items():
        path = f"{where}.{name}" if where else str(name)
        if name not in fields:
            raise MessageValueError(f"{message_type_name(message_type)} has no field "
                                    f"{path!r} (fields: {', '.join(fields)})")
        try:
            setattr(message, name, _converted(value, fields[name], path, now_ns))
        except (AssertionError, TypeError, ValueError) as exc:
            if isinstance(exc, MessageValueError):
                raise
            raise MessageValueError(f"field {path!r}: cannot take {value!r} as "
                                    f"{type_text(fields[name])}") from None
    return message


def _converted(value: Any, slot: AbstractType, path: str, now_ns: int | None) -> Any:
    if isinstance(slot, NamespacedType):
        key = (*slot.namespaces, slot.name)
        special = {_TIME: "now", _HEADER: "auto"}.get(key)
        if special is not None and value == special:
            if now_ns is None:
                raise MessageValueError(f"field {path!r}: {special!r} needs a clock")
            stamp = {"sec": now_ns // 1_000_000_000, "nanosec": now_ns % 1_000_000_000}
            value = stamp if key == _TIME else {"stamp": stamp}
        return _fill(_nested_class(slot), value, path, now_ns)
    if isinstance(slot, AbstractNestedType):
        if not isinstance(value, (list, tuple)):
            raise MessageValueError(f"field {path!r}: expected a list for {type_text(slot)}, "
                                    f"got {value!r}")
        if isinstance(slot, Array) and len(value) != slot.size:
            raise MessageValueError(f"field {path!r}: expected {slot.size} values for "
                                    f"{type_text(slot)}, got {len(value)}")
        if isinstance(slot, BoundedSequence) and len(value) > slot.maximum_size:
            raise MessageValueError(f"field {path!r}: at most {slot.maximum_size} values for "
                                    f"{type_text(slot)}, got {len(value)}")
        return [_converted(item, slot.value_type, f"{path}[{i}]", now_ns)
                for i, item in enumerate(value)]
    if isinstance(slot, AbstractGenericString):
        if not isinstance(value, str):
            raise MessageValueError(f"field {path!r}: expected a string, got {value!r} "
                                    "(quote it)")
        if isinstance(slot, (BoundedString, BoundedWString)) and len(value) > slot.maximum_size:
            raise MessageValueError(f"field {path!r}: at most {slot.maximum_size} characters, "
                                    f"got {len(value)}")
        return value
    assert isinstance(slot, BasicType)
    return _scalar(value, slot.typename, path)


def _scalar(value: Any, typename: str, path: str) -> Any:
    if typename == "boolean":
        if not isinstance(value, bool):
            raise MessageValueError(f"field {path!r}: expected true or false, got {value!r}")
        return value
    if typename in _FLOATS:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise MessageValueError(f"field {path!r}: expected a number ({typename}), got "
                                    f"{value!r}")
        return float(value)
    if typename in ("char", "wchar"):
        if not (isinstance(value, str) and len(value) == 1):
            raise MessageValueError(f"field {path!r}: expected one character, got {value!r}")
        return value
    signed, bits = _INTEGER_BITS[typename]
    low, high = (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2**bits - 1)
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise MessageValueError(f"field {path!r}: expected an integer in [{low}, {high}] "
                                f"({typename}), got {value!r}")
    return bytes([value]) if typename == "octet" else value


# -- field paths --------------------------------------------------------------------------
@dataclass(frozen=True)
class FieldPath:
    """A path ``a.b`` through nested message fields, checked against a message type."""

    text: str
    names: tuple[str, ...]
    slot: AbstractType  # rosidl type of the selected field

    def value(self, message: Any) -> Any:
        """The selected field's value in ``message`` (a message, list or scalar)."""
        for name in self.names:
            message = getattr(message, name)
        return message

    def data(self, message: Any, options: DataOptions = DataOptions()) -> Any:
        """Plain data of the selected field."""
        return value_to_data(self.value(message), self.slot, options)


def field_path(message_type: type, text: str) -> FieldPath:
    """Check ``text`` (``a.b``) against ``message_type``; FieldPathError says where it fails."""
    names = tuple(text.split("."))
    current: type | None = message_type
    slot: AbstractType | None = None
    for depth, name in enumerate(names):
        if current is None:
            prefix = ".".join(names[:depth])
            raise FieldPathError(f"field {text!r}: {prefix!r} is {type_text(slot)}, which has "
                                 "no fields")
        fields = dict(message_fields(current))
        if name not in fields:
            raise FieldPathError(f"field {text!r}: {message_type_name(current)} has no field "
                                 f"{name!r} (fields: {', '.join(fields)})")
        slot = fields[name]
        current = _nested_class(slot) if isinstance(slot, NamespacedType) else None
    assert slot is not None
    return FieldPath(text, names, slot)


# -- text ---------------------------------------------------------------------------------
def _has_yaml_breaks(data: Any) -> bool:
    """Whether a string in ``data`` holds a character YAML reads as a line break (NEL, LS, PS),
    which PyYAML writes unescaped when allowed to write Unicode."""
    if isinstance(data, str):
        return any(c in data for c in "\x85\u2028\u2029")
    if isinstance(data, dict):
        return any(_has_yaml_breaks(v) for v in data.values())
    if isinstance(data, list):
        return any(_has_yaml_breaks(v) for v in data)
    return False


def yaml_text(data: Any) -> str:
    """Block-style YAML of plain data in field order, as ``ros2 topic echo`` prints it."""
    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=False,
                          allow_unicode=not _has_yaml_breaks(data), width=math.inf)
    return text.removesuffix("...\n").rstrip("\n")


def parse_yaml_values(text: str) -> Mapping[str, Any] | None:
    """The mapping of field values in ``text`` (``'{stride: 3, height: 0.5}'``); None if empty."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        reason = " ".join(str(exc).split())
        mark = getattr(exc, "problem_mark", None)
        if getattr(exc, "problem", None) and mark is not None:
            reason = f"{exc.problem} (line {mark.line + 1}, column {mark.column + 1})"
        raise MessageValueError(f"invalid YAML {text!r}: {reason}") from None
    if data is not None and not isinstance(data, Mapping):
        raise MessageValueError(f"values must be a YAML mapping such as '{{field: value}}', "
                                f"got {text!r}")
    return data


def flattened(data: Any) -> Iterator[Any]:
    """The scalars of plain data in field order, lists expanded in place."""
    if isinstance(data, Mapping):
        for value in data.values():
            yield from flattened(value)
    elif isinstance(data, list):
        for value in data:
            yield from flattened(value)
    else:
        yield data


def csv_row(values: Sequence[Any]) -> str:
    """One CSV line (no line end) of the flattened scalars of ``values``."""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="").writerow(
        [scalar for value in values for scalar in flattened(value)])
    return buffer.getvalue()
