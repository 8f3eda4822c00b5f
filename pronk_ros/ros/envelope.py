"""The envelope of a stride message, read from its serialized CDR without decoding the message.

ApexState, LegCommand and StiffnessEstimate all begin with ``std_msgs/Header header, uint32
stride, uint32 run_id``. A node subscribes to them raw and reads this envelope first (a few
microseconds), so a message of another run is rejected before rclpy builds it; only a message
that may be the node's next one is decoded (`screened_subscription`), straight from its CDR
into the message's fields (`messages.cdr.decoder`: a third to a half of rclpy's cost). That is
what keeps a flood of hostile messages from starving the loop.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Callable
from typing import NamedTuple

from builtin_interfaces.msg import Time
from pronk_msgs.msg import ApexState
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription

from pronk_ros.core.errors import PronkError
from pronk_ros.core.exchange import ApexSample
from pronk_ros.messages.cdr import decoder
from pronk_ros.messages.conversions import apex_from_msg
from pronk_ros.ros import topics
from pronk_ros.ros.diagnostics import NodeDiagnostics
from pronk_ros.ros.run_identity import RunFollower

_ENCAPSULATION = 4  # bytes: the CDR encapsulation header (its second byte: 1 little endian)
_HEAD = {0: struct.Struct(">iII"), 1: struct.Struct("<iII")}  # sec, nanosec, frame_id length
_IDS = {0: struct.Struct(">II"), 1: struct.Struct("<II")}  # stride, run_id


class Stamp(NamedTuple):
    """A header stamp (reads like builtin_interfaces/Time: ``sec``, ``nanosec``)."""

    sec: int
    nanosec: int


class Envelope(NamedTuple):
    stamp: Stamp
    stride: int
    run_id: int


def envelope(raw: bytes) -> Envelope | None:
    """The header stamp, stride and run identity of a serialized stride message; None if the
    bytes are too short or not CDR (such a message is rejected as malformed)."""
    try:
        order = raw[1] & 1
        sec, nanosec, length = _HEAD[order].unpack_from(raw, _ENCAPSULATION)
        offset = _ENCAPSULATION + 12 + length
        offset += -(offset - _ENCAPSULATION) % 4  # uint32 alignment, from the data's start
        stride, run_id = _IDS[order].unpack_from(raw, offset)
    except (IndexError, struct.error):
        return None
    return Envelope(Stamp(sec, nanosec), stride, run_id)


def screened_subscription(node: Node, message_type: type, topic: str, callback: Callable,
                          qos: QoSProfile, screen: Callable[[Envelope], str | None],
                          reject: Callable[[str], None], **options) -> Subscription:
    """Subscribe ``callback`` to ``topic`` raw: each message's envelope is screened first
    (``screen`` returns why the message is not for this node, or None), only a message that
    passes is decoded and given to ``callback``; ``reject`` gets the others' one-line reason
    (a node counts it in its diagnostics, which rate-limit the warning)."""
    name = message_type.__name__
    decode = decoder(message_type) or functools.partial(deserialize_message,
                                                        message_type=message_type)

    def take(raw: bytes) -> None:
        head = envelope(raw)
        problem = f"not a serialized {name}" if head is None else screen(head)
        if problem is None:
            try:
                message = decode(raw)
            except Exception as exc:  # noqa: BLE001  (rclpy's RCLError and TypeError alike)
                problem = f"not a {name}: {exc}"
        if problem is not None:
            stride = "?" if head is None else head.stride
            reject(f"rejected {name} {stride}: {problem}")
            return
        callback(message)

    return node.create_subscription(message_type, topic, take, qos, raw=True, **options)


def apex_subscription(node: Node, run: RunFollower, diagnostics: NodeDiagnostics,
                      callback: Callable[[ApexSample, Time, bool], None]) -> Subscription:
    """The ApexState subscription of a node that follows a run (the controller, the adapter):
    an apex of another run is rejected undecoded, a decoded one must be valid and the next of
    its run (`RunFollower.admit_apex`); every rejection is counted as ``rejected_apex``.
    ``callback`` gets the admitted apex, its stamp and whether it began another run."""

    def on_apex(message: ApexState) -> None:
        try:
            sample = apex_from_msg(message)
        except PronkError as exc:
            diagnostics.count("rejected_apex", f"rejected ApexState {message.stride}: {exc}")
            return
        stamp = message.header.stamp
        followed = run.run_id
        if problem := run.admit_apex(message.run_id, sample.stride, stamp):
            diagnostics.count("rejected_apex", f"rejected ApexState {message.stride}: "
                              f"{problem}")
            return
        callback(sample, stamp, message.run_id != followed)

    return screened_subscription(
        node, ApexState, topics.APEX, on_apex, topics.GAIT_QOS,
        lambda m: run.foreign(m.run_id, m.stride),
        lambda problem: diagnostics.count("rejected_apex", problem))
