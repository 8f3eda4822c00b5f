"""Offered QoS profiles: rclpy conversion, rosbag2's YAML spelling, and rosbags' reading of it."""

from __future__ import annotations

import pytest
import yaml
from rclpy.duration import Duration, Infinite
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2.metadata import parse_qos

from pronk_ros.bag.errors import BagFormatError
from pronk_ros.bag.qos import INFINITE_NS, QosProfile, parse_qos_profiles, qos_profiles_yaml


def test_from_rclpy_profile() -> None:
    profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=7,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         deadline=Duration(seconds=1, nanoseconds=500_000_000),
                         lifespan=Infinite)
    qos = QosProfile.from_rclpy(profile)
    assert (qos.history, qos.depth, qos.reliability, qos.durability) == (
        "keep_last", 7, "best_effort", "transient_local")
    assert qos.deadline_ns == 1_500_000_000
    assert qos.lifespan_ns == INFINITE_NS
    assert qos.liveliness == "system_default"


def test_yaml_spelling_is_rosbag2s() -> None:
    text = qos_profiles_yaml([QosProfile(deadline_ns=1_500_000_000)])
    assert yaml.safe_load(text) == [{
        "history": "keep_last", "depth": 0, "reliability": "reliable", "durability": "volatile",
        "deadline": {"sec": 1, "nsec": 500_000_000},
        "lifespan": {"sec": 9223372036, "nsec": 854775807},
        "liveliness": "automatic",
        "liveliness_lease_duration": {"sec": 9223372036, "nsec": 854775807},
        "avoid_ros_namespace_conventions": False,
    }]
    assert text.splitlines()[0] == "- history: keep_last"
    assert qos_profiles_yaml([]) == "[]"


def test_round_trip_and_rosbags_reads_it() -> None:
    profiles = (QosProfile(), QosProfile(reliability="best_effort", durability="transient_local",
                                         depth=3, liveliness="manual_by_topic"))
    text = qos_profiles_yaml(profiles)
    assert parse_qos_profiles(text) == profiles
    parsed = parse_qos(text)
    assert [p.reliability for p in parsed] == [QosReliability.RELIABLE,
                                               QosReliability.BEST_EFFORT]
    assert [p.durability for p in parsed] == [QosDurability.VOLATILE,
                                              QosDurability.TRANSIENT_LOCAL]
    assert parsed[0].deadline.sec == 9223372036 and parsed[0].deadline.nsec == 854775807


def test_version_8_integers_are_read() -> None:
    node = {"history": 1, "depth": 10, "reliability": 2, "durability": 1,
            "deadline": {"sec": 0, "nsec": 0}, "lifespan": {"sec": 0, "nsec": 0},
            "liveliness": 3, "liveliness_lease_duration": {"sec": 0, "nsec": 0},
            "avoid_ros_namespace_conventions": False}
    (qos,) = parse_qos_profiles(yaml.safe_dump([node]))
    assert (qos.history, qos.reliability, qos.durability, qos.liveliness) == (
        "keep_last", "best_effort", "transient_local", "manual_by_topic")
    assert parse_qos_profiles("") == () and parse_qos_profiles(None) == ()


@pytest.mark.parametrize("value", [
    "[{history: keep_last}]",
    "- {history: sideways, depth: 0}",
    "not: [a, list",
    "{a: 1}",
])
def test_invalid_profiles_raise(value: str) -> None:
    with pytest.raises(BagFormatError):
        parse_qos_profiles(value)


def test_invalid_policy_names_are_refused() -> None:
    with pytest.raises(BagFormatError, match="reliability"):
        QosProfile(reliability="mostly")
    with pytest.raises(BagFormatError, match="depth"):
        QosProfile(depth=-1)
