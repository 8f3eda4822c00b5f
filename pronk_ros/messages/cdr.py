"""Serialized CDR written directly, for the messages a lockstep stride publishes in bulk.

Building a message of rclpy objects and having rclpy convert and serialize it costs more than
writing its bytes (a stride's GaitEventBatch of ten nested events, its BodyStateBatch of
eleven arrays); the simulator publishes these bytes raw. `CdrWriter` writes what rmw's
serializer writes: XCDR1 little endian (the encapsulation header 00 01 00 00), each primitive
aligned to its size counted from the end of that header, a string as its length with the NUL
then its bytes and the NUL, a sequence as its length then its elements (aligned to the element
only when it has some). Tests read the bytes back with rclpy's deserializer.
"""

from __future__ import annotations

import struct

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
