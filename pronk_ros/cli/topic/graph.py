"""The short-lived node of a `pronk topic` verb: own context, loopback-only, deadlines.

The node uses its own rclpy context, so rclpy installs no signal handlers and Ctrl-C stays a
KeyboardInterrupt the verb can turn into a clean end of a stream.
"""

from __future__ import annotations

import argparse
import os
import re
import time

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from pronk_ros.cli import process_end
from pronk_ros.cli.node_names import settled
from pronk_ros.cli.startup import without_message_code_generator
from pronk_ros.cli.topic.arguments import LIST_SPIN_TIME
from pronk_ros.core.errors import PronkError
from pronk_ros.ros.spin import OwnNode

POLL_PERIOD = 0.05  # s: longest single wait of the executor, bounds the reaction to deadlines
SETTLE_TIME = 0.25  # s: endpoints unchanged this long count as all discovered (with a watch)
#: rmw's node name for an endpoint whose node information has not been discovered yet.
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"


class TopicNotFoundError(PronkError, LookupError):
    """The topic did not appear in the graph before the deadline."""


class GraphTimeoutError(PronkError, TimeoutError):
    """Nothing arrived (messages, subscribers) before the deadline."""


class ToolNode(OwnNode):
    """A hidden node and its executor for one CLI verb; use as a context manager."""

    def __init__(self, verb: str) -> None:
        without_message_code_generator()
        super().__init__(f"_pronk_topic_{verb}_{os.getpid()}", hidden=True, period=POLL_PERIOD)
        self.started = time.monotonic()

    def close(self) -> None:
        """Leave the graph (`OwnNode.close`); the process may then end at once (process_end)."""
        super().close()
        process_end.node_left()

    # -- the graph ------------------------------------------------------------------------
    def resolve(self, topic: str) -> str:
        """The fully qualified name of ``topic``; PronkError if it is not a valid name."""
        try:
            return self.node.resolve_topic_name(topic)
        except RuntimeError as exc:
            reason = re.sub(r", at /\S+$", "", str(exc)).removeprefix("failed to resolve name: ")
            raise PronkError(f"invalid topic name {topic!r}: {reason}") from None

    def topic_types(self) -> dict[str, list[str]]:
        """Every topic in the graph with its type names."""
        return dict(self.node.get_topic_names_and_types())

    def wait_for_topic(self, topic: str, timeout: float) -> list[str]:
        """The type names of ``topic`` once it appears; TopicNotFoundError at the deadline."""
        found: list[str] = []

        def appeared() -> bool:
            found[:] = self.topic_types().get(topic, [])
            return bool(found)

        if not self.spin_until(appeared, timeout):
            raise TopicNotFoundError(f"topic {topic!r} does not exist (not in the graph after "
                                     f"{timeout:g} s)")
        return found

    def endpoints(self, topic: str, timeout: float) -> tuple[list, list]:
        """Publishers and subscriptions (TopicEndpointInfo) of ``topic``, nodes named.

        Peers are discovered one by one, each at its next announcement: the view is taken
        once this node has watched the graph for a listing's time (LIST_SPIN_TIME), the
        endpoints have not changed for SETTLE_TIME and every node's name has arrived (it comes
        after the endpoints), or at the deadline. Before: 0.25 s after the topic appeared,
        which counted 0-2 of 4 live subscriptions in 5 of 10 runs.
        """
        found: tuple[list, list] = ([], [])

        def snapshot() -> tuple[tuple[str, ...], ...]:
            found[0][:] = self.node.get_publishers_info_by_topic(topic)
            found[1][:] = self.node.get_subscriptions_info_by_topic(topic)
            return tuple(tuple(sorted(f"{i.node_namespace}/{i.node_name}:{i.endpoint_gid}"
                                      for i in side)) for side in found)

        deadline = time.monotonic() + timeout
        self.spin_until(lambda: time.monotonic() - self.started >= LIST_SPIN_TIME, timeout)
        while True:
            view = settled(self, snapshot, SETTLE_TIME, max(0.0, deadline - time.monotonic()))
            if all(UNKNOWN_NODE not in name for side in view for name in side):
                return found
            if not self.spin_until(lambda seen=view: snapshot() != seen,
                                   deadline - time.monotonic()):
                return found

    def topic_class(self, topic: str, type_name: str | None, timeout: float) -> type:
        """The message class of ``topic``: ``type_name`` if given, else the graph's one type."""
        from pronk_ros.messages.introspection import message_class  # not for list, info, ...

        if type_name is not None:
            return message_class(type_name)
        names = self.wait_for_topic(topic, timeout)
        if len(names) > 1:
            raise PronkError(f"topic {topic!r} has several types ({', '.join(names)}); "
                             "name the one to use")
        return message_class(names[0])

    def adapted_qos(self, topic: str, *, reliability: str | None = None,
                    durability: str | None = None, history: str = "keep_last",
                    depth: int = 10) -> QoSProfile:
        """A subscription QoS every publisher of ``topic`` can serve, as ros2 topic echo picks.

        Reliable only if every publisher is, transient-local only if every publisher is
        (reliable, volatile without publishers); an explicit policy overrides the choice.
        """
        offered = [info.qos_profile for info in self.node.get_publishers_info_by_topic(topic)]
        if reliability is None:
            reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
            reliability = "reliable" if reliable else "best_effort"
        if durability is None:
            latched = offered and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                      for q in offered)
            durability = "transient_local" if latched else "volatile"
        return qos_profile(reliability, durability, history, depth)


def requested_qos(args: argparse.Namespace, reliability: str, durability: str) -> QoSProfile:
    """The QoS the `--qos-*` flags ask for: over --qos-profile's preset when given, else over
    ``reliability`` and ``durability`` (the verb's own choice), keep_last 10."""
    if args.qos_profile:
        from rclpy.qos import QoSPresetProfiles

        preset = QoSPresetProfiles.get_from_short_key(args.qos_profile)
        profile = QoSProfile(history=preset.history, depth=preset.depth,
                             reliability=preset.reliability, durability=preset.durability)
    else:
        profile = qos_profile(reliability, durability)
    if args.qos_reliability:
        profile.reliability = ReliabilityPolicy[args.qos_reliability.upper()]
    if args.qos_durability:
        profile.durability = DurabilityPolicy[args.qos_durability.upper()]
    if args.qos_history:
        profile.history = HistoryPolicy[args.qos_history.upper()]
    if args.qos_depth:
        profile.depth = args.qos_depth
    return profile


def qos_profile(reliability: str, durability: str, history: str = "keep_last",
                depth: int = 10) -> QoSProfile:
    """A QoSProfile from the policy names of the `--qos-*` flags."""
    return QoSProfile(reliability=ReliabilityPolicy[reliability.upper()],
                      durability=DurabilityPolicy[durability.upper()],
                      history=HistoryPolicy[history.upper()], depth=depth)


def watched_topics(args: argparse.Namespace, verb: str) -> dict[str, list[str]]:
    """Topic -> type names seen in --spin-time, sorted by name, hidden ones only if asked."""
    with ToolNode(verb) as tool:
        tool.spin_for(args.spin_time)
        found = tool.topic_types()
    return {name: found[name] for name in sorted(found)
            if args.include_hidden or not is_hidden(name)}


def is_hidden(topic: str) -> bool:
    """True if a part of the name starts with '_' (hidden by ros2 topic list)."""
    return any(part.startswith("_") for part in topic.split("/"))
