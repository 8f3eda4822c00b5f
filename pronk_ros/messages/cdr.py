"""Serialized CDR written directly, for the messages a lockstep stride publishes in bulk.

Building a message of rclpy objects and having rclpy convert and serialize it costs more than
writing its bytes (a stride's GaitEventBatch of ten nested events, its BodyStateBatch of
eleven arrays); the simulator publishes these bytes raw, and the nodes read the stride
messages they take the same way (`decoder`). `CdrWriter` writes what rmw's
serializer writes: XCDR1 little endian (the encapsulation header 00 01 00 00), each primitive
aligned to its size counted from the end of that header, a string as its length with the NUL
then its bytes and the NUL, a sequence as its length then its elements (aligned to the element
only when it has some). Tests read the bytes back with rclpy's deserializer.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Callable
from types import SimpleNamespace

import numpy as np
import numpy.typing as npt

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


class CdrWriter:
    """Appends fields, in declaration order, to one serialized message."""

    def __init__(self) -> None:
        self.data = bytearray(ENCAPSULATION)

    def align(self, size: int) -> None:
        self.data += bytes(-(len(self.data) - len(ENCAPSULATION)) % size)

    def u32(self, value: int) -> None:
        self.align(4)
        self.data += _U32.pack(value)

    def stamp(self, sec: int, nanosec: int) -> None:
        """A builtin_interfaces/Time."""
        self.align(4)
        self.data += _STAMP.pack(sec, nanosec)

    def byte(self, value: int) -> None:
        """A uint8, int8 (two's complement) or bool."""
        self.data.append(value & 0xFF)

    def string(self, text: str) -> None:
        encoded = text.encode() + b"\x00"
        self.u32(len(encoded))
        self.data += encoded

    def stamps(self, sec: npt.NDArray[np.int64], nanosec: npt.NDArray[np.int64]) -> None:
        """A builtin_interfaces/Time[]."""
        self.u32(len(sec))
        if len(sec):
            pairs = np.empty((len(sec), 2), dtype="<u4")
            pairs[:, 0], pairs[:, 1] = sec, nanosec
            self.data += pairs.tobytes()

    def doubles(self, values: npt.ArrayLike) -> None:
        """A float64[] (of the array's values in C order)."""
        array = np.ascontiguousarray(values, dtype="<f8").reshape(-1)
        self.u32(len(array))
        if len(array):
            self.align(8)
            self.data += array.tobytes()

    def octets(self, values: npt.ArrayLike) -> None:
        """A uint8[] or bool[] (of the array's values in C order)."""
        array = np.ascontiguousarray(values).reshape(-1).astype(np.uint8)
        self.u32(len(array))
        self.data += array.tobytes()


def stamp_parts(seconds: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.int64],
                                                           npt.NDArray[np.int64]]:
    """(sec, nanosec) of each simulated time [s], as `conversions.time_msg` rounds them."""
    nanoseconds = np.maximum(np.rint(np.asarray(seconds, dtype=float) * 1e9), 0.0)
    whole = nanoseconds.astype(np.int64)
    return whole // 1_000_000_000, whole % 1_000_000_000


class Decoded(SimpleNamespace):
    """A message's fields read from its CDR (`decoder`): attributes named and valued as on the
    rclpy message, a header's stamp a builtin_interfaces/Time, a float64[] a tuple."""


_PRIMITIVES = {"boolean": "?", "octet": "B", "uint8": "B", "int8": "b", "uint32": "I",
               "int32": "i", "double": "d", "float64": "d"}
_SIZES = {"?": 1, "B": 1, "b": 1, "I": 4, "i": 4, "d": 8}
_STRING, _DOUBLES = "string", "sequence<double>"
_HEADER = "std_msgs/Header"


def _layout(kinds: list[str]) -> list[tuple[str, ...]] | None:
    """The fields as steps: runs of primitives (their codes), strings, float64[]; a header is
    a run (sec, nanosec) and a string. None if a kind is not one of those."""
    steps: list[tuple[str, ...]] = []
    run: list[str] = []
    for kind in kinds:
        if kind in _PRIMITIVES:
            run.append(_PRIMITIVES[kind])
            continue
        if kind == _HEADER:
            steps += [tuple(run)] if run else []
            steps += [("i", "I"), (_STRING,)]
        elif kind in (_STRING, _DOUBLES):
            steps += [tuple(run)] if run else []
            steps.append((kind,))
        else:
            return None
        run = []
    return steps + ([tuple(run)] if run else [])


@functools.cache
def _run_struct(order: str, codes: tuple[str, ...], start: int) -> struct.Struct:
    """One struct for a run of primitives beginning ``start`` bytes (mod 8) after the
    encapsulation header, with CDR's padding before each."""
    layout, at = order, start
    for code in codes:
        pad = -at % _SIZES[code]
        layout += "x" * pad + code
        at += pad + _SIZES[code]
    return struct.Struct(layout)


def _read(data: bytes, steps: list[tuple[str, ...]]) -> list[object]:
    """The values of ``steps`` (`_layout`) in ``data``, flat in field order."""
    if len(data) < len(ENCAPSULATION) or data[0] != 0 or data[1] not in (0, 1):
        raise ValueError("not a CDR encapsulation")
    order = "<" if data[1] else ">"
    offset, head = len(ENCAPSULATION), len(ENCAPSULATION)
    values: list[object] = []
    for step in steps:
        if step[0] in (_STRING, _DOUBLES):
            offset += -(offset - head) % 4
            (count,) = struct.unpack_from(order + "I", data, offset)
            offset += 4
            if step[0] == _STRING:
                end = offset + count
                if count < 1 or end > len(data) or data[end - 1] != 0:
                    raise ValueError("a string without its terminating NUL")
                values.append(bytes(data[offset:end - 1]).decode())
                offset = end
            elif count:
                offset += -(offset - head) % 8
                values.append(struct.unpack_from(f"{order}{count}d", data, offset))
                offset += 8 * count
            else:
                values.append(())
            continue
        layout = _run_struct(order, step, (offset - head) % 8)
        values += layout.unpack_from(data, offset)
        offset += layout.size
    return values


@functools.cache
def decoder(message_type: type) -> Callable[[bytes], Decoded] | None:
    """A reader of ``message_type``'s serialized CDR straight into a `Decoded` (no rclpy message
    built: rclpy's deserializer and the message's checked setters cost ~20 us a stride
    message); None if a field is of a kind it does not read (then use rclpy's). Raises
    ValueError or struct.error on bytes that are not such a message."""
    from builtin_interfaces.msg import Time

    fields = message_type.get_fields_and_field_types()
    steps = _layout(list(fields.values()))
    if steps is None:
        return None
    kinds = list(fields.items())

    def decode(data: bytes) -> Decoded:
        values = iter(_read(data, steps))
        out = {}
        for name, kind in kinds:
            if kind == _HEADER:
                stamp = Time(sec=next(values), nanosec=next(values))
                out[name] = Decoded(stamp=stamp, frame_id=next(values))
            else:
                out[name] = next(values)
        return Decoded(**out)
    return decode
