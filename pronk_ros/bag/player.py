"""Playback of a bag in recorded time: what `ros2 bag play` does, without a ROS graph.

The ROS shell (`pronk_ros.ros.player_node`) only creates publishers; everything else is here:

* Selection (`playback_plan`): `--topics`, `--exclude`, `--remap`, topics whose type cannot be
  published (the shell says which), and with `--clock` the recorded /clock (two clocks would
  fight). Each played topic offers the QoS its recorded publishers offered (`playback_qos`).
* Timing (`PlaybackTimeline`, `Player`): a message is published when the wall time since the
  start, times the rate, reaches its log time minus the window start; pausing freezes bag time.
  The rate can change and playback can seek to another bag time while it plays (ros2 bag
  play's `set_rate` and `seek`): bag time goes on from where it is at the new rate, or from the
  new time, whose latched messages are delivered again as at a start offset.
  `/clock` carries the current bag time at a fixed wall rate, also while paused.
* Latched topics: for each transient-local topic, the last message before the start offset is
  published at the start (rosbag2 skips it, so late-joining nodes never get their map or
  parameters).
* Read-ahead: a thread reads and decompresses up to `read_ahead` messages ahead, so storage
  never delays a message due now.
"""

from __future__ import annotations

import math
import queue
import re
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import TracebackType
from typing import Generic, Protocol, TypeVar, cast

from pronk_ros.bag.errors import BagError
from pronk_ros.bag.qos import INFINITE_NS, QosProfile
from pronk_ros.bag.reader import (
    BagMessage,
    BagSummary,
    TopicSummary,
    absolute_name,
    read_messages,
    select_topics,
    unknown_names,
)

#: KEEP_LAST depth the player offers at least: the graph reports recorded depths as 0, and a
#: reliable burst at a high rate must fit the writer's history.
DEFAULT_DEPTH = 1000
DEFAULT_CLOCK_HZ = 40.0
DEFAULT_READ_AHEAD = 1000
CLOCK_TOPIC = "/clock"
#: Longest a waiting player sleeps before looking again at stop/pause [s, wall].
_MAX_WAIT = 0.1
_T = TypeVar("_T")


class PlaybackError(BagError, ValueError):
    """Playback options that do not fit the bag (unknown topic, bad regex or remap)."""


@dataclass(frozen=True)
class PlaybackOptions:
    """What `pronk bag play` was asked to do (times in s of bag time unless noted)."""

    rate: float = 1.0
    loop: bool = False
    start_offset_s: float = 0.0
    #: Play at most this much bag time after the start offset; None = to the end.
    playback_duration_s: float | None = None
    #: Play only these topics (bag names); empty = all.
    topics: tuple[str, ...] = ()
    #: Do not play topics this regex finds in the name.
    exclude: str = ""
    #: (bag topic, published name) pairs.
    remaps: tuple[tuple[str, str], ...] = ()
    #: Publish /clock from bag time at this wall rate [Hz]; None = no clock.
    clock_hz: float | None = None
    start_paused: bool = False
    read_ahead: int = DEFAULT_READ_AHEAD
    #: Wall time to wait before playing [s], e.g. for subscribers to be discovered.
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        if not (self.rate > 0 and math.isfinite(self.rate)):
            raise PlaybackError(f"rate must be a finite number > 0; got {self.rate!r}")
        if not (self.start_offset_s >= 0 and math.isfinite(self.start_offset_s)):
            raise PlaybackError(f"start offset must be >= 0 s; got {self.start_offset_s!r}")
        if self.playback_duration_s is not None and not self.playback_duration_s > 0:
            raise PlaybackError(f"playback duration must be > 0 s; got "
                                f"{self.playback_duration_s!r}")
        if self.clock_hz is not None and not (self.clock_hz > 0
                                              and math.isfinite(self.clock_hz)):
            raise PlaybackError(f"clock rate must be a finite number > 0 Hz; got "
                                f"{self.clock_hz!r}")
        if self.read_ahead < 1:
            raise PlaybackError(f"read-ahead must be >= 1 message; got {self.read_ahead}")
        if not self.delay_s >= 0:
            raise PlaybackError(f"delay must be >= 0 s; got {self.delay_s!r}")
        try:
            re.compile(self.exclude)
        except re.error as exc:
            raise PlaybackError(f"invalid --exclude regex {self.exclude!r}: {exc}") from None


@dataclass(frozen=True)
class PlayedTopic:
    """A bag topic as it is played: published under `output` with the player's `qos`."""

    name: str
    output: str
    type_name: str
    qos: QosProfile
    message_count: int

    @property
    def latched(self) -> bool:
        return self.qos.durability == "transient_local"


@dataclass(frozen=True)
class PlaybackPlan:
    """Which topics to play, under which names, and the window of bag time (ns, inclusive)."""

    bag: Path
    topics: tuple[PlayedTopic, ...]
    start_ns: int
    end_ns: int
    options: PlaybackOptions
    #: (bag topic, why it is not played) for topics the selection kept but cannot be played.
    skipped: tuple[tuple[str, str], ...] = ()
    #: The bag's first log time (a seek goes no earlier); None: the window start.
    bag_start_ns: int | None = None

    @property
    def first_ns(self) -> int:
        """The earliest bag time playback may seek to."""
        return self.start_ns if self.bag_start_ns is None else self.bag_start_ns

    @property
    def outputs(self) -> dict[str, PlayedTopic]:
        """Published name -> the first played topic published there (its type and QoS)."""
        outputs: dict[str, PlayedTopic] = {}
        for topic in self.topics:
            outputs.setdefault(topic.output, topic)
        return outputs


def playback_qos(offered: Sequence[QosProfile]) -> QosProfile:
    """The QoS to publish with: what every recorded publisher offered, as far as they agree.

    Reliable unless a publisher was best effort, transient-local only if all were (a latched
    publisher serves volatile readers too), keep-all only if all were, depth at least
    DEFAULT_DEPTH; deadline, lifespan and liveliness are kept when all publishers agree. No
    recorded profile (a bag from another tool): reliable, volatile.
    """
    reliable = all(p.reliability != "best_effort" for p in offered)
    latched = bool(offered) and all(p.durability == "transient_local" for p in offered)
    keep_all = bool(offered) and all(p.history == "keep_all" for p in offered)
    return QosProfile(
        history="keep_all" if keep_all else "keep_last",
        depth=max([DEFAULT_DEPTH, *(p.depth for p in offered)]),
        reliability="reliable" if reliable else "best_effort",
        durability="transient_local" if latched else "volatile",
        deadline_ns=_agreed((p.deadline_ns for p in offered), INFINITE_NS),
        lifespan_ns=_agreed((p.lifespan_ns for p in offered), INFINITE_NS),
        liveliness=_agreed((p.liveliness for p in offered), "automatic"),
        liveliness_lease_duration_ns=_agreed(
            (p.liveliness_lease_duration_ns for p in offered), INFINITE_NS),
    )


def _agreed(values: Iterable[_T], default: _T) -> _T:
    distinct = set(values)
    return distinct.pop() if len(distinct) == 1 else default


def parse_remap(text: str) -> tuple[str, str]:
    """`old:=new` as (old, new), both absolute."""
    old, sep, new = text.partition(":=")
    if not sep or not old.strip() or not new.strip():
        raise PlaybackError(f"remap {text!r} must look like /old:=/new")
    return absolute_name(old.strip()), absolute_name(new.strip())


def playback_plan(summary: BagSummary, options: PlaybackOptions,
                  unplayable: Callable[[TopicSummary], str | None] = lambda topic: None,
                  ) -> PlaybackPlan:
    """Select and name the topics to play and the window of bag time.

    `unplayable(topic)` says why a topic cannot be published (e.g. its type is not
    installed), or None. Raises PlaybackError for an unknown topic in `options.topics` or
    `options.remaps`, a remap that merges topics of different types, or nothing left to play.
    """
    by_name = {t.metadata.name: t for t in summary.topics}
    for kind, names in (("--topics", options.topics),
                        ("--remap", [old for old, _ in options.remaps])):
        if unknown := unknown_names(summary.topics, names):
            raise PlaybackError(f"unknown topic{'s' if len(unknown) > 1 else ''} in {kind}: "
                                f"{', '.join(unknown)} (the bag has {', '.join(by_name)})")
    remaps = dict(options.remaps)
    selected = select_topics(summary.topics, options.topics, options.exclude)
    skipped: list[tuple[str, str]] = []
    playable: list[TopicSummary] = []
    for topic in selected:
        name = topic.metadata.name
        reason = unplayable(topic)
        if reason is None and topic.metadata.serialization_format != "cdr":
            reason = f"serialization format {topic.metadata.serialization_format!r} is not cdr"
        if reason is None and options.clock_hz is not None and \
                remaps.get(name, name) == CLOCK_TOPIC:
            reason = "--clock publishes /clock from bag time instead"
        if reason is None:
            playable.append(topic)
        else:
            skipped.append((name, reason))
    if not playable:
        why = "; ".join(f"{n}: {r}" for n, r in skipped) or "every topic was filtered out"
        raise PlaybackError(f"nothing to play ({why})")
    by_output: dict[str, list[TopicSummary]] = {}
    for topic in playable:
        by_output.setdefault(remaps.get(topic.metadata.name, topic.metadata.name), []).append(
            topic)
    played = []
    for output, group in by_output.items():
        types = {t.metadata.type for t in group}
        if len(types) > 1:
            raise PlaybackError(f"--remap publishes {', '.join(t.metadata.name for t in group)}"
                                f" of different types ({', '.join(sorted(types))}) on {output}")
        qos = playback_qos([p for t in group for p in t.metadata.offered_qos_profiles])
        played += [PlayedTopic(t.metadata.name, output, t.metadata.type, qos, t.message_count)
                   for t in group]
    order = {t.metadata.name: i for i, t in enumerate(summary.topics)}
    played.sort(key=lambda t: order[t.name])
    start = summary.start_ns + round(options.start_offset_s * 1e9)
    end = (summary.end_ns if options.playback_duration_s is None
           else start + round(options.playback_duration_s * 1e9))
    return PlaybackPlan(summary.path, tuple(played), start, end, options, tuple(skipped),
                        summary.start_ns)


@dataclass(frozen=True)
class ScheduledMessage:
    """A message to publish; `catch_up` = a latched message from before the window start."""

    message: BagMessage
    catch_up: bool = False


def scheduled_messages(plan: PlaybackPlan) -> Iterator[ScheduledMessage]:
    """The plan's messages in log-time order: first the last message before the window of each
    latched topic (`catch_up`), then every message of the window."""
    latched = {t.name for t in plan.topics if t.latched}
    last_before: dict[str, BagMessage] = {}
    caught_up = False
    for message in read_messages(plan.bag, topics={t.name for t in plan.topics}):
        if message.log_time_ns < plan.start_ns:
            if message.topic in latched:
                last_before[message.topic] = message
            continue
        if not caught_up:
            yield from _catch_up(last_before)
            caught_up = True
        if message.log_time_ns > plan.end_ns:
            return  # storage files are split in time order: nothing later is in the window
        yield ScheduledMessage(message)
    if not caught_up:
        yield from _catch_up(last_before)


def _catch_up(last_before: Mapping[str, BagMessage]) -> Iterator[ScheduledMessage]:
    for message in sorted(last_before.values(), key=lambda m: m.log_time_ns):
        yield ScheduledMessage(message, catch_up=True)


class ReadAhead(Generic[_T]):
    """Iterate `source` in a background thread, at most `size` items ahead of the consumer.

    An exception of the source is raised in the consumer when it reaches that point.
    """

    _END = object()

    def __init__(self, source: Iterable[_T], size: int) -> None:
        self._queue: queue.Queue[object] = queue.Queue(maxsize=size)
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._fill, args=(iter(source),), daemon=True,
                                        name="bag read-ahead")
        self._thread.start()

    def _put(self, item: object) -> bool:
        while not self._closed.is_set():
            try:
                self._queue.put(item, timeout=_MAX_WAIT)
                return True
            except queue.Full:
                continue
        return False

    def _fill(self, source: Iterator[_T]) -> None:
        try:
            for item in source:
                if not self._put(item):
                    return
        except BaseException as exc:  # handed to the consumer, raised there
            self._put(exc)
            return
        finally:
            close = getattr(source, "close", None)
            if close is not None:
                close()  # releases the storage file at once, also when stopped early
        self._put(self._END)

    def __iter__(self) -> Iterator[_T]:
        while True:
            item = self._queue.get()
            if item is self._END:
                return
            if isinstance(item, BaseException):
                raise item
            yield cast(_T, item)

    def close(self) -> None:
        self._closed.set()
        self._thread.join(timeout=5.0)

    def __enter__(self) -> ReadAhead[_T]:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()


class PlaybackTimeline:
    """Bag time <-> wall time at a rate, with pauses (bag time in ns, wall time in s)."""

    def __init__(self, start_ns: int, rate: float, now_s: float, *, paused: bool = False) -> None:
        self.rate = rate
        self.paused = paused
        self._bag_anchor_ns = start_ns
        self._wall_anchor_s = now_s

    def bag_ns(self, now_s: float) -> int:
        """The bag time being played at wall time `now_s`."""
        if self.paused:
            return self._bag_anchor_ns
        return self._bag_anchor_ns + round((now_s - self._wall_anchor_s) * self.rate * 1e9)

    def wall_s(self, bag_ns: int) -> float:
        """When bag time `bag_ns` is due (inf while paused)."""
        if self.paused:
            return math.inf
        return self._wall_anchor_s + (bag_ns - self._bag_anchor_ns) / (self.rate * 1e9)

    def pause(self, now_s: float) -> None:
        if not self.paused:
            self._bag_anchor_ns = self.bag_ns(now_s)
            self.paused = True

    def resume(self, now_s: float) -> None:
        if self.paused:
            self._wall_anchor_s = now_s
            self.paused = False


class WallClock(Protocol):
    """Monotonic wall time and waiting on a condition (a fake one makes tests exact)."""

    def now(self) -> float: ...

    def wait(self, condition: threading.Condition, timeout: float) -> None: ...


class MonotonicClock:
    """The real wall clock."""

    def now(self) -> float:
        return time.monotonic()

    def wait(self, condition: threading.Condition, timeout: float) -> None:
        condition.wait(timeout)


@dataclass(frozen=True)
class PlaybackResult:
    """What a playback published; `wall_s` runs from the first to the last publication."""

    published: Mapping[str, int]
    catch_up: int
    loops: int
    wall_s: float
    stopped: bool
    clock_messages: int = 0
    skipped: tuple[tuple[str, str], ...] = field(default=())

    @property
    def messages(self) -> int:
        return sum(self.published.values())


class Player:
    """Play a PlaybackPlan through `publish(output_topic, cdr_bytes)`.

    `publish_clock(bag_ns)` (with `options.clock_hz`) is called at the start of each pass and
    then every 1/clock_hz s of wall time. `set_paused`, `toggle_pause`, `set_rate`, `seek` and
    `stop` may be called from any thread (a service, a keyboard reader, a signal handler's
    thread).
    """

    def __init__(self, plan: PlaybackPlan, publish: Callable[[str, bytes], None], *,
                 publish_clock: Callable[[int], None] | None = None,
                 clock: WallClock | None = None,
                 on_pause: Callable[[bool, int], None] | None = None) -> None:
        if plan.options.clock_hz is not None and publish_clock is None:
            raise PlaybackError("clock_hz is set but nothing publishes the clock")
        self.plan = plan
        self._publish = publish
        self._publish_clock = publish_clock
        self._clock: WallClock = clock or MonotonicClock()
        self._on_pause = on_pause
        self._condition = threading.Condition(threading.RLock())
        self._timeline = PlaybackTimeline(plan.start_ns, plan.options.rate, self._clock.now(),
                                          paused=plan.options.start_paused)
        self._stopped = False
        self._rate = plan.options.rate
        self._seek_ns: int | None = None
        self._next_tick = math.inf
        self._clock_messages = 0
        self._outputs = {t.name: t.output for t in plan.topics}

    # -- control (any thread) ----------------------------------------------------------------
    @property
    def paused(self) -> bool:
        with self._condition:
            return self._timeline.paused

    def bag_time_ns(self) -> int:
        """The bag time being played now."""
        with self._condition:
            return self._timeline.bag_ns(self._clock.now())

    def set_paused(self, paused: bool) -> bool:
        """Pause or resume; True if that changed the state."""
        with self._condition:
            if paused == self._timeline.paused:
                return False
            now = self._clock.now()
            if paused:
                self._timeline.pause(now)
            else:
                self._timeline.resume(now)
            self._condition.notify_all()
            bag_ns = self._timeline.bag_ns(now)
        if self._on_pause is not None:
            self._on_pause(paused, bag_ns)
        return True

    def toggle_pause(self) -> bool:
        """Pause if playing, resume if paused; the new paused state."""
        with self._condition:
            paused = not self._timeline.paused
            self.set_paused(paused)
            return paused

    @property
    def rate(self) -> float:
        with self._condition:
            return self._rate

    def set_rate(self, rate: float) -> None:
        """Play on at `rate` bag seconds per wall second from the bag time reached now."""
        if not (rate > 0 and math.isfinite(rate)):
            raise PlaybackError(f"rate must be a finite number > 0; got {rate!r}")
        with self._condition:
            now = self._clock.now()
            self._timeline = PlaybackTimeline(self._timeline.bag_ns(now), rate, now,
                                              paused=self._timeline.paused)
            self._rate = rate
            self._condition.notify_all()

    def seek(self, bag_ns: int) -> int:
        """Play on from bag time `bag_ns`, held between the bag's start and the window's end;
        the bag time it goes to."""
        target = min(max(bag_ns, self.plan.first_ns), self.plan.end_ns)
        with self._condition:
            self._seek_ns = target
            self._condition.notify_all()
        return target

    def stop(self) -> None:
        """End playback as soon as possible (the current wait is cut short)."""
        with self._condition:
            self._stopped = True
            self._condition.notify_all()

    # -- playback (one thread) ---------------------------------------------------------------
    def play(self) -> PlaybackResult:
        """Play the plan (again and again with `loop`) until done or stopped."""
        options = self.plan.options
        published = {t.output: 0 for t in self.plan.topics}
        catch_up = 0
        loops = 0
        first = last = None
        if options.delay_s and not self._sleep(options.delay_s):
            return self._result(published, catch_up, loops, 0.0)
        start = self.plan.start_ns
        while not self._stopped:
            window = replace(self.plan, start_ns=start)
            with ReadAhead(scheduled_messages(window), options.read_ahead) as messages:
                for index, item in enumerate(messages):
                    if index == 0:
                        self._restart(start)
                    message = item.message
                    due = start if item.catch_up else message.log_time_ns
                    if not self._wait_until(due):
                        break
                    output = self._outputs[message.topic]
                    self._publish(output, message.data)
                    last = self._clock.now()
                    first = last if first is None else first
                    published[output] += 1
                    catch_up += item.catch_up
            with self._condition:
                seek, self._seek_ns = self._seek_ns, None
            if self._stopped:
                break
            if seek is not None:
                start = seek  # the same pass, on from there
                continue
            start = self.plan.start_ns
            loops += 1
            if not options.loop:
                break
        wall = 0.0 if first is None or last is None else last - first
        return self._result(published, catch_up, loops, wall)

    def _restart(self, start_ns: int) -> None:
        """Start a pass or a seek: `start_ns` is due now (a pause carries over)."""
        with self._condition:
            now = self._clock.now()
            self._timeline = PlaybackTimeline(start_ns, self._rate, now,
                                              paused=self._timeline.paused)
            self._next_tick = now if self.plan.options.clock_hz is not None else math.inf

    def _result(self, published: dict[str, int], catch_up: int, loops: int,
                wall: float) -> PlaybackResult:
        return PlaybackResult(published, catch_up, loops, wall, self._stopped,
                              self._clock_messages, self.plan.skipped)

    def _tick(self, now: float) -> None:
        """Publish the clock if a tick is due (called with the lock held)."""
        hz = self.plan.options.clock_hz
        if hz is None or now < self._next_tick:
            return
        assert self._publish_clock is not None
        self._publish_clock(self._timeline.bag_ns(now))
        self._clock_messages += 1
        self._next_tick += 1.0 / hz
        if self._next_tick <= now:  # skip ticks missed while busy rather than bursting them
            self._next_tick = now + 1.0 / hz

    def _wait_until(self, bag_ns: int) -> bool:
        """Wait (ticking the clock) until `bag_ns` is due; False if stopped or asked to seek
        meanwhile."""
        with self._condition:
            while not self._stopped and self._seek_ns is None:
                now = self._clock.now()
                self._tick(now)
                due = self._timeline.wall_s(bag_ns)
                if now >= due:
                    return True
                self._clock.wait(self._condition, min(due, self._next_tick, now + _MAX_WAIT)
                                 - now)
            return False

    def _sleep(self, seconds: float) -> bool:
        """Wait `seconds` of wall time; False if stopped meanwhile."""
        with self._condition:
            end = self._clock.now() + seconds
            while not self._stopped and (now := self._clock.now()) < end:
                self._clock.wait(self._condition, min(end - now, _MAX_WAIT))
            return not self._stopped
