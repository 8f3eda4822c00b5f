"""Playback core on a fake wall clock: timing, rate, pause, offsets, latched catch-up, clock,
loop, topic selection and remaps, read-ahead errors."""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Int32, String

from pronk_ros.bag.errors import BagFormatError
from pronk_ros.bag.player import (
    DEFAULT_DEPTH,
    PlaybackError,
    PlaybackOptions,
    PlaybackPlan,
    PlaybackTimeline,
    Player,
    ReadAhead,
    ScheduledMessage,
    parse_remap,
    playback_plan,
    playback_qos,
    scheduled_messages,
)
from pronk_ros.bag.qos import INFINITE_NS, QosProfile
from pronk_ros.bag.reader import TopicSummary, read_bag_summary
from pronk_ros.bag.schema import type_hash
from pronk_ros.bag.writer import BagWriter

T0 = 1_700_000_000_000_000_000
MS = 1_000_000
LATCHED = QosProfile(reliability="reliable", durability="transient_local")
VOLATILE = QosProfile(reliability="reliable", durability="volatile")
BEST_EFFORT = QosProfile(reliability="best_effort", durability="volatile")
#: /data: every 100 ms from 0 to 900 ms; /map (latched): at 0 and 500 ms; /count at 50 ms
#: steps; /clock (recorded) every 250 ms.
DATA_TIMES = [i * 100 * MS for i in range(10)]
MAP_TIMES = [0, 500 * MS]
COUNT_TIMES = [50 * MS + i * 200 * MS for i in range(5)]
CLOCK_TIMES = [i * 250 * MS for i in range(4)]


def _string(text: str) -> bytes:
    return serialize_message(String(data=text))


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from rosgraph_msgs.msg import Clock

    path = tmp_path_factory.mktemp("player") / "run"
    events: list[tuple[int, str, bytes]] = []
    events += [(t, "/data", _string(f"data {i}")) for i, t in enumerate(DATA_TIMES)]
    events += [(t, "/map", _string(f"map {i}")) for i, t in enumerate(MAP_TIMES)]
    events += [(t, "/count", serialize_message(Int32(data=i))) for i, t in
               enumerate(COUNT_TIMES)]
    events += [(t, "/clock", serialize_message(Clock())) for t in CLOCK_TIMES]
    with BagWriter(path) as writer:
        for topic, type_name, qos in (("/data", "std_msgs/msg/String", (VOLATILE,)),
                                      ("/map", "std_msgs/msg/String", (LATCHED, LATCHED)),
                                      ("/count", "std_msgs/msg/Int32", (BEST_EFFORT,)),
                                      ("/clock", "rosgraph_msgs/msg/Clock", (VOLATILE,))):
            writer.add_topic(topic, type_name, qos, type_hash(type_name))
        for t, topic, data in sorted(events, key=lambda e: e[0]):
            writer.write(topic, data, T0 + t, T0 + t)
    return path


class FakeClock:
    """Wall time that advances only when the player waits; actions fire at set times."""

    def __init__(self) -> None:
        self.t = 0.0
        self.actions: list[tuple[float, Callable[[], None]]] = []

    def now(self) -> float:
        return self.t

    def at(self, t: float, action: Callable[[], None]) -> None:
        self.actions.append((t, action))
        self.actions.sort(key=lambda a: a[0])

    def wait(self, condition: threading.Condition, timeout: float) -> None:
        target = self.t + max(timeout, 0.0)
        if self.actions and self.actions[0][0] <= target:
            when, action = self.actions.pop(0)
            self.t = max(self.t, when)
            action()
        else:
            self.t = target


class Recorder:
    """The publish callbacks: (fake wall time, topic, payload) and clock values."""

    def __init__(self, clock: FakeClock) -> None:
        self.clock = clock
        self.published: list[tuple[float, str, bytes]] = []
        self.clocks: list[tuple[float, int]] = []

    def publish(self, topic: str, data: bytes) -> None:
        self.published.append((self.clock.now(), topic, data))

    def publish_clock(self, bag_ns: int) -> None:
        self.clocks.append((self.clock.now(), bag_ns))

    def times(self, topic: str) -> list[float]:
        return [t for t, name, _ in self.published if name == topic]


def play(bag: Path, setup: Callable[[FakeClock, Player], None] | None = None,
         **options: object) -> tuple[Recorder, object]:
    clock = FakeClock()
    recorder = Recorder(clock)
    plan = playback_plan(read_bag_summary(bag), PlaybackOptions(**options))  # type: ignore[arg-type]
    player = Player(plan, recorder.publish, publish_clock=recorder.publish_clock, clock=clock)
    if setup is not None:
        setup(clock, player)
    return recorder, player.play()


def seconds(ns: list[int], rate: float = 1.0, shift: int = 0) -> list[float]:
    return [(t - shift) / 1e9 / rate for t in ns]


# -- timing -------------------------------------------------------------------------------
@pytest.mark.parametrize("rate", [1.0, 2.0, 0.5])
def test_messages_are_published_at_log_time_over_rate(bag: Path, rate: float) -> None:
    recorder, result = play(bag, rate=rate)
    assert recorder.times("/data") == pytest.approx(seconds(DATA_TIMES, rate), abs=1e-9)
    assert recorder.times("/count") == pytest.approx(seconds(COUNT_TIMES, rate), abs=1e-9)
    assert [d for _, n, d in recorder.published if n == "/data"] == \
        [_string(f"data {i}") for i in range(10)]
    assert result.messages == 10 + 2 + 5 + 4 and not result.stopped and result.loops == 1
    assert result.wall_s == pytest.approx(0.9 / rate)


def test_all_topics_come_in_log_time_order(bag: Path) -> None:
    recorder, _ = play(bag)
    times = [t for t, _, _ in recorder.published]
    assert times == sorted(times)
    assert [n for _, n, _ in recorder.published[:4]] == ["/data", "/map", "/clock", "/count"]


def test_pause_freezes_bag_time_and_resume_continues(bag: Path) -> None:
    def setup(clock: FakeClock, player: Player) -> None:
        clock.at(0.25, lambda: player.set_paused(True))
        clock.at(1.25, lambda: player.set_paused(False))

    recorder, _ = play(bag, setup)
    expected = [t if t < 0.25 else t + 1.0 for t in seconds(DATA_TIMES)]
    assert recorder.times("/data") == pytest.approx(expected, abs=1e-9)


def test_a_new_rate_plays_on_from_the_bag_time_reached(bag: Path) -> None:
    """Before: the rate was fixed at the start (`--rate` only)."""
    def setup(clock: FakeClock, player: Player) -> None:
        clock.at(0.25, lambda: player.set_rate(2.0))
        clock.at(0.55, lambda: player.set_paused(True))  # bag time 0.85 s
        clock.at(1.55, lambda: player.set_rate(0.5))  # paused: bag time stays put
        clock.at(2.0, lambda: player.set_paused(False))

    recorder, _ = play(bag, setup)
    expected = [t if t <= 0.25 else 0.25 + (t - 0.25) / 2 if t < 0.85 else 2.0 + (t - 0.85) / 0.5
                for t in seconds(DATA_TIMES)]
    assert recorder.times("/data") == pytest.approx(expected, abs=1e-9)
    with pytest.raises(PlaybackError, match="rate must be a finite number > 0"):
        Player(playback_plan(read_bag_summary(bag), PlaybackOptions()),
               lambda *_: None).set_rate(math.inf)


def test_seek_plays_on_from_another_bag_time_with_its_latched_messages(bag: Path) -> None:
    """Forward to 700 ms at 0.25 s (the latched /map of 500 ms is delivered again), then back
    before the start (held to it) at 0.4 s: the bag from its start."""
    def setup(clock: FakeClock, player: Player) -> None:
        clock.at(0.25, lambda: player.seek(T0 + 700 * MS))
        clock.at(0.4, lambda: player.seek(T0 - 10**9))

    recorder, result = play(bag, setup)
    expected = [0.0, 0.1, 0.2, 0.25, 0.35] + [0.4 + t for t in seconds(DATA_TIMES)]
    assert recorder.times("/data") == pytest.approx(expected, abs=1e-9)
    data = [d for _, n, d in recorder.published if n == "/data"]
    assert data[3:5] == [_string(f"data {i}") for i in (7, 8)]
    assert [d for _, n, d in recorder.published if n == "/map"] == [
        _string("map 0"), _string("map 1"), _string("map 0"), _string("map 1")]
    assert result.loops == 1 and result.catch_up == 1


def test_start_paused_publishes_nothing_until_resumed(bag: Path) -> None:
    def setup(clock: FakeClock, player: Player) -> None:
        assert player.paused
        clock.at(3.0, lambda: player.toggle_pause())

    recorder, _ = play(bag, setup, start_paused=True)
    assert recorder.times("/data") == pytest.approx([3.0 + t for t in seconds(DATA_TIMES)])


def test_start_offset_skips_earlier_messages_but_delivers_latched_ones(bag: Path) -> None:
    recorder, result = play(bag, start_offset_s=0.65)
    first_topic, first_payload = recorder.published[0][1:]
    # /map's last message before 650 ms (500 ms) comes first, at the start.
    assert (first_topic, first_payload) == ("/map", _string("map 1"))
    assert recorder.published[0][0] == 0.0
    assert result.catch_up == 1
    later = [t for t in DATA_TIMES if t >= 650 * MS]
    assert recorder.times("/data") == pytest.approx(seconds(later, shift=650 * MS), abs=1e-9)
    assert recorder.times("/count") == pytest.approx(
        seconds([t for t in COUNT_TIMES if t >= 650 * MS], shift=650 * MS), abs=1e-9)


def test_latched_message_at_the_offset_is_played_in_the_window(bag: Path) -> None:
    recorder, result = play(bag, start_offset_s=0.5)
    # "map 1" at exactly 500 ms is in the window; "map 0" is the catch-up before it.
    assert [(t, d) for t, n, d in recorder.published if n == "/map"] == [
        (0.0, _string("map 0")), (0.0, _string("map 1"))]
    assert result.catch_up == 1


def test_offset_after_the_end_still_delivers_latched(bag: Path) -> None:
    recorder, _ = play(bag, start_offset_s=5.0)
    assert [(n, d) for _, n, d in recorder.published] == [("/map", _string("map 1"))]


def test_playback_duration_ends_the_window(bag: Path) -> None:
    recorder, _ = play(bag, start_offset_s=0.2, playback_duration_s=0.25)
    assert recorder.times("/data") == pytest.approx([0.0, 0.1, 0.2])
    assert [d for _, n, d in recorder.published if n == "/map"] == [_string("map 0")]


def test_clock_carries_bag_time_at_its_rate_and_stands_still_while_paused(bag: Path) -> None:
    def setup(clock: FakeClock, player: Player) -> None:
        clock.at(0.5, lambda: player.set_paused(True))
        clock.at(1.0, lambda: player.set_paused(False))

    recorder, result = play(bag, setup, rate=2.0, clock_hz=10.0)
    assert "/clock" not in {n for _, n, _ in recorder.published}  # recorded clock not played
    assert ("/clock", "--clock publishes /clock from bag time instead") in result.skipped
    walls = [w for w, _ in recorder.clocks]
    assert walls[:5] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert all(b - a == pytest.approx(0.1) for a, b in zip(walls, walls[1:], strict=False))
    for wall, bag_ns in recorder.clocks:
        played = min(wall, 0.5) + max(wall - 1.0, 0.0)  # wall seconds not paused
        assert bag_ns == pytest.approx(T0 + played * 2.0 * 1e9, abs=1e3)
    assert result.clock_messages == len(recorder.clocks)


def test_loop_replays_until_stopped(bag: Path) -> None:
    def setup(clock: FakeClock, player: Player) -> None:
        clock.at(2.35, player.stop)

    recorder, result = play(bag, setup, loop=True, topics=("/data",))
    # A pass ends with the last message at 0.9 s, the next starts right away.
    expected = [p * 0.9 + t for p in range(3) for t in seconds(DATA_TIMES)]
    assert recorder.times("/data") == pytest.approx([t for t in expected if t < 2.35])
    assert result.stopped and result.loops == 2


def test_stop_cuts_a_pause_short(bag: Path) -> None:
    def setup(clock: FakeClock, player: Player) -> None:
        clock.at(10.0, player.stop)

    recorder, result = play(bag, setup, start_paused=True)
    assert recorder.published == [] and result.stopped


def test_delay_comes_before_playback(bag: Path) -> None:
    recorder, _ = play(bag, delay_s=1.5, topics=("/data",))
    assert recorder.times("/data")[0] == pytest.approx(1.5)


def test_timeline_maps_both_ways() -> None:
    timeline = PlaybackTimeline(T0, 4.0, 10.0)
    assert timeline.bag_ns(10.5) == T0 + 2_000_000_000
    assert timeline.wall_s(T0 + 2_000_000_000) == pytest.approx(10.5)
    timeline.pause(11.0)
    assert timeline.wall_s(T0) == math.inf and timeline.bag_ns(50.0) == T0 + 4_000_000_000
    timeline.resume(20.0)
    assert timeline.bag_ns(20.25) == T0 + 5_000_000_000


# -- selection ------------------------------------------------------------------------------
def test_plan_offers_the_recorded_qos(bag: Path) -> None:
    plan = playback_plan(read_bag_summary(bag), PlaybackOptions())
    qos = {t.name: t.qos for t in plan.topics}
    assert qos["/map"].durability == "transient_local" and plan.topics[1].latched
    assert qos["/data"].durability == "volatile" and qos["/data"].reliability == "reliable"
    assert qos["/count"].reliability == "best_effort"
    assert all(q.depth == DEFAULT_DEPTH and q.history == "keep_last" for q in qos.values())
    assert [t.name for t in plan.topics] == ["/data", "/map", "/count", "/clock"]
    assert plan.start_ns == T0 and plan.end_ns == T0 + 900 * MS


def test_playback_qos_keeps_what_all_publishers_offer() -> None:
    mixed = playback_qos([LATCHED, BEST_EFFORT])
    assert (mixed.reliability, mixed.durability) == ("best_effort", "volatile")
    spans = playback_qos([QosProfile(lifespan_ns=10**10, depth=5000, history="keep_all")] * 2)
    assert (spans.lifespan_ns, spans.depth, spans.history) == (10**10, 5000, "keep_all")
    differing = playback_qos([QosProfile(lifespan_ns=10**10), QosProfile()])
    assert differing.lifespan_ns == INFINITE_NS
    assert playback_qos([]) == QosProfile(depth=DEFAULT_DEPTH)


def test_topics_exclude_and_remap(bag: Path) -> None:
    summary = read_bag_summary(bag)
    plan = playback_plan(summary, PlaybackOptions(
        topics=("/data", "map", "/count"), exclude="^/cou", remaps=(parse_remap("data:=/x"),)))
    assert [(t.name, t.output) for t in plan.topics] == [("/data", "/x"), ("/map", "/map")]
    clock = FakeClock()
    recorder = Recorder(clock)
    Player(plan, recorder.publish, clock=clock).play()
    assert len(recorder.times("/x")) == 10 and len(recorder.times("/map")) == 2


def test_remap_may_merge_topics_of_one_type(bag: Path) -> None:
    plan = playback_plan(read_bag_summary(bag), PlaybackOptions(
        remaps=(("/data", "/all"), ("/map", "/all"))))
    merged = [t for t in plan.topics if t.output == "/all"]
    assert len(merged) == 2 and {t.qos.durability for t in merged} == {"volatile"}
    assert set(plan.outputs) == {"/all", "/count", "/clock"}


@pytest.mark.parametrize(("options", "message"), [
    (PlaybackOptions(topics=("/nope", "/data")), "unknown topic in --topics: /nope"),
    (PlaybackOptions(remaps=(("/nope", "/x"),)), "unknown topic in --remap: /nope"),
    (PlaybackOptions(remaps=(("/data", "/x"), ("/count", "/x"))), "of different types"),
    (PlaybackOptions(exclude="."), "nothing to play (every topic was filtered out)"),
])
def test_plan_errors_name_the_problem(bag: Path, options: PlaybackOptions,
                                      message: str) -> None:
    with pytest.raises(PlaybackError) as raised:
        playback_plan(read_bag_summary(bag), options)
    assert message in str(raised.value)
    assert "\n" not in str(raised.value)


def test_unplayable_topics_are_skipped_with_their_reason(bag: Path) -> None:
    def unplayable(topic: TopicSummary) -> str | None:
        return "not installed" if topic.metadata.type.endswith("Int32") else None

    plan = playback_plan(read_bag_summary(bag), PlaybackOptions(), unplayable)
    assert "/count" not in {t.name for t in plan.topics}
    assert plan.skipped == (("/count", "not installed"),)
    with pytest.raises(PlaybackError, match=r"nothing to play \(/count: not installed\)"):
        playback_plan(read_bag_summary(bag), PlaybackOptions(topics=("/count",)), unplayable)


@pytest.mark.parametrize("options", [
    {"rate": 0.0}, {"rate": -1.0}, {"rate": math.inf}, {"start_offset_s": -1.0},
    {"playback_duration_s": 0.0}, {"clock_hz": 0.0}, {"read_ahead": 0}, {"exclude": "("},
    {"delay_s": -1.0},
])
def test_invalid_options_are_refused(options: dict[str, object]) -> None:
    with pytest.raises(PlaybackError):
        PlaybackOptions(**options)  # type: ignore[arg-type]


@pytest.mark.parametrize("text", ["/a", ":=/b", "/a:="])
def test_bad_remap_is_refused(text: str) -> None:
    with pytest.raises(PlaybackError, match="must look like"):
        parse_remap(text)


# -- reading --------------------------------------------------------------------------------
def test_read_ahead_bounds_the_queue_and_hands_over_errors() -> None:
    produced: list[int] = []

    def source():
        for i in range(10):
            produced.append(i)
            yield i
        raise BagFormatError("chunk 3 is corrupt")

    reader = ReadAhead(source(), 3)  # type: ignore[arg-type]
    items = iter(reader)
    assert next(items) == 0
    deadline = threading.Event()
    deadline.wait(0.2)
    assert len(produced) <= 5  # the consumer took 1, the queue holds 3, one may be in hand
    with pytest.raises(BagFormatError, match="chunk 3"):
        list(items)
    reader.close()


def test_scheduled_messages_of_a_corrupt_bag_raise_a_format_error(bag: Path,
                                                                  tmp_path: Path) -> None:
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(bag, copy)
    storage = copy / "run_0.mcap"
    data = bytearray(storage.read_bytes())
    middle = len(data) // 3
    data[middle:middle + 64] = b"\xff" * 64
    storage.write_bytes(bytes(data))
    plan = PlaybackPlan(copy, playback_plan(read_bag_summary(bag), PlaybackOptions()).topics,
                        T0, T0 + 10**9, PlaybackOptions())
    with pytest.raises(BagFormatError):
        list(ReadAhead(scheduled_messages(plan), 10))


def test_scheduled_messages_mark_the_catch_up(bag: Path) -> None:
    plan = playback_plan(read_bag_summary(bag), PlaybackOptions(start_offset_s=0.6))
    items: list[ScheduledMessage] = list(scheduled_messages(plan))
    assert [(i.message.topic, i.catch_up) for i in items[:2]] == [("/map", True),
                                                                   ("/data", False)]
    assert all(not i.catch_up for i in items[1:])
