"""The robot for RViz and Foxglove: MarkerArray and TF messages of `RobotPoses` instants.

Frames follow REP 103: ``world`` has x forward (the plane's y), y to the left and z up; ``body``
sits at the COM, pitched nose-up by alpha (a rotation by -alpha about y); ``hip_<i>`` is fixed
on the body axis at the hip offset d_i. Every marker is drawn in ``world``: the body box, each
leg as a line from hip to toe (its current length), each toe as a sphere coloured by its
`ToeState`, the ground line under the robot, and an arrow per toe along its ground force
(``FORCE_SCALE`` metres per newton; action DELETE while the toe is in the air).

Building rclpy message objects costs milliseconds per MarkerArray, more than a lockstep stride,
so each message is built and serialized once with a distinct sentinel in every field that
changes (`SerializedTemplate`); the instants of a stride are then the template's CDR bytes with
their values written over the sentinels, all at once, and are published raw.

`encode` gives one MarkerArray and one TFMessage per instant (a realtime run's robot view);
`encode_stride` gives the whole stride in one of each (a lockstep run's): a TFMessage with every
instant's ``world -> body`` transform (tf2 buffers each at its own stamp) and a MarkerArray with
every instant's markers in time order under the same namespaces and ids, so a live viewer, which
replaces a marker by (ns, id), shows the stride's last instant, and a reader that splits the
array at each body marker (`pronk bag animate`) gets every instant.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import numpy.typing as npt
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion, TransformStamped, Vector3
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import ColorRGBA, Header
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from pronk_ros.core.robot_geometry import (
    BODY,
    FORCES,
    GROUND,
    LEGS,
    TOES,
    RobotPoses,
    ToeState,
    pitch_from_quaternion,
)
from pronk_ros.messages.conversions import FRAME_ID

BODY_FRAME = "body"
BODY_SIZE = (0.5, 0.25, 0.1)  # m: length, width, height of the drawn body (the plant's L, H)
FORCE_SCALE = 1e-3  # m/N: ground-force arrow length per newton
GROUND_HALF_LENGTH = 1.0  # m: the ground line reaches this far behind and ahead of the COM
LINE_WIDTH = 0.01  # m
TOE_DIAMETER = 0.03  # m
#: Toe colours (RGBA) by state: grey in flight, green holding, red beyond the friction cone.
TOE_COLOURS: dict[ToeState, tuple[float, float, float, float]] = {
    ToeState.FLIGHT: (0.6, 0.6, 0.6, 1.0), ToeState.STANCE: (0.1, 0.7, 0.2, 1.0),
    ToeState.SLIP: (0.9, 0.1, 0.1, 1.0)}
BODY_COLOUR = (0.2, 0.35, 0.8, 0.9)
LEG_COLOUR = (0.1, 0.1, 0.1, 1.0)
GROUND_COLOUR = (0.45, 0.3, 0.15, 1.0)
FORCE_COLOUR = (0.95, 0.55, 0.0, 1.0)
_TOE_RGB = np.array([TOE_COLOURS[state][:3] for state in sorted(TOE_COLOURS)])  # by code


def hip_frame(leg: int) -> str:
    return f"hip_{leg}"


def pitch_quaternion(pitch: float) -> Quaternion:
    """Nose-up pitch alpha [rad] as the rotation by -alpha about the world y axis."""
    return Quaternion(x=0.0, y=-math.sin(0.5 * pitch), z=0.0, w=math.cos(0.5 * pitch))


def pitch_of(quaternion: Quaternion) -> float:
    """The nose-up pitch [rad] of a rotation about the y axis."""
    return pitch_from_quaternion(quaternion.y, quaternion.w)


CDR_START = 4  # bytes: the encapsulation header before a serialized message's fields


class SerializedTemplate:
    """A message serialized once; the fields given sentinels are written anew per instance.

    ``add(kind)`` hands out a sentinel of the struct code ``kind`` ("d" float64, "f" float32,
    "i" int32, "I" uint32) to put into a field of the message; `compile(message)` serializes
    it and finds each sentinel exactly once in the bytes; `pack(values)`, with one row of
    values per instance in the order of the ``add`` calls, gives each instance's CDR bytes.
    `repeated(message, copies)` is the template of a message holding the sentinel fields
    ``copies`` times in a sequence (each sentinel found exactly that often, in order): a row
    of its values is copy 0's slots, then copy 1's, ...
    """

    _BASES = {"d": 7.0e12, "f": 3.0e6, "i": 0x3A5E0000, "I": 0x3B6F0000}
    _DTYPES = {"d": np.dtype("<f8"), "f": np.dtype("<f4"), "i": np.dtype("<i4"),
               "I": np.dtype("<u4")}

    def __init__(self) -> None:
        self.slots: list[tuple[str, float | int]] = []
        self._counts = dict.fromkeys(self._BASES, 0)

    def add(self, kind: str) -> float | int:
        self._counts[kind] += 1
        sentinel = self._BASES[kind] + self._counts[kind]
        self.slots.append((kind, sentinel))
        return sentinel

    def repeated(self, message: object, copies: int) -> SerializedTemplate:
        template = SerializedTemplate()
        template.slots = self.slots
        template.compile(message, copies)
        return template

    def compile(self, message: object, copies: int = 1, data: bytes | None = None) -> None:
        """``data``: the message serialized (by default, serialized here)."""
        data = serialize_message(message) if data is None else data
        # CDR aligns every field to its size, counted from the end of the 4-byte encapsulation
        # header: a field holding a sentinel is a word of that size at an aligned position.
        words = {size: np.frombuffer(data, dtype=f"<u{size}", offset=CDR_START,
                                     count=(len(data) - CDR_START) // size) for size in (4, 8)}
        found = []  # per slot: the offsets of its copies, in order
        for index, (kind, sentinel) in enumerate(self.slots):
            size = self._DTYPES[kind].itemsize
            pattern = np.frombuffer(struct.pack("<" + kind, sentinel), dtype=f"<u{size}")[0]
            offsets = np.flatnonzero(words[size] == pattern) * size + CDR_START
            if len(offsets) > copies:
                # CDR's padding bytes are not initialised: a stale copy of a sentinel (from an
                # earlier message's buffer) can sit in an aligned word of them. A field is
                # where overwriting the word changes the message.
                offsets = np.array([o for o in offsets
                                    if _holds_a_field(data, int(o), size, message)], dtype=int)
            if len(offsets) != copies:
                raise RuntimeError(f"sentinel {sentinel} of slot {index} is found "
                                   f"{len(offsets)} times, not {copies}, in the "
                                   f"serialized {type(message).__name__}")
            found.append(offsets.tolist())
        kinds = [kind for _ in range(copies) for kind, _ in self.slots]
        offsets = [found[j][k] for k in range(copies) for j in range(len(self.slots))]
        self._data = np.frombuffer(data, dtype=np.uint8)
        # Per kind: the slots' columns and the aligned words (of its size, counted from
        # CDR_START) they are written to.
        self._kinds = []
        for kind, dtype in self._DTYPES.items():
            columns = [i for i, k in enumerate(kinds) if k == kind]
            if columns:
                words = (np.array([offsets[i] for i in columns]) - CDR_START) // dtype.itemsize
                self._kinds.append((dtype, np.array(columns), words))

    def pack(self, values: npt.NDArray[np.float64]) -> list[bytes]:
        rows = len(values)
        out = np.tile(self._data, (rows, 1))
        fields = out[:, CDR_START:]
        for dtype, columns, words in self._kinds:
            whole = fields.shape[1] // dtype.itemsize * dtype.itemsize
            fields[:, :whole].view(dtype)[:, words] = values[:, columns]  # cast as astype
        return [row.tobytes() for row in out]


def _holds_a_field(data: bytes, offset: int, size: int, message: object) -> bool:
    probe = bytearray(data)
    probe[offset:offset + size] = bytes(size)
    return deserialize_message(bytes(probe), type(message)) != message


def _stamped(template: SerializedTemplate, header: Header) -> None:
    header.stamp = Time(sec=template.add("i"), nanosec=template.add("I"))


def _point(template: SerializedTemplate) -> Point:
    return Point(x=template.add("d"), y=0.0, z=template.add("d"))


def _colour(rgba: tuple[float, float, float, float]) -> ColorRGBA:
    return ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


class RobotMessages:
    """Serialized /pronk/robot_markers and /tf messages of a robot with ``legs`` legs."""

    def __init__(self, legs: int) -> None:
        self.legs = legs
        self._markers = SerializedTemplate()
        self._marker_list = self._instant_markers(self._markers, legs)
        self._markers.compile(MarkerArray(markers=self._marker_list))
        self._transform = SerializedTemplate()
        self._transform_message = self._instant_transform(self._transform)
        self._transform.compile(TFMessage(transforms=[self._transform_message]))
        #: Templates of a stride's messages, by the number of instants they hold.
        self._stride_templates: dict[int, tuple[SerializedTemplate, SerializedTemplate]] = {}

    @staticmethod
    def _marker(template: SerializedTemplate, ns: str, marker_id: int, kind: int,
                rgba: tuple[float, float, float, float] | None,
                scale: tuple[float, float, float]) -> Marker:
        marker = Marker(ns=ns, id=marker_id, type=kind, action=Marker.ADD)
        marker.header.frame_id = FRAME_ID
        _stamped(template, marker.header)
        marker.scale = Vector3(x=scale[0], y=scale[1], z=scale[2])
        marker.pose.orientation.w = 1.0
        if rgba is not None:
            marker.color = _colour(rgba)
        return marker

    def _instant_markers(self, t: SerializedTemplate, legs: int) -> list[Marker]:
        body = self._marker(t, BODY, 0, Marker.CUBE, BODY_COLOUR, BODY_SIZE)
        body.pose.position = _point(t)
        body.pose.orientation = Quaternion(x=0.0, y=t.add("d"), z=0.0, w=t.add("d"))
        ground = self._marker(t, GROUND, 0, Marker.LINE_STRIP, GROUND_COLOUR,
                              (LINE_WIDTH, 0.0, 0.0))
        ground.points = [Point(x=t.add("d")), Point(x=t.add("d"))]
        markers = [body, ground]
        for leg in range(legs):
            line = self._marker(t, LEGS, leg, Marker.LINE_STRIP, LEG_COLOUR,
                                (LINE_WIDTH, 0.0, 0.0))
            line.points = [_point(t), _point(t)]
            toe = self._marker(t, TOES, leg, Marker.SPHERE, None, (TOE_DIAMETER,) * 3)
            toe.pose.position = _point(t)
            toe.color = ColorRGBA(r=t.add("f"), g=t.add("f"), b=t.add("f"), a=1.0)
            arrow = self._marker(t, FORCES, leg, Marker.ARROW, FORCE_COLOUR,
                                 (LINE_WIDTH, 2 * LINE_WIDTH, 2 * LINE_WIDTH))
            arrow.action = t.add("i")
            arrow.points = [_point(t), _point(t)]
            markers += [line, toe, arrow]
        return markers

    @staticmethod
    def _instant_transform(t: SerializedTemplate) -> TransformStamped:
        transform = TransformStamped(child_frame_id=BODY_FRAME)
        transform.header.frame_id = FRAME_ID
        _stamped(t, transform.header)
        transform.transform.translation = Vector3(x=t.add("d"), y=0.0, z=t.add("d"))
        transform.transform.rotation = Quaternion(x=0.0, y=t.add("d"), z=0.0, w=t.add("d"))
        return transform

    def encode(self, poses: RobotPoses) -> tuple[list[bytes], list[bytes]]:
        """The serialized MarkerArray and TFMessage (``world -> body``) of every instant of
        ``poses``, stamped with its time."""
        markers, transforms = self._values(poses)
        return self._markers.pack(markers), self._transform.pack(transforms)

    def encode_stride(self, poses: RobotPoses) -> tuple[bytes, bytes]:
        """One serialized MarkerArray and one TFMessage holding every instant of ``poses``
        in time order (a stride of a lockstep run; see the module's docstring)."""
        n = len(poses)
        if n not in self._stride_templates:
            self._stride_templates[n] = (
                self._markers.repeated(MarkerArray(markers=self._marker_list * n), n),
                self._transform.repeated(TFMessage(transforms=[self._transform_message] * n),
                                         n))
        marker_template, transform_template = self._stride_templates[n]
        markers, transforms = self._values(poses)
        return (marker_template.pack(markers.reshape(1, -1))[0],
                transform_template.pack(transforms.reshape(1, -1))[0])

    def _values(self, poses: RobotPoses) -> tuple[npt.NDArray[np.float64],
                                                  npt.NDArray[np.float64]]:
        """The markers' and the transform's slot values, one row per instant."""
        n = len(poses)
        nanoseconds = np.maximum(np.rint(poses.time * 1e9), 0.0)
        head = np.stack([np.floor(nanoseconds / 1e9), np.mod(nanoseconds, 1e9)], axis=1)
        y, z, pitch = poses.body.T
        body = np.column_stack([head, y, z, -np.sin(0.5 * pitch), np.cos(0.5 * pitch)])
        ground = np.column_stack([head, y - GROUND_HALF_LENGTH, y + GROUND_HALF_LENGTH])
        state = poses.toe_state
        legs = np.broadcast_to(head[:, None, :], (n, self.legs, 2))
        action = np.where(state == ToeState.FLIGHT, Marker.DELETE, Marker.ADD)[:, :, None]
        tips = poses.toes + FORCE_SCALE * poses.ground_force
        # Per leg: its line (hip to toe), its toe (coloured by state), its force arrow.
        per_leg = np.concatenate([legs, poses.hips, poses.toes, legs, poses.toes,
                                  _TOE_RGB[state], legs, action, poses.toes, tips], axis=2)
        matrix = np.concatenate([body, ground, per_leg.reshape(n, -1)], axis=1)
        return matrix, matrix[:, :body.shape[1]]


def hip_transforms(hip_offsets: npt.NDArray[np.float64], stamp: Time) -> TFMessage:
    """The static ``body -> hip_<i>`` transforms (hips on the body axis, x forward)."""
    transforms = []
    for leg, offset in enumerate(np.asarray(hip_offsets, dtype=float).tolist()):
        transform = TransformStamped(header=Header(stamp=stamp, frame_id=BODY_FRAME),
                                     child_frame_id=hip_frame(leg))
        transform.transform.translation.x = offset
        transform.transform.rotation.w = 1.0
        transforms.append(transform)
    return TFMessage(transforms=transforms)
