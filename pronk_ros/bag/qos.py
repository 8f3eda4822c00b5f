"""Offered QoS profiles as rosbag2 stores them (metadata version 9: enum names, `{sec, nsec}`).

One profile per publisher seen at record time. The channel metadata key `offered_qos_profiles`
holds them as a YAML string; `metadata.yaml` (version 9) holds the same list as YAML nodes.
Older bags (version <= 8) spell the policies as rmw integers; `parse_qos_profiles` reads both.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Protocol

import yaml

from pronk_ros.bag.errors import BagFormatError

#: libyaml's safe loader when PyYAML has it (tens of times faster than the Python one: a
#: 150-file split bag holds 150 metadata records), else the Python one.
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

#: rmw's RMW_DURATION_INFINITE [ns]; rosbag2 writes it as {sec: 9223372036, nsec: 854775807}.
INFINITE_NS = 2**63 - 1

# rmw enum values in order (the index is the integer of metadata version <= 8); None = unused.
_HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
_RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
_DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
_LIVELINESS = ("system_default", "automatic", None, "manual_by_topic", "unknown",
               "best_available")


class _RclpyDuration(Protocol):
    nanoseconds: int


class _RclpyEnum(Protocol):
    name: str


class RclpyQosProfile(Protocol):
    """What `QosProfile.from_rclpy` reads of an `rclpy.qos.QoSProfile` (no rclpy import here)."""

    history: _RclpyEnum
    depth: int
    reliability: _RclpyEnum
    durability: _RclpyEnum
    deadline: _RclpyDuration
    lifespan: _RclpyDuration
    liveliness: _RclpyEnum
    liveliness_lease_duration: _RclpyDuration
    avoid_ros_namespace_conventions: bool


def _check_policy(field: str, value: str, allowed: tuple[str | None, ...]) -> None:
    if value not in allowed:
        names = ", ".join(x for x in allowed if x)
        raise BagFormatError(f"QoS {field} must be one of {names}; got {value!r}")


@dataclass(frozen=True)
class QosProfile:
    """One publisher's offered QoS, policies by their rmw names, durations in ns.

    Defaults are what a default publisher offers as reported by the graph (depth is reported
    as 0, durations as infinite).
    """

    history: str = "keep_last"
    depth: int = 0
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        _check_policy("history", self.history, _HISTORY)
        _check_policy("reliability", self.reliability, _RELIABILITY)
        _check_policy("durability", self.durability, _DURABILITY)
        _check_policy("liveliness", self.liveliness, _LIVELINESS)
        for name in ("depth", "deadline_ns", "lifespan_ns", "liveliness_lease_duration_ns"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise BagFormatError(f"QoS {name} must be an integer >= 0; got {value!r}")

    @classmethod
    def from_rclpy(cls, profile: RclpyQosProfile) -> QosProfile:
        """The profile of an rclpy `QoSProfile`, e.g. `TopicEndpointInfo.qos_profile`."""
        return cls(
            history=profile.history.name.lower(),
            depth=int(profile.depth),
            reliability=profile.reliability.name.lower(),
            durability=profile.durability.name.lower(),
            deadline_ns=int(profile.deadline.nanoseconds),
            lifespan_ns=int(profile.lifespan.nanoseconds),
            liveliness=profile.liveliness.name.lower(),
            liveliness_lease_duration_ns=int(profile.liveliness_lease_duration.nanoseconds),
            avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
        )

    def to_dict(self) -> dict[str, Any]:
        """The version-9 YAML node, keys in rosbag2's order."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration_dict(self.deadline_ns),
            "lifespan": _duration_dict(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration_dict(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }

    @classmethod
    def from_dict(cls, node: Mapping[str, Any]) -> QosProfile:
        """Parse one profile node of any metadata version (names or rmw integers)."""
        try:
            return cls(
                history=_policy(node["history"], _HISTORY),
                depth=int(node["depth"]),
                reliability=_policy(node["reliability"], _RELIABILITY),
                durability=_policy(node["durability"], _DURABILITY),
                deadline_ns=_duration_ns(node["deadline"]),
                lifespan_ns=_duration_ns(node["lifespan"]),
                liveliness=_policy(node["liveliness"], _LIVELINESS),
                liveliness_lease_duration_ns=_duration_ns(node["liveliness_lease_duration"]),
                avoid_ros_namespace_conventions=bool(node["avoid_ros_namespace_conventions"]),
            )
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            if isinstance(exc, BagFormatError):
                raise
            raise BagFormatError(f"invalid QoS profile {dict(node)!r}: {exc!r}") from None

    def describe(self) -> str:
        """A one-line human summary, e.g. `reliable, volatile, keep_last(0), deadline inf`."""
        return (f"{self.reliability}, {self.durability}, {self.history}({self.depth}), "
                f"deadline {_duration_text(self.deadline_ns)}, "
                f"lifespan {_duration_text(self.lifespan_ns)}, "
                f"liveliness {self.liveliness} "
                f"{_duration_text(self.liveliness_lease_duration_ns)}")


def _duration_dict(ns: int) -> dict[str, int]:
    sec, nsec = divmod(ns, 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _duration_ns(node: Mapping[str, Any]) -> int:
    return int(node["sec"]) * 1_000_000_000 + int(node["nsec"])


def _duration_text(ns: int) -> str:
    return "inf" if ns == INFINITE_NS else f"{ns / 1e9:g}s"


def _policy(value: object, names: tuple[str | None, ...]) -> str:
    if isinstance(value, bool):
        raise ValueError(f"policy {value!r} is not a name or an rmw integer")
    if isinstance(value, int):
        name = names[value] if 0 <= value < len(names) else None
        if name is None:
            raise ValueError(f"policy integer {value} is not an rmw value")
        return name
    return str(value).lower()


def qos_profiles_yaml(profiles: Iterable[QosProfile]) -> str:
    """The channel metadata value `offered_qos_profiles`: a YAML list (`[]` when empty)."""
    nodes = [p.to_dict() for p in profiles]
    return yaml.safe_dump(nodes, sort_keys=False, default_flow_style=False).rstrip("\n")


def parse_qos_profiles(value: str | list[Any] | None) -> tuple[QosProfile, ...]:
    """Profiles from a YAML string (channel metadata, version <= 8) or a list of nodes (v9)."""
    if value is None or value == "":
        return ()
    if isinstance(value, str):
        return _parsed_qos_text(value)
    return _qos_nodes(value)


@lru_cache(maxsize=256)
def _parsed_qos_text(text: str) -> tuple[QosProfile, ...]:
    """The profiles of one channel's YAML (the same text recurs in every file of a split bag)."""
    try:
        value = yaml.load(text, Loader=SAFE_LOADER)
    except yaml.YAMLError as exc:
        raise BagFormatError(f"offered_qos_profiles is not YAML: {exc}") from None
    return () if value is None else _qos_nodes(value)


def _qos_nodes(value: Any) -> tuple[QosProfile, ...]:
    if not isinstance(value, list) or not all(isinstance(x, Mapping) for x in value):
        raise BagFormatError(f"offered_qos_profiles must be a list of profiles; got {value!r}")
    return tuple(QosProfile.from_dict(node) for node in value)
