"""pronk_sim: owns the plant and its true (possibly changing) parameters.

Publishes ApexState at every apex, GaitEvents, the body state sampled at ``body_state_rate``
(with the robot view's markers and TF) and /clock; applies the LegCommand answering each apex.
Two timing modes:

* ``lockstep``: after each apex wait for its command (at most ``command_timeout`` of wall
  time, then apply the previous command and count a miss); as fast as the machine allows.
* ``realtime``: simulated time follows the wall clock times ``rate_factor`` and never waits.
  The command must arrive before the flight needs it (when the COM falls through the rest leg
  length l0, the highest possible touchdown); otherwise the previous command is applied and a
  deadline miss is counted, as on a real robot.

Realtime publishes each sample as it falls due: a BodyState, a MarkerArray, a TFMessage, and
/clock at every tick, and each GaitEvent as it happens. Lockstep runs as fast as the machine
allows, where a message per sample (~100 a Slimpod stride at 100 Hz) or per event (10) cost more
than the stride: each stride's samples go out as one BodyStateBatch, one MarkerArray and one
TFMessage holding all of them (`RobotMessages.encode_stride`), its events as one GaitEventBatch,
and /clock once per stride, at each apex (lockstep's simulated time jumps from apex to apex
anyway). It publishes the next ApexState first and the stride that led to it after
it (gait events, samples), yielding the CPU between the two, so the controller and the adapter
work while the rest goes out; a topic without readers is not built. No graph query: the
controller's presence is the count of matched LegCommand writers its matched events keep.

Every ApexState carries the run identity the simulator drew at its start; it applies only a
command of its run answering the current apex (its stride and stamp), any other is rejected.
Ctrl-C (`stop`) ends the run on a complete stride: the current apex (or, once its stride is
decided, the next one) is the last, and the simulator waits for its answer as at a normal end.
"""

from __future__ import annotations

import bisect
import enum
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from pronk_msgs.msg import (
    ApexState,
    BodyState,
    BodyStateBatch,
    GaitEvent,
    GaitEventBatch,
    LegCommand,
)
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.event_handler import QoSSubscriptionMatchedInfo, SubscriptionEventCallbacks
from rosgraph_msgs.msg import Clock

from pronk_ros.core.closed_loop import plant_stride
from pronk_ros.core.errors import PronkError
from pronk_ros.core.exchange import ApexSample
from pronk_ros.core.sampling import BodySamples, ballistic_samples, resample, sample_times
from pronk_ros.core.scenario import PLANTS
from pronk_ros.core.states import Apex, Command, StrideResult
from pronk_ros.messages.conversions import (
    apex_msg,
    body_state_batch_cdr,
    body_state_msgs,
    command_answer_from_msg,
    gait_event_batch_cdr,
    gait_event_msg,
    time_msg,
)
from pronk_ros.ros import topics
from pronk_ros.ros.diagnostics import NodeDiagnostics
from pronk_ros.ros.envelope import screened_subscription
from pronk_ros.ros.node_parameters import (
    Spec,
    declare_parameters,
    declare_string_array,
    refuse_sim_time,
    scenario_parameter,
    settings_from,
    with_scenario_values,
)
from pronk_ros.ros.robot_view import RobotView
from pronk_ros.ros.run_identity import new_run_id, same_stamp
from pronk_ros.ros.spin import SuiteNode, spin_node

TICK = 0.002  # s, wall clock: realtime, the pace of what is published in flight
LOCKSTEP_TICK = 0.02  # s, wall clock: lockstep, how soon a timeout, Ctrl-C or the start is seen
DRAIN_TIMEOUT = 1.0  # s, wall clock: longest wait for the answer to the final apex
OVERRUN_SLACK = 0.002  # s, wall clock: how far the simulator may lag before it slips its clock


class SimState(enum.Enum):
    """Where the simulator is in a stride."""

    STARTING = "starting"  # waiting for the ApexState subscribers before the first apex
    WAITING = "waiting"  # lockstep (and a realtime run's first apex): waiting for the command
    FLIGHT = "flight"  # realtime: flying towards the command deadline
    PLAYING = "playing"  # the stride is decided; its messages are being played out
    DRAINING = "draining"  # finished: waiting for the answer to the final apex


@dataclass(frozen=True)
class SimSettings:
    """The simulator's own parameters (plant, strides and initial apex are the scenario's)."""

    mode: str = "lockstep"
    rate_factor: float = 1.0
    body_state_rate: float = 100.0
    robot_view: bool = True
    command_timeout: float = 5.0
    startup_timeout: float = 30.0
    subscribers: int = 1
    on_fall: str = "stop"


@dataclass
class Outgoing:
    """A message due at simulated time ``time`` (realtime mode plays them at wall pace)."""

    time: float
    publish: Callable[[], None]


class SimNode(SuiteNode):
    """The simulator: plant in the loop, apex out, command in."""

    def __init__(self) -> None:
        super().__init__("pronk_sim")
        s = scenario_parameter(self)
        d = SimSettings()
        specs = [
            Spec("plant", s.plant, "plant model", choices=PLANTS, read_only=True),
            Spec("strides", s.strides, "strides to run before finishing [-]", 1, 100000),
            Spec("initial_height", s.initial.height, "initial apex height [m]", 0.05, 1.0,
                 read_only=True),
            Spec("initial_speed", s.initial.speed, "initial apex forward speed [m/s]",
                 0.05, 10.0, read_only=True),
            Spec("mode", d.mode, "timing mode", choices=("lockstep", "realtime"),
                 read_only=True),
            Spec("rate_factor", d.rate_factor, "realtime: simulated seconds per wall second "
                 "[-]", 0.01, 100.0, danger="simulated time runs at the new rate from now on"),
            Spec("body_state_rate", d.body_state_rate, "BodyState sample rate in simulated "
                 "time, 0 = off [Hz]", 0.0, 10000.0, read_only=True),
            Spec("robot_view", d.robot_view, "publish the robot's markers and TF with every "
                 "BodyState", read_only=True),
            Spec("command_timeout", d.command_timeout, "lockstep: longest wait for a command "
                 "[s, wall]", 0.001, 600.0),
            Spec("startup_timeout", d.startup_timeout, "longest wait for the subscribers "
                 "before starting [s, wall]", 0.0, 600.0, read_only=True),
            Spec("subscribers", d.subscribers, "ApexState subscribers to wait for before "
                 "starting [-]", 0, 32, read_only=True),
            Spec("on_fall", d.on_fall, "after a fall: stop the run or reset to the initial apex",
                 choices=("stop", "reset")),
        ]
        values = declare_parameters(self, specs, on_change=self.values_changed)
        refuse_sim_time(self, "the simulator is the source of /clock")
        # A reader outside the run matches too (writers are in the default partition as well).
        self.subscriber_nodes = frozenset(declare_string_array(
            self, "subscriber_nodes", "the nodes whose ApexState readers count as subscribers "
            "(none: every matched reader)"))
        self.scenario = s = with_scenario_values(s, values)
        self.settings = settings_from(d, values)
        self.diagnostics = NodeDiagnostics(self)
        self.realtime = self.settings.mode == "realtime"
        self.body_rate = self.settings.body_state_rate
        self.gravity = s.map_params().gravity
        self.rest_length = s.map_params().rest_length
        self.apex = s.initial
        self.stride = 0
        self.run_id = new_run_id()
        self.falls = 0
        self.last_command = s.fallback_command()
        plant_stride(s, self.apex, self.last_command, 0)  # compile/load the plant before timing
        self.legs = np.full(3 if s.plant == "slimpod" else 1, self.rest_length)
        self.received: dict[int, Command] = {}
        self.state = SimState.STARTING
        self.since = time.monotonic()
        self.controller_seen = False
        self.controller_writers = 0  # LegCommand writers matched with this node
        self.queue: list[Outgoing] = []
        self.wall0 = 0.0
        self.sim0 = 0.0
        self.deadline = 0.0
        self.clock_time = 0.0  # realtime: the latest /clock published
        self.finished: int | None = None
        self.stopping = False
        self.apex_pub = self.create_publisher(ApexState, topics.APEX, topics.GAIT_QOS)
        self.event_pub = self.create_publisher(GaitEvent, topics.GAIT_EVENT, topics.GAIT_QOS)
        self.event_batch_pub = self.create_publisher(GaitEventBatch, topics.GAIT_EVENT_BATCH,
                                                     topics.GAIT_QOS)
        self.body_pub = self.create_publisher(BodyState, topics.BODY_STATE, topics.STREAM_QOS)
        self.batch_pub = self.create_publisher(BodyStateBatch, topics.BODY_STATE_BATCH,
                                               topics.STREAM_QOS)
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK, topics.CLOCK_QOS)
        self.view = (RobotView(self, s) if self.settings.robot_view and self.body_rate > 0.0
                     else None)
        # Screened on their envelopes: a command of another run or stride is rejected undecoded.
        screened_subscription(
            self, LegCommand, topics.LEG_COMMAND, self.on_command,
            topics.RECENT_ANSWER_QOS, lambda m: self.command_problem(m.run_id, m.stride, m.stamp),
            lambda problem: self.diagnostics.count("rejected_command", problem),
            event_callbacks=SubscriptionEventCallbacks(matched=self.on_controller_matched))
        # Wall time, whatever the node's clock: the simulator drives /clock with this timer.
        self.create_timer(TICK if self.realtime else LOCKSTEP_TICK, self.tick,
                          clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"{s.plant} plant, scenario {s.name}, {s.strides} strides, "
                               f"{self.settings.mode} mode")

    def values_changed(self, changes: dict) -> str | None:
        try:
            scenario = with_scenario_values(self.scenario, changes)
            settings = settings_from(self.settings, changes)
        except PronkError as exc:
            return str(exc)
        if self.realtime and self.state in (SimState.FLIGHT, SimState.PLAYING):
            now = time.monotonic()  # the simulated time reached so far stays where it is
            self.sim0, self.wall0 = self.sim_now(now), now
        self.scenario, self.settings = scenario, settings
        return None

    # -- inputs ---------------------------------------------------------------------------
    def on_command(self, message: LegCommand) -> None:
        try:
            answer = command_answer_from_msg(message)
        except PronkError as exc:
            self.diagnostics.count("rejected_command",
                                   f"rejected LegCommand {message.stride}: {exc}")
            return
        self.controller_seen = True
        if self.state is SimState.DRAINING:
            self.finished = 0
            return
        if answer.stride != self.stride or self.state not in (SimState.WAITING, SimState.FLIGHT):
            self.diagnostics.count("late_command")
            return
        command = answer.command
        self.received[answer.stride] = command
        if self.state is SimState.WAITING:
            self.start_clock()
            self.run_stride(command)

    def on_controller_matched(self, info: QoSSubscriptionMatchedInfo) -> None:
        self.controller_writers = info.current_count

    def command_problem(self, run_id: int, stride: int, stamp: Time) -> str | None:
        """Why a command (its envelope) is not one of this run answering an apex published so
        far."""
        if run_id != self.run_id:
            return f"of run {run_id}, not of this run {self.run_id}"
        if stride > self.stride:
            return f"answers stride {stride}, not reached yet (at {self.stride})"
        if stride == self.stride and not same_stamp(stamp, time_msg(self.apex.time)):
            return "not stamped with the stamp of the apex it answers"
        return None

    def stop(self) -> None:
        self.stopping = True  # acted on by the next tick, outside the signal handler

    def subscribers_ready(self) -> bool:
        """``subscribers`` readers matched; with ``subscriber_nodes``, also a reader of each of
        those nodes in the graph and every reader in the graph matched, so one outside the run
        (a topic echo started first) cannot stand in for a run node that is not matched yet."""
        matched = self.apex_pub.get_subscription_count()
        if not self.subscriber_nodes:
            return matched >= self.settings.subscribers
        readers = self.get_subscriptions_info_by_topic(topics.APEX)
        present = {reader.node_name for reader in readers}
        return (self.subscriber_nodes <= present
                and matched >= max(self.settings.subscribers, len(readers)))

    # -- the clock ------------------------------------------------------------------------
    def tick(self) -> None:
        now = time.monotonic()
        if self.stopping and self.state is SimState.STARTING:
            self.finished = 0
            return
        if self.stopping and self.state in (SimState.WAITING, SimState.FLIGHT):
            self.finish()  # the current apex is the last one: its stride never starts
            return
        if self.state is SimState.STARTING:
            # Matched readers of our own publisher, not just graph entries: a reader in the graph
            # may not be matched yet, and would miss what is published before.
            ready = self.subscribers_ready()
            if ready or now - self.since > self.settings.startup_timeout:
                if not ready:
                    self.diagnostics.count("missed_startup", "starting without all subscribers")
                self.publish_apex()
            return
        if self.state is SimState.WAITING:
            gone = self.controller_seen and self.controller_writers == 0
            if gone or now - self.since > self.settings.command_timeout:
                self.diagnostics.count("missed_command", f"no command for apex {self.stride}: "
                                       "applying the previous one")
                self.start_clock()
                self.run_stride(self.last_command)
            return
        if self.state in (SimState.FLIGHT, SimState.PLAYING):
            self.play(self.sim_now(now))
        elif self.state is SimState.DRAINING and (now - self.since > DRAIN_TIMEOUT
                                           or self.stride in self.received
                                           or self.controller_writers == 0):
            self.finished = 0

    def start_clock(self) -> None:
        """Realtime: simulated time follows the wall clock from the current apex on."""
        if self.realtime:
            self.wall0, self.sim0 = time.monotonic(), self.apex.time
            self.deadline = self.apex.time

    def sim_now(self, wall: float) -> float:
        return self.sim0 + (wall - self.wall0) * self.settings.rate_factor

    def play(self, sim_time: float) -> None:
        """Realtime: publish what is due; take the command decision at the deadline."""
        # An overrun slips the clock back to the apex (publish_apex): /clock then holds until
        # simulated time passes what it showed, so it never runs backwards.
        self.clock_time = max(self.clock_time, sim_time)
        self.clock_pub.publish(Clock(clock=time_msg(self.clock_time)))
        if self.state is SimState.FLIGHT and sim_time >= self.deadline:
            command = self.received.get(self.stride)
            if command is None:
                self.diagnostics.count("missed_deadline", f"no command for apex {self.stride} "
                                       "by touchdown: applying the previous one")
                command = self.last_command
            self.run_stride(command)
        while self.queue and self.queue[0].time <= sim_time:
            self.queue.pop(0).publish()

    # -- the plant ------------------------------------------------------------------------
    def publish_apex(self, play: Callable[[], None] | None = None) -> None:
        """Publish the apex; lockstep: then ``play`` (the stride that led to it) and its clock."""
        self.apex_pub.publish(self.apex_message())
        self.since = time.monotonic()
        if not self.realtime or self.stride == 0:
            # Lockstep, and the first stride of a realtime run: the robot starts once the
            # controller has answered (the wall clock starts with that stride).
            if play is not None:
                # The readers the apex woke (the adapter, the controller) first: the stride
                # waits for their answer, not for what ``play`` publishes.
                os.sched_yield()
                play()
            if self.clock_pub.get_subscription_count():
                self.clock_pub.publish(Clock(clock=time_msg(self.apex.time)))
            self.state = SimState.WAITING
            return
        lag = self.sim_now(time.monotonic()) - self.apex.time
        if lag > OVERRUN_SLACK * self.settings.rate_factor:
            # The simulator itself fell behind the wall clock (not the controller): slip the
            # clock so the controller still gets its whole flight window, and count it.
            self.diagnostics.count("sim_overrun")
            self.wall0, self.sim0 = time.monotonic(), self.apex.time
        drop = max(self.apex.height - self.rest_length, 0.0)
        self.deadline = self.apex.time + math.sqrt(2.0 * drop / self.gravity)
        if self.body_rate > 0.0 and self.streamed():
            times = sample_times(self.apex.time, self.deadline, self.body_rate)
            samples = ballistic_samples(self.apex, self.gravity, times, self.legs)
            self.enqueue_samples(samples, self.view and self.view.messages(samples, self.stride))
        self.state = SimState.FLIGHT

    def run_stride(self, command: Command) -> None:
        start = self.apex
        try:
            result = plant_stride(self.scenario, start, command, self.stride,
                                  trajectory=self.body_rate > 0.0)
        except Exception as exc:  # noqa: BLE001  (one command must never kill the node)
            self.diagnostics.count("rejected_command", f"stride {self.stride}: the plant "
                                   f"failed on the command: {type(exc).__name__}: {exc}; "
                                   "applying the fallback command")
            command = self.scenario.fallback_command()
            result = plant_stride(self.scenario, start, command, self.stride,
                                  trajectory=self.body_rate > 0.0)
        self.last_command = command
        self.received.pop(self.stride, None)
        after = self.deadline if self.realtime else start.time
        end = result.next_apex.time if result.next_apex else result.events[-1].time
        if result.trajectory is not None and self.streamed():
            times = sample_times(after, end, self.body_rate)
            if self.realtime:
                samples = resample(result.trajectory, result.events, times)
                self.enqueue_samples(samples, self.view and self.view.messages(
                    samples, self.stride, result, command))
            elif len(times):
                self.enqueue_batch(result, command, times)
            self.legs = np.asarray(result.trajectory.leg_length[-1], dtype=float).reshape(-1)
        if self.realtime and self.event_pub.get_subscription_count():
            for event in result.events:
                self.enqueue(event.time, self.event_publisher(event, result))
        elif not self.realtime and self.event_batch_pub.get_subscription_count():
            self.enqueue(result.events[0].time, self.event_batch_publisher(result))
        self.diagnostics.count("strides")
        self.state = SimState.PLAYING
        if result.next_apex is None:
            self.enqueue(end, lambda: self.after_fall(result))
        elif self.realtime:
            self.enqueue(end, lambda: self.next_apex(result.next_apex))
        else:
            self.next_apex(result.next_apex, self.flush)  # the apex first, then the stride
        if not self.realtime:
            self.flush()

    def streamed(self) -> bool:
        """Whether the body state stream (this mode's) or the robot view has readers (else it is
        not built)."""
        views = self.view.publishers[:2] if self.view else ()
        stream = self.body_pub if self.realtime else self.batch_pub
        return any(p.get_subscription_count() for p in (stream, *views))

    def flush(self) -> None:
        while self.queue and self.finished is None:
            self.queue.pop(0).publish()

    def next_apex(self, apex: Apex, play: Callable[[], None] | None = None) -> None:
        """Go on to ``apex``; ``play`` (lockstep) publishes the stride that led to it: after
        the apex, or before the final one (the run ends on a complete stride)."""
        self.apex = apex
        self.stride += 1
        if self.stride >= self.scenario.strides or self.stopping:
            if play is not None:
                play()
            self.apex_pub.publish(self.apex_message())
            self.finish()
        else:
            self.publish_apex(play)

    def after_fall(self, result: StrideResult) -> None:
        self.falls += 1
        self.diagnostics.values["falls"] = self.falls  # the launcher's count (no event reader)
        assert result.failure is not None
        self.get_logger().error(f"fall in stride {self.stride}: {result.failure.value}")
        if self.settings.on_fall == "stop" or self.stopping:
            self.finish()
            return
        fall_time = result.events[-1].time
        initial = self.scenario.initial
        self.apex = Apex(initial.height, initial.speed, position=self.apex.position,
                         time=fall_time)
        self.stride += 1
        if self.stride >= self.scenario.strides:
            self.finish()
        else:
            self.publish_apex()

    def finish(self) -> None:
        """Stop once the final apex is answered (the process then waits for its readers'
        acknowledgements, `SuiteNode.unacknowledged`)."""
        self.state = SimState.DRAINING
        self.since = time.monotonic()

    # -- messages -------------------------------------------------------------------------
    def apex_message(self) -> ApexState:
        message = apex_msg(ApexSample(self.stride, self.apex))
        message.run_id = self.run_id
        return message

    def enqueue(self, sim_time: float, publish: Callable[[], None]) -> None:
        bisect.insort(self.queue, Outgoing(sim_time, publish), key=lambda item: item.time)

    def event_publisher(self, event, result: StrideResult) -> Callable[[], None]:
        """Realtime: publishes the event, built then."""
        stride = self.stride
        return lambda: self.event_pub.publish(gait_event_msg(event, stride, result.failure))

    def event_batch_publisher(self, result: StrideResult) -> Callable[[], None]:
        """Lockstep: publishes the stride's events in one message, built then (after the next
        apex is out)."""
        stride = self.stride
        return lambda: self.event_batch_pub.publish(
            gait_event_batch_cdr(result.events, stride, result.failure))

    def enqueue_samples(self, samples: BodySamples, views: list | None = None) -> None:
        """Realtime: a BodyState (and the robot view's markers and TF) per sample."""
        for i, message in enumerate(body_state_msgs(samples, self.stride)):
            self.enqueue(float(samples.time[i]),
                         self.sample_publisher(message, views[i] if views else None))

    def sample_publisher(self, message: BodyState,
                         view: tuple[bytes, bytes] | None) -> Callable[[], None]:
        def publish() -> None:
            self.body_pub.publish(message)
            if view:
                self.view.publish(*view)
        return publish

    def enqueue_batch(self, result: StrideResult, command: Command,
                      times: np.ndarray) -> None:
        """Lockstep: the stride's samples at ``times`` in one BodyStateBatch (and one of each
        view message), due at the first sample and built then: after the next apex is out, so
        the controller and the adapter work meanwhile."""
        stride = self.stride

        def publish() -> None:
            samples = resample(result.trajectory, result.events, times)
            if self.batch_pub.get_subscription_count():
                self.batch_pub.publish(body_state_batch_cdr(samples, stride))
            if self.view and any(p.get_subscription_count() for p in self.view.publishers[:2]):
                view = self.view.stride_messages(samples, stride, result, command)
                if view:
                    self.view.publish(*view)
        self.enqueue(float(times[0]), publish)

    def summary(self) -> str:
        return (f"pronk_sim: {self.stride} strides, {self.falls} falls, "
                f"{self.diagnostics.summary()}")


def main(args: list[str] | None = None) -> int:
    return spin_node(SimNode, "pronk_sim", args)


if __name__ == "__main__":
    sys.exit(main())
