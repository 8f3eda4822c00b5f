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
    UnboundedSequence,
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
    """How to render values: ``no_arr``/``no_str`` replace arrays/strings by a placeholder;
    ``truncate_length`` cuts longer arrays, sequences and strings to that many items followed
    by '...' (ros2 topic echo's --truncate-length)."""

    no_arr: bool = False
    no_str: bool = False
    truncate_length: int | None = None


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
        cut = options.truncate_length
        items = [value_to_data(item, slot.value_type, options) for item in value[:cut]]
        return items + ["..."] if cut is not None and len(value) > cut else items
    if isinstance(slot, AbstractGenericString):
        if options.no_str:
            return f"<string length: {len(value)}>"
        cut = options.truncate_length
        return str(value) if cut is None or len(value) <= cut else f"{value[:cut]}..."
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
#: One step of a field path: a field name, an index into an array or sequence, or a slice.
Step = str | int | slice

_PATH_STEP = re.compile(rf"\.({_NAME})|\[(-?\d+)\]|\[(-?\d*):(-?\d*)(?::(-?\d*))?\]")


class FieldIndexError(PronkError, IndexError):
    """An index past the end of a message's sequence (``leg_length[3]`` of a 1-leg body)."""


@dataclass(frozen=True)
class FieldPath:
    """A path (``a.b``, ``a[0]``, ``a[-1]``, ``a[0:2]``, ``a.b[1].c``) checked against a type.

    Indices and slices follow Python: negative indices count from the end, slice bounds are
    clipped to the length. A slice ends the path.
    """

    text: str
    steps: tuple[Step, ...]
    slot: AbstractType  # rosidl type of the selected value (a slice's is a sequence)

    def value(self, message: Any) -> Any:
        """The selected value in ``message``; FieldIndexError if a sequence is too short."""
        for depth, step in enumerate(self.steps):
            if isinstance(step, str):
                message = getattr(message, step)
            elif isinstance(step, int) and not -len(message) <= step < len(message):
                raise FieldIndexError(f"field {self.text!r}: index {step} is out of range: "
                                      f"{_spelled(self.steps[:depth])!r} has "
                                      f"{_counted(len(message))}")
            else:
                message = message[step]
        return message

    def data(self, message: Any, options: DataOptions = DataOptions()) -> Any:
        """Plain data of the selected value."""
        return value_to_data(self.value(message), self.slot, options)


def field_path_steps(text: str) -> tuple[Step, ...]:
    """The steps of ``text`` (``a.b[1].c``, ``a[-1]``, ``a[0:2]``); FieldPathError if malformed."""
    steps: list[Step] = []
    position = 0
    while position < len(text):
        # The first step is a bare name: match it as if it followed a dot.
        match = _PATH_STEP.match(f".{text}" if position == 0 else text, position)
        if match is None or (position == 0 and match.group(1) is None):
            expected = "a field name" if position == 0 else ".name, [index] or [start:stop]"
            number = re.match(r"\.(-?\d+)", text[position:])
            hint = f"; an index is written [{number.group(1)}]" if number else ""
            raise FieldPathError(f"field {text!r}: expected {expected} at character "
                                 f"{position + 1} ({text[position:]!r}{hint})")
        name, index, *bounds = match.groups()
        if name is not None:
            steps.append(name)
        elif index is not None:
            steps.append(int(index))
        else:
            start, stop, step = (int(b) if b else None for b in bounds)
            if step == 0:
                raise FieldPathError(f"field {text!r}: a slice step cannot be zero")
            steps.append(slice(start, stop, step))
        position = match.end() - 1 if position == 0 else match.end()
    if not steps:
        raise FieldPathError("field '': expected a field name")
    return tuple(steps)


def field_path(message_type: type, text: str) -> FieldPath:
    """Check ``text`` against ``message_type``; FieldPathError says where it fails.

    An index is checked against a fixed array's size and a bounded sequence's maximum here,
    against an unbounded sequence's length only in each message (``FieldPath.value``).
    """
    steps = field_path_steps(text)
    current: type | None = message_type
    slot: AbstractType | None = None
    for depth, step in enumerate(steps):
        prefix = _spelled(steps[:depth])
        if depth and isinstance(steps[depth - 1], slice):
            raise FieldPathError(f"field {text!r}: a slice ends the path ({prefix!r} selects "
                                 "several values)")
        if isinstance(step, str):
            if current is None:
                hint = f" (index it: {prefix}[0])" if isinstance(slot, AbstractNestedType) \
                    else ""
                raise FieldPathError(f"field {text!r}: {prefix!r} is {type_text(slot)}, which "
                                     f"has no fields{hint}")
            fields = dict(message_fields(current))
            if step not in fields:
                raise FieldPathError(f"field {text!r}: {message_type_name(current)} has no "
                                     f"field {step!r} (fields: {', '.join(fields)})")
            slot = fields[step]
        else:
            if not isinstance(slot, AbstractNestedType):
                raise FieldPathError(f"field {text!r}: {prefix!r} is {type_text(slot)}, not an "
                                     "array or sequence, so it cannot be indexed")
            if isinstance(step, int):
                _check_static_index(text, prefix, slot, step)
                slot = slot.value_type
            else:
                slot = UnboundedSequence(slot.value_type)
        current = _nested_class(slot) if isinstance(slot, NamespacedType) else None
    assert slot is not None
    return FieldPath(text, steps, slot)


def _check_static_index(text: str, prefix: str, slot: AbstractNestedType, index: int) -> None:
    """FieldPathError if ``index`` can never be in range of a fixed or bounded ``slot``."""
    if isinstance(slot, Array) and not -slot.size <= index < slot.size:
        raise FieldPathError(f"field {text!r}: index {index} is out of range: {prefix!r} is "
                             f"{type_text(slot)} (indices {-slot.size} to {slot.size - 1})")
    if isinstance(slot, BoundedSequence) and not -slot.maximum_size <= index \
            < slot.maximum_size:
        raise FieldPathError(f"field {text!r}: index {index} is out of range: {prefix!r} is "
                             f"{type_text(slot)}, which holds at most "
                             f"{_counted(slot.maximum_size)}")


def _spelled(steps: Sequence[Step]) -> str:
    """A path as text: ``a.b[1].c``, ``a[0:2]``."""
    text = ""
    for step in steps:
        if isinstance(step, str):
            text += f".{step}" if text else step
        elif isinstance(step, int):
            text += f"[{step}]"
        else:
            bounds = ["" if b is None else str(b) for b in (step.start, step.stop)]
            text += f"[{':'.join(bounds)}{'' if step.step is None else f':{step.step}'}]"
    return text


def _counted(n: int) -> str:
    return f"{n} value" if n == 1 else f"{n} values"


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
    return text.removesuffix("\n...\n").rstrip("\n")  # a bare scalar's document end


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
