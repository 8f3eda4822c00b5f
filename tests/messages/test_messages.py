"""pronk_msgs: every message survives CDR serialization with every field intact."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time
from pronk_msgs import msg as pronk_msg
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header

MSG_DIR = Path(__file__).resolve().parents[2] / "msgs_schema" / "msg"
MESSAGE_TYPES = sorted(path.stem for path in MSG_DIR.glob("*.msg"))


def distinctive_value(field_type: str, index: int) -> object:
    """A value for ``field_type`` that differs from the default and between fields."""
    scalar = {
        "double": 0.125 * (index + 3) - 1.0 / 3.0,
        "uint32": 4_000_000_000 - index,
        "uint8": 3 + index,
        "int8": -1 - index,
        "boolean": True,
        "string": f"field {index} \u00e9",
    }
    if field_type in scalar:
        return scalar[field_type]
    if field_type.startswith("sequence<"):
        inner = field_type[len("sequence<"):-1]
        return [distinctive_value(inner, index + k) for k in range(3)]
    if field_type == "builtin_interfaces/Time":
        return Time(sec=1234 + index, nanosec=567_890_123)
    if field_type == "pronk_msgs/GaitEvent":
        return pronk_msg.GaitEvent(kind=pronk_msg.GaitEvent.FALL, stride=index, leg=-1,
                                   detail=f"event {index}")
    if field_type == "std_msgs/Header":
        return Header(stamp=Time(sec=1234 + index, nanosec=567_890_123), frame_id="world")
    raise AssertionError(f"no test value for field type {field_type}")


def test_message_set_is_complete() -> None:
    assert MESSAGE_TYPES == ["ApexState", "BodyState", "BodyStateBatch", "GaitEvent",
                             "GaitEventBatch", "LegCommand", "StiffnessEstimate"]


@pytest.mark.parametrize("type_name", MESSAGE_TYPES)
def test_round_trip_keeps_every_field(type_name: str) -> None:
    cls = getattr(pronk_msg, type_name)
    message = cls()
    fields = cls.get_fields_and_field_types()
    for index, (name, field_type) in enumerate(fields.items()):
        value = distinctive_value(field_type, index)
        setattr(message, name, value)
        assert getattr(message, name) != getattr(cls(), name), f"{name} kept its default"
    restored = deserialize_message(serialize_message(message), cls)
    assert restored == message
    for name, field_type in fields.items():
        got, want = getattr(restored, name), getattr(message, name)
        assert list(got) == list(want) if field_type.startswith("sequence<") else got == want


@pytest.mark.parametrize("type_name", MESSAGE_TYPES)
def test_every_field_is_documented(type_name: str) -> None:
    """Each field line carries a comment (units in brackets for physical quantities)."""
    for line in (MSG_DIR / f"{type_name}.msg").read_text().splitlines():
        code = line.split("#", 1)[0].strip()
        if not code or "=" in code:  # blank, comment-only, or a constant
            continue
        assert "#" in line, f"{type_name}: field '{code}' has no comment"
        if re.match(r"float64(\[\])? ", code):
            assert re.search(r"\[[^\]]+\]", line.split("#", 1)[1]), \
                f"{type_name}: float field '{code}' states no unit"
