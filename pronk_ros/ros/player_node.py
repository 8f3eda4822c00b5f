"""pronk_player: publish a bag's messages on the live graph (the ROS shell of `bag.player`).

Publishers take the recorded serialized CDR as is (`Publisher.publish(bytes)`); the generated
class of the recorded type is still needed for its type support, so a topic whose type is not
installed here (or whose recorded type hash differs from the installed one) is skipped with a
warning. Pause and resume: the `~/pause` service (std_srvs/SetBool, `data` true pauses, false
resumes; `/pronk_player/pause` by default). Rate and seek while playing: set the parameters
`rate` and `start_offset` (`pronk param set /pronk_player rate 2.0`; an offset from the bag's
start, in s): rosbag2's `set_rate` and `seek` services need rosbag2_interfaces, which the
Jazzy wheels lack. Before exiting, the player waits until every
reliable reader has acknowledged what it published (at most ``ACK_TIMEOUT``).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool

from pronk_ros.bag.errors import DefinitionNotFoundError
from pronk_ros.bag.player import (
    PlaybackOptions,
    PlaybackPlan,
    PlaybackResult,
    Player,
    playback_plan,
)
from pronk_ros.bag.qos import INFINITE_NS, QosProfile
from pronk_ros.bag.reader import TopicSummary, read_bag_summary
from pronk_ros.bag.schema import type_hash
from pronk_ros.messages.introspection import UnknownTypeError, message_class
from pronk_ros.ros import topics
from pronk_ros.ros.environment import enforce_localhost
from pronk_ros.ros.foxglove_live import FoxgloveLive
from pronk_ros.ros.node_parameters import Spec, declare_parameters

NAME = "pronk_player"
#: Longest wait at the end for reliable readers to acknowledge everything [s, wall].
ACK_TIMEOUT = 5.0
#: The rates the `rate` parameter accepts [bag s per wall s].
MIN_RATE, MAX_RATE = 1e-3, 1e3


def rclpy_qos(profile: QosProfile) -> QoSProfile:
    """The rclpy profile of a bag QoS profile (infinite durations stay rmw defaults)."""
    def duration(ns: int) -> Duration:
        return Duration() if ns == INFINITE_NS else Duration(nanoseconds=ns)

    return QoSProfile(
        history=(HistoryPolicy.KEEP_ALL if profile.history == "keep_all"
                 else HistoryPolicy.KEEP_LAST),
        depth=profile.depth,
        reliability=(ReliabilityPolicy.BEST_EFFORT if profile.reliability == "best_effort"
                     else ReliabilityPolicy.RELIABLE),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if profile.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE),
        deadline=duration(profile.deadline_ns),
        lifespan=duration(profile.lifespan_ns),
        liveliness=(LivelinessPolicy.MANUAL_BY_TOPIC if profile.liveliness == "manual_by_topic"
                    else LivelinessPolicy.AUTOMATIC),
        liveliness_lease_duration=duration(profile.liveliness_lease_duration_ns),
    )


def unplayable_reason(topic: TopicSummary) -> str | None:
    """Why a bag topic cannot be published here: its type is missing or differs; else None."""
    type_name = topic.metadata.type
    try:
        message_class(type_name)
    except UnknownTypeError:
        return (f"type {type_name} is not installed (`pronk bag export` decodes it from the "
                f"bag's own schema)")
    recorded = topic.metadata.type_description_hash
    if recorded:
        try:
            installed = type_hash(type_name)
        except DefinitionNotFoundError:
            return None  # no hash to compare with: trust the name
        if installed != recorded:
            return (f"the recorded {type_name} differs from the installed one (type hash "
                    f"{recorded[:15]}... != {installed[:15]}...)")
    return None


class PlayerNode(Node):
    """Publishers for the played topics, the /clock publisher and the pause service."""

    def __init__(self, plan: PlaybackPlan, *, context: Context | None = None,
                 on_pause: Callable[[bool, int], None] | None = None,
                 live: FoxgloveLive | None = None) -> None:
        super().__init__(NAME, context=context)
        self.live = live
        self._outputs = {
            output: self.create_publisher(message_class(topic.type_name), output,
                                          rclpy_qos(topic.qos))
            for output, topic in plan.outputs.items()}
        self._clock_publisher = (None if plan.options.clock_hz is None else
                                 self.create_publisher(Clock, topics.CLOCK, topics.CLOCK_QOS))
        self.player = Player(plan, self.publish,
                             publish_clock=self.publish_clock if self._clock_publisher else None,
                             on_pause=on_pause)
        self.create_service(SetBool, "~/pause", self.on_pause_request)
        options = plan.options
        declare_parameters(self, [
            Spec("rate", options.rate, "bag seconds per wall second; set it to change the rate "
                 "while playing", MIN_RATE, MAX_RATE),
            Spec("start_offset", options.start_offset_s, "where playback started, in s after "
                 "the bag's start; set it to seek there while playing", 0.0, 1e9),
        ], on_change=self.on_parameters)

    def on_parameters(self, changes: dict[str, Any]) -> None:
        if "rate" in changes:
            self.player.set_rate(changes["rate"])
        if "start_offset" in changes:
            self.player.seek(self.player.plan.first_ns + round(changes["start_offset"] * 1e9))

    def publish(self, output: str, data: bytes) -> None:
        self._outputs[output].publish(data)
        if self.live is not None:
            self.live.log(output, data, self.player.bag_time_ns())

    def publish_clock(self, bag_ns: int) -> None:
        assert self._clock_publisher is not None
        message = Clock()
        message.clock.sec, message.clock.nanosec = divmod(bag_ns, 1_000_000_000)
        self._clock_publisher.publish(message)

    def on_pause_request(self, request: Any, response: Any) -> Any:
        changed = self.player.set_paused(bool(request.data))
        state = "paused" if request.data else "playing"
        response.success = True
        response.message = state if changed else f"already {state}"
        return response

    def unacknowledged(self, timeout: float) -> list[str]:
        """Wait for reliable readers to acknowledge everything; the topics still waiting."""
        waiting = []
        for output, publisher in self._outputs.items():
            if publisher.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
                continue
            if not publisher.wait_for_all_acked(Duration(seconds=timeout)):
                waiting.append(output)
        return waiting


def play_bag(bag: Path, options: PlaybackOptions, *,
             warn: Callable[[str], None],
             controls: Callable[[Player], AbstractContextManager[object]] = (
                 lambda player: nullcontext()),
             on_pause: Callable[[bool, int], None] | None = None,
             on_start: Callable[[PlaybackPlan], None] | None = None,
             foxglove_port: int | None = None) -> PlaybackResult:
    """Play a bag onto the live graph until done, stopped by SIGINT/SIGTERM, or failed.

    Bag and option errors are raised before DDS starts. `warn` gets one line per skipped
    topic and per topic whose readers did not acknowledge everything; `controls(player)` runs
    around playback (e.g. keyboard pause). With `foxglove_port`, what is played also goes to
    Foxglove clients on ws://127.0.0.1:PORT, with the bag's schemas.
    """
    summary = read_bag_summary(bag)
    plan = playback_plan(summary, options, unplayable_reason)
    for name, reason in plan.skipped:
        warn(f"not playing {name}: {reason}")
    enforce_localhost()
    live = None
    if foxglove_port is not None:
        live = FoxgloveLive(foxglove_port)
        definitions = {t.metadata.name: t.definition for t in summary.topics}
        for output, topic in plan.outputs.items():
            live.add_topic(output, topic.type_name, definitions[topic.name])
    context = Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = PlayerNode(plan, context=context, on_pause=on_pause, live=live)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    done = threading.Event()

    def spin() -> None:
        while not done.is_set() and context.ok():
            executor.spin_once(timeout_sec=0.1)

    spinner = threading.Thread(target=spin, name="pronk_player executor", daemon=True)
    previous = {sig: signal.signal(sig, lambda *_: node.player.stop())
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        spinner.start()
        with controls(node.player):
            if on_start is not None:
                on_start(plan)  # once the controls listen
            result = node.player.play()
        if not result.stopped:
            for output in node.unacknowledged(ACK_TIMEOUT):
                warn(f"not every reader of {output} acknowledged what was played within "
                     f"{ACK_TIMEOUT:g} s")
        return result
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        done.set()
        spinner.join(timeout=2.0)
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
        if live is not None:
            live.close()
