"""pronk_recorder: record topics of the live ROS graph into a rosbag2-convention MCAP bag.

What `ros2 bag record` does, on the project's own storage library (`pronk_ros.bag`):

* Discovery: the graph is polled every ``DISCOVERY_PERIOD`` (wall clock); a selected topic is
  subscribed as soon as it has a publisher, also when it appears late.
* QoS: each subscription adapts to the publishers seen then: RELIABLE only if all of them are,
  TRANSIENT_LOCAL only if all of them are (so latched topics such as /rosout deliver their
  history), KEEP_LAST ``queue_depth`` to absorb lockstep bursts. The offered profiles are stored
  with the topic, and the type hash only if all publishers agree.
* Raw subscriptions: the serialized CDR is stored as received; log time = the receive time of
  the DDS sample (with ``use_sim_time``, the node's clock, i.e. /clock), publish time = the
  source timestamp.
* Zero-loss start: with ``expected_topics``, ``gate_topic`` (default /pronk/apex) is subscribed
  only once every other expected topic is subscribed and matched with all its publishers (or
  after ``expected_timeout``). The simulator starts when it sees all its ApexState subscribers,
  so by then every stream of the run is already being recorded.
* Loss accounting: gaps in the publication sequence numbers of each publisher (told apart by
  continuity: rmw gives a message no publisher id, `Recording.sequence_gap`) and the DDS
  sample-lost events are counted as ``missed_*`` diagnostics.
* Shutdown: SIGINT and SIGTERM set a flag (rclpy's own handlers would shut the context down and
  lose what is still queued); the node then keeps taking messages until the graph is quiet for
  ``QUIET`` (at most ``MAX_DRAIN``), finalises the bag (last chunk, summary, footer,
  metadata.yaml), prints what it recorded per topic and exits with 0. With ``published_counts``
  (a launch: the file its publishers' final counts are written to once they stopped) it takes
  messages until it has each topic's last one instead (at most ``complete_timeout``), and
  exits with 1 naming the topics whose end it never got. A second SIGINT (or SIGTERM) during
  that wait ends it at once: the bag is finalised with what it has.
* Live view: with ``foxglove_port``, every recorded message also goes to Foxglove clients over
  a WebSocket server on 127.0.0.1 (`foxglove_live`), with the bag's channels and schemas.
"""

from __future__ import annotations

import contextlib
import faulthandler
import json
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from pronk_ros.bag.errors import BagError
from pronk_ros.bag.qos import QosProfile
from pronk_ros.bag.writer import COMPRESSIONS, TYPE_HASH_PATTERN, BagWriter, describe_failure
from pronk_ros.core.errors import PronkError
from pronk_ros.messages.introspection import message_class
from pronk_ros.ros import topics
from pronk_ros.ros.diagnostics import NodeDiagnostics
from pronk_ros.ros.environment import enforce_localhost
from pronk_ros.ros.foxglove_live import LOOPBACK, FoxgloveLive, LiveViewError
from pronk_ros.ros.launch import NodeSpec
from pronk_ros.ros.node_parameters import Spec, declare_parameters, declare_string_array
from pronk_ros.ros.spin import signals_for_the_exit

NAME = "pronk_recorder"
DISCOVERY_PERIOD = 0.1  # s, wall clock
QUIET = 0.25  # s: at shutdown, stop once no message arrived for this long ...
MAX_DRAIN = 2.0  # s: ... or after this long
BATCH = 1000  # messages a callback takes from a topic's queue before the next topic's turn
#: s, wall clock: after a wake that recorded something, let the next messages queue before
#: waiting again, so one wake (one wait-set pass of the executor, the most of a wake's CPU)
#: takes a lockstep stride's messages on every topic instead of one or two (queues are
#: ``queue_depth`` deep; nothing on the run's critical path waits for the recorder).
COALESCE = 0.01
ROSOUT = "/rosout"
PARAMETER_EVENTS = "/parameter_events"
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw's name of an endpoint's node not yet discovered
_HIDDEN = re.compile(r"(^|/)_")


class RecorderError(PronkError):
    """Invalid recorder settings (topic selection, output)."""


def timestamped_name(prefix: str, now: datetime | None = None) -> str:
    """``<prefix>_YYYY_MM_DD-HH_MM_SS`` in UTC (rosbag2's default bag name is ``rosbag2_...``)."""
    return f"{prefix}_{(now or datetime.now(UTC)):%Y_%m_%d-%H_%M_%S}"


def absolute_topic(name: str) -> str:
    """A topic name relative to the root namespace made absolute (``a/b`` -> ``/a/b``)."""
    return name if name.startswith("/") else "/" + name


@dataclass(frozen=True)
class TopicSelection:
    """Which topics to record, as `ros2 bag record` selects them.

    Listed topics are always recorded; ``all`` and ``regex`` (searched anywhere in the name)
    add others except hidden ones (a name token starting with ``_``) unless ``include_hidden``;
    ``exclude`` (a regex) removes topics that ``all``/``regex`` selected.
    """

    all: bool = False
    topics: tuple[str, ...] = ()
    regex: str = ""
    exclude: str = ""
    include_hidden: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "topics", tuple(absolute_topic(t) for t in self.topics))
        for field in ("regex", "exclude"):
            try:
                re.compile(getattr(self, field))
            except re.error as exc:
                raise RecorderError(f"invalid {field} {getattr(self, field)!r}: {exc}") from None
        if not (self.all or self.topics or self.regex):
            raise RecorderError("nothing to record: select all topics, a topic list or a regex")

    def selects(self, name: str) -> bool:
        if name in self.topics:
            return True
        if not (self.all or (self.regex and re.search(self.regex, name))):
            return False
        if not self.include_hidden and _HIDDEN.search(name):
            return False
        return not (self.exclude and re.search(self.exclude, name))


def subscription_qos(offered: Sequence[QosProfile], depth: int) -> QoSProfile:
    """The QoS that matches every offering publisher without losing what they guarantee.

    RELIABLE only if all publishers are reliable (a reliable reader cannot match a best-effort
    writer), TRANSIENT_LOCAL only if all are (likewise), KEEP_LAST ``depth``.
    """
    if not offered:
        raise ValueError("no publisher to adapt to")
    reliable = all(p.reliability == "reliable" for p in offered)
    latched = all(p.durability == "transient_local" for p in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=(ReliabilityPolicy.RELIABLE if reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


def agreed_type_hash(hashes: Iterable[object]) -> str:
    """The publishers' common ``RIHS01_`` type hash, or "" if they disagree or have none."""
    distinct = {str(h) for h in hashes}
    if len(distinct) != 1:
        return ""
    (only,) = distinct
    return only if TYPE_HASH_PATTERN.fullmatch(only) else ""


def suite_topics(adapter: bool, robot_view: bool = False) -> tuple[str, ...]:
    """Every topic a launched node suite publishes (the adapter adds /pronk/stiffness, the
    simulator's robot view the markers and TF)."""
    own = (topics.APEX, topics.LEG_COMMAND, topics.GAIT_EVENT, topics.GAIT_EVENT_BATCH,
           topics.BODY_STATE, topics.BODY_STATE_BATCH, topics.CLOCK, topics.DIAGNOSTICS, ROSOUT,
           PARAMETER_EVENTS)
    if robot_view:
        own += (topics.ROBOT_MARKERS, topics.TF, topics.TF_STATIC)
    return (*own, topics.STIFFNESS) if adapter else own


def recorder_spec(output: Path, *, adapter: bool, robot_view: bool = False,
                  compression: str = "none", scenario: str = "",
                  foxglove_port: int = 0) -> NodeSpec:
    """The recorder process of a launch: every topic, the suite's topics expected before start,
    and the scenario in the bag's custom data (``pronk bag analyze`` and ``rerun`` read it)."""
    parameters: dict[str, object] = {"output": str(output), "all": True,
                                      "compression": compression,
                                      "expected_topics": list(suite_topics(adapter, robot_view))}
    if scenario:
        parameters["custom_data"] = [f"pronk.scenario={scenario}"]
    if foxglove_port:
        parameters["foxglove_port"] = foxglove_port
    return NodeSpec(NAME, "pronk_ros.ros.recorder_node", parameters,
                    respawn_parameters={"append": True}, published_counts=True)


class Recording:
    """One recorded topic: its subscription and what arrived (slots: touched per message)."""

    __slots__ = ("name", "type_name", "subscription", "count", "streams", "gaps", "lost")

    def __init__(self, name: str, type_name: str) -> None:
        self.name = name
        self.type_name = type_name
        self.subscription: Any = None
        self.count = 0
        self.streams: list[int] = []  # the last sequence number of each publisher's stream
        self.gaps = 0
        self.lost = 0

    def sequence_gap(self, sequence: int) -> int:
        """How many messages of its publisher are missing before publication ``sequence``.

        A message continues the stream whose last number precedes it; one that continues no
        stream starts a new one while there are fewer streams than matched publishers (a new
        or restarted publisher: a second publisher does not switch the counting off), else it
        follows the highest stream below it after a gap.
        """
        streams = self.streams
        if sequence - 1 in streams:
            streams[streams.index(sequence - 1)] = sequence
            return 0
        below = [last for last in streams if last < sequence]
        if not below or len(streams) < self.subscription.get_publisher_count():
            streams.append(sequence)
            return 0
        last = max(below)
        streams[streams.index(last)] = sequence
        return sequence - last - 1



def live_server(node: Node, port: int) -> FoxgloveLive | None:
    """The Foxglove server on ``port`` (None when 0, or when it cannot start: then the
    recording goes on without it)."""
    if not port:
        return None
    try:
        return FoxgloveLive(port)
    except LiveViewError as exc:
        node.get_logger().error(f"no live view: {exc}")
        return None


class RecorderNode(Node):
    """Discovers topics, subscribes raw with adapted QoS, writes every message to the bag."""

    def __init__(self) -> None:
        super().__init__(NAME)
        specs = [
            Spec("output", "", "bag directory (default rosbag2_<UTC time> here)",
                 read_only=True),
            Spec("all", False, "record every topic (hidden ones only with include_hidden)",
                 read_only=True),
            Spec("regex", "", "also record topics this regex finds in the name",
                 read_only=True),
            Spec("exclude", "", "do not record topics this regex finds (with all/regex)",
                 read_only=True),
            Spec("include_hidden", False, "all/regex also select hidden topics",
                 read_only=True),
            Spec("compression", "none", "MCAP chunk compression", choices=tuple(COMPRESSIONS),
                 read_only=True),
            Spec("flush_interval", 1.0, "write the open chunk at least this often: bounds "
                 "what a SIGKILL loses [s, wall]", 0.01, 3600.0, read_only=True),
            Spec("max_bag_size", 0, "start a new storage file before this size, 0 = never "
                 "[bytes]", 0, 2**62, read_only=True),
            Spec("max_bag_duration", 0.0, "start a new storage file after this much log time, "
                 "0 = never [s]", 0.0, 1e9, read_only=True),
            Spec("queue_depth", 5000, "KEEP_LAST depth of every subscription [messages]",
                 1, 1_000_000, read_only=True),
            Spec("gate_topic", topics.APEX, "with expected_topics: subscribed last, once all "
                 "others are subscribed and matched", read_only=True),
            Spec("expected_timeout", 30.0, "longest wait for the expected topics before "
                 "subscribing to gate_topic anyway [s, wall]", 0.0, 3600.0, read_only=True),
            Spec("append", False, "continue a bag directory that holds storage files (a "
                 "respawned recorder): recover them, record into a new split", read_only=True),
            Spec("foxglove_port", 0, "also serve what is recorded live to Foxglove on "
                 "ws://127.0.0.1:PORT, 0 = off", 0, 65535, read_only=True),
            Spec("published_counts", "", "at the stop, a JSON file {topic: messages its one "
                 "publisher published} (a launch writes it once its publishers stopped): take "
                 "messages until each topic's last one is recorded", read_only=True),
            Spec("complete_timeout", 10.0, "with published_counts: the longest wait at the "
                 "stop for the last messages [s, wall]", 0.0, 3600.0, read_only=True),
        ]
        values = declare_parameters(self, specs)
        listed = declare_string_array(self, "topics", "topics to record")
        expected = declare_string_array(
            self, "expected_topics", "topics to have subscribed before "
            "gate_topic (the simulator waits for its subscribers)")
        self.expected_nodes = set(declare_string_array(
            self, "expected_nodes", "with expected_topics: only these nodes' publishers must be "
            "matched (a launch's: one outside its run partition never is); empty: every one"))
        custom = declare_string_array(
            self, "custom_data", "KEY=VALUE entries stored in the bag's "
            "metadata (e.g. the scenario a launch ran)")
        self.selection = TopicSelection(all=values["all"], topics=tuple(listed),
                                        regex=values["regex"], exclude=values["exclude"],
                                        include_hidden=values["include_hidden"])
        self.depth = values["queue_depth"]
        self.gate_topic = absolute_topic(values["gate_topic"])
        self.expected = {absolute_topic(t) for t in expected} - {self.gate_topic}
        self.gate_open = not expected
        self.expected_timeout = values["expected_timeout"]
        self.published_counts = values["published_counts"]
        self.complete_timeout = values["complete_timeout"]
        self.unrecorded: dict[str, tuple[int, int]] = {}  # topic: (last recorded, published)
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        output = values["output"] or timestamped_name("rosbag2")
        self.path = Path(output).expanduser().absolute()
        self.writer = BagWriter(
            self.path, compression=values["compression"],
            flush_interval_s=values["flush_interval"],
            split_size_bytes=values["max_bag_size"] or None,
            split_duration_s=values["max_bag_duration"] or None,
            custom_data={"recorder": NAME, **dict(item.partition("=")[::2] for item in custom)},
            append=values["append"])
        self.diagnostics = NodeDiagnostics(self)
        self.live = live_server(self, values["foxglove_port"])
        self.recordings: dict[str, Recording] = {}
        self.takers: list[Callable[[], None]] = []  # per recording: take what is queued
        self.skipped: set[str] = set()
        self.started = time.monotonic()
        self.closed = False
        # Discovery runs on the wall clock: with use_sim_time, node time stands still until
        # the first /clock message.
        self.create_timer(DISCOVERY_PERIOD, self.discover,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"recording to {self.path} ({values['compression']})")
        if self.live is not None:
            self.get_logger().info(f"serving live to Foxglove on ws://{LOOPBACK}:{self.live.port}")
        self.discover()

    # -- discovery ------------------------------------------------------------------------
    def discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self.recordings:
                continue
            if name in self.skipped or not self.selection.selects(name):
                continue
            if name == self.gate_topic and not self.gate_open:
                continue
            self.subscribe(name, types)
        if not self.gate_open:
            waited = time.monotonic() - self.started
            if self.expected_ready() or waited > self.expected_timeout:
                if waited > self.expected_timeout:
                    missing = sorted(t for t in self.expected if t not in self.recordings)
                    self.diagnostics.count("missed_expected", f"subscribing to "
                                           f"{self.gate_topic} without all expected topics "
                                           f"(missing or unmatched: {missing})")
                self.gate_open = True
                self.discover()

    def expected_ready(self) -> bool:
        """Every selected expected topic is subscribed and matched with all its publishers."""
        for name in self.expected:
            if not self.selection.selects(name) or name in self.skipped:
                continue
            recording = self.recordings.get(name)
            if recording is None:
                return False
            if recording.subscription.get_publisher_count() < self.expected_publishers(name):
                return False
        return True

    def expected_publishers(self, name: str) -> int:
        """The publishers of ``name`` its subscription must match: all, or those of
        ``expected_nodes`` and of nodes not yet known by name."""
        if not self.expected_nodes:
            return self.count_publishers(name)
        return sum(p.node_name in self.expected_nodes or p.node_name == UNKNOWN_NODE
                   for p in self.get_publishers_info_by_topic(name))

    def skip(self, name: str, reason: str) -> None:
        self.skipped.add(name)
        self.diagnostics.count("skipped_topics", f"not recording {name}: {reason}")

    def subscribe(self, name: str, types: list[str]) -> None:
        if len(types) != 1:
            self.skip(name, f"it has several types {types}")
            return
        publishers = self.get_publishers_info_by_topic(name)
        if not publishers:
            return  # only subscribers so far: nothing to adapt to, look again later
        type_name = types[0]
        offered = [QosProfile.from_rclpy(p.qos_profile) for p in publishers]
        try:
            message_type = message_class(type_name)
            self.writer.add_topic(name, type_name, offered,
                                  agreed_type_hash(p.topic_type_hash for p in publishers))
            if self.live is not None:
                self.live.add_topic(name, type_name)
        except PronkError as exc:
            self.skip(name, str(exc))
            return
        recording = Recording(name, type_name)
        qos = subscription_qos(offered, self.depth)
        events = SubscriptionEventCallbacks(
            message_lost=lambda status: self.on_lost(recording, status.total_count_change),
            use_default_callbacks=True)
        recording.subscription = self.create_subscription(
            message_type, name, self.callback_for(recording, message_type), qos, raw=True,
            event_callbacks=events)
        self.recordings[name] = recording
        self.get_logger().info(f"recording {name} ({type_name}; "
                               f"{qos.reliability.name.lower()}, "
                               f"{qos.durability.name.lower()}, {len(publishers)} publishers)")

    # -- messages -------------------------------------------------------------------------
    def callback_for(self, recording: Recording, message_type: type):
        """The subscription callback: record the message, then what else is queued on every
        recorded topic.

        Taking the queues directly (up to BATCH messages each) spares the executor's wait-set
        rebuild and task per message, which otherwise caps throughput far below a lockstep
        burst (the executor then finds the other topics' queues empty).
        """
        write = self.writer.write
        name = recording.name
        counts = self.diagnostics.counts
        key = f"recorded {name}"
        clock = self.get_clock()
        sim_time = self.sim_time
        live = self.live

        def record(data: bytes, info: dict[str, Any]) -> None:
            if gap := recording.sequence_gap(info["publication_sequence_number"]):
                recording.gaps += gap
                counts["missed_sequence_gap"] += gap
            log_time = clock.now().nanoseconds if sim_time else info["received_timestamp"]
            write(name, data, log_time, info["source_timestamp"])
            if live is not None:
                live.log(name, data, log_time)
            recording.count += 1
            counts[key] += 1

        def take_queued() -> None:
            handle = recording.subscription.handle
            with handle:
                for _ in range(BATCH):
                    taken = handle.take_message(message_type, True)
                    if taken is None:
                        return
                    record(*taken)

        def on_message(data: bytes, info: dict[str, Any]) -> None:
            record(data, info)
            for take in self.takers:  # every topic's queue, this one's too
                take()

        self.takers.append(take_queued)
        return on_message

    def on_lost(self, recording: Recording, change: int) -> None:
        recording.lost += change
        self.diagnostics.count("missed_dds_lost", f"DDS reports {change} lost messages on "
                               f"{recording.name}")

    @property
    def message_count(self) -> int:
        return sum(r.count for r in self.recordings.values())

    def drain(self, executor: SingleThreadedExecutor, hurry: threading.Event) -> None:
        """Take what is still arriving: until the last message of every topic in
        ``published_counts`` is recorded (``complete_timeout`` at most; `unrecorded` keeps what
        is not), without that file until QUIET passes without a message (MAX_DRAIN at most).
        ``hurry`` (a second SIGINT or SIGTERM) ends it within a spin."""
        if published := self.read_published_counts():
            deadline = time.monotonic() + self.complete_timeout
            while ((unrecorded := self.missing_ends(published)) and not hurry.is_set()
                   and time.monotonic() < deadline):
                executor.spin_once(timeout_sec=0.05)
            self.unrecorded = unrecorded
            return
        deadline = time.monotonic() + MAX_DRAIN
        seen = self.message_count
        while time.monotonic() < deadline and not hurry.is_set():
            quiet_end = min(time.monotonic() + QUIET, deadline)
            while (left := quiet_end - time.monotonic()) > 0 and not hurry.is_set():
                executor.spin_once(timeout_sec=left)
            if self.message_count == seen:
                return
            seen = self.message_count

    def read_published_counts(self) -> dict[str, int]:
        """{topic: messages published} from the ``published_counts`` file ({} without one)."""
        if not self.published_counts:
            return {}
        try:
            counts = json.loads(Path(self.published_counts).read_text(encoding="utf-8"))
        except FileNotFoundError:
            return {}  # the launch ended before its publishers stopped
        except (OSError, ValueError) as exc:
            self.get_logger().error(f"unreadable published_counts {self.published_counts}: "
                                    f"{exc}")
            return {}
        return {str(topic): int(n) for topic, n in counts.items()}

    def missing_ends(self, published: dict[str, int]) -> dict[str, tuple[int, int]]:
        """The recorded topics whose last published message (sequence number ``published``) is
        not recorded yet: {topic: (last sequence number recorded, published)}."""
        missing = {}
        for name, count in published.items():
            if count == 0 or name in self.skipped or not self.selection.selects(name):
                continue
            recording = self.recordings.get(name)
            last = max(recording.streams, default=0) if recording is not None else 0
            if last < count:
                missing[name] = (last, count)
        return missing

    def close(self) -> str | None:
        """Finalise the bag: last chunk, summary, footer, metadata.yaml; or why it could not."""
        if self.closed:
            return None
        self.closed = True
        try:
            self.writer.close()
        except (OSError, BagError) as exc:
            cause = exc.__cause__ if isinstance(exc, BagError) and exc.__cause__ else exc
            return (f"the bag could not be finished: {describe_failure(cause)}; what reached "
                    f"the disk is kept: `pronk bag recover {self.path}` rebuilds its index")
        finally:
            if self.live is not None:
                self.live.close()
        return None

    def summary(self) -> str:
        recordings = sorted(self.recordings.values(), key=lambda r: r.name)
        gaps = sum(r.gaps for r in recordings)
        lost = sum(r.lost for r in recordings)
        tail = sum(count - last for last, count in self.unrecorded.values())
        lines = [f"{NAME}: {self.path}: {self.message_count} messages on {len(recordings)} "
                 f"topics, sequence gaps {gaps}, DDS lost {lost}"
                 + (f", missing at the end {tail}" if tail else "")]
        lines += [f"{NAME}:   {r.name}: {r.count} ({r.type_name})" for r in recordings]
        if self.skipped:
            lines.append(f"{NAME}: skipped {', '.join(sorted(self.skipped))}")
        return "\n".join(lines)


def off_the_critical_path() -> None:
    """Schedule this thread, and the threads it starts from now on (DDS's), as SCHED_BATCH:
    a message that wakes one does not preempt the thread running, so the recorder, which
    takes every message of a lockstep stride, does not take the CPU from the simulator, the
    controller or the adapter, whose answers the stride waits for. Its share of the CPU is
    unchanged. Not on a system without it."""
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))


def main(args: list[str] | None = None) -> int:
    """Record until SIGINT/SIGTERM; 0 after a clean finish, 1 on invalid settings."""
    enforce_localhost()
    # The stop ladder's last word; the real stderr: in-process (`pronk bag record` in a test) its
    # replacement may have no file descriptor.
    faulthandler.register(signal.SIGUSR1, sys.__stderr__, all_threads=True)
    off_the_critical_path()
    stop, hurry = threading.Event(), threading.Event()  # hurry: a second SIGINT or SIGTERM
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    previous = {sig: signal.signal(sig, lambda *_: (hurry if stop.is_set() else stop).set())
                for sig in (signal.SIGINT, signal.SIGTERM)}
    executor = SingleThreadedExecutor()
    node: RecorderNode | None = None
    code = 0
    try:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked by a launch
        node = RecorderNode()
        executor.add_node(node)
        while not stop.is_set():
            recorded = node.message_count
            executor.spin_once(timeout_sec=0.1)
            if node.message_count != recorded:
                stop.wait(COALESCE)
        print(f"{NAME}: stopping: taking the messages still on their way (a second Ctrl-C: "
              f"close the bag now)", file=sys.stderr, flush=True)
        node.drain(executor, hurry)
        if node.unrecorded:
            print(f"{NAME}: error: the bag lacks the last messages of " + ", ".join(
                f"{topic} (recorded up to {last} of {count})"
                for topic, (last, count) in sorted(node.unrecorded.items())), file=sys.stderr)
            code = 1
    except (PronkError, ParameterException) as exc:
        if node is None or node.writer.failure is None:  # else close() reports it, once
            print(f"{NAME}: error: {exc}", file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            problem = node.close()
            if problem is not None:
                print(f"{NAME}: error: {problem}", file=sys.stderr)
                code = 1
            print(node.summary(), file=sys.stderr, flush=True)
        # The bag is closed: what is left is DDS's teardown, in C, where a Python handler never
        # runs; SIGTERM (its default action) must still end the process if that hangs.
        signals_for_the_exit(previous)
        if node is not None:
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
