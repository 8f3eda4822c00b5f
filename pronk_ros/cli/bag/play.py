"""Publish a bag's messages on the live graph in recorded time (like ros2 bag play).

Each topic is published with the QoS its recorded publishers offered; latched topics also get
their last message from before --start-offset. Pause and resume with the space key (on a
terminal) or the service /pronk_player/pause (std_srvs/srv/SetBool: true pauses, false
resumes); the up and down arrow keys change the rate by 10 % (as in ros2 bag play); the
parameters `rate` and `start_offset` of /pronk_player change the rate and seek while playing.
Topics whose type is not installed are skipped with a warning. Exit 0 when done or stopped by
Ctrl-C, 1 on a bag or option error.
"""

from __future__ import annotations

import argparse
import os
import select
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from pronk_ros.bag.player import (
    DEFAULT_CLOCK_HZ,
    DEFAULT_READ_AHEAD,
    PlaybackOptions,
    PlaybackPlan,
    PlaybackResult,
    parse_remap,
)
from pronk_ros.cli.arguments import (
    exact_names,
    non_negative_float,
    non_negative_int,
    port_number,
    positive_float,
    positive_int,
    refuse,
)
from pronk_ros.core.errors import PronkError
from pronk_ros.ros.foxglove_live import DEFAULT_PORT

if TYPE_CHECKING:
    from pronk_ros.bag.player import Player

PROG = "pronk bag play"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="bag directory (with metadata.yaml) or .mcap file")
    parser.add_argument("-r", "--rate", type=positive_float, default=1.0,
                        help="bag seconds per wall second (default 1)")
    parser.add_argument("-l", "--loop", action="store_true", help="play again and again")
    parser.add_argument("--start-offset", type=non_negative_float, default=0.0, metavar="S",
                        help="start S seconds of bag time after the bag's start")
    parser.add_argument("--playback-duration", type=positive_float, metavar="S",
                        help="play at most S seconds of bag time")
    parser.add_argument("--topics", nargs="+", default=[], metavar="T",
                        help="play only these topics")
    parser.add_argument("-e", "--regex", default="", metavar="REGEX",
                        help="also play the topics this regex finds in the name")
    parser.add_argument("-x", "--exclude", "--exclude-regex", dest="exclude", default="",
                        metavar="REGEX", help="do not play topics this regex finds in the name")
    parser.add_argument("--exclude-topics", nargs="+", default=[], metavar="T",
                        help="do not play these topics")
    parser.add_argument("--playback-until-sec", type=non_negative_float, metavar="S",
                        help="stop before this bag timestamp [s since the epoch]")
    parser.add_argument("--playback-until-nsec", type=non_negative_int, metavar="NS",
                        help="stop before this bag timestamp [ns since the epoch]")
    parser.add_argument("-m", "--remap", nargs="+", default=[], metavar="OLD:=NEW",
                        help="publish topic OLD as NEW")
    parser.add_argument("--clock", nargs="?", type=positive_float, const=DEFAULT_CLOCK_HZ,
                        metavar="HZ", help="publish /clock from bag time at HZ (default "
                        f"{DEFAULT_CLOCK_HZ:g}) for use_sim_time nodes; the recorded /clock "
                        "is then not played")
    parser.add_argument("-p", "--start-paused", action="store_true",
                        help="start paused (resume with space or the pause service)")
    parser.add_argument("--read-ahead", "--read-ahead-queue-size", dest="read_ahead",
                        type=positive_int, default=DEFAULT_READ_AHEAD, metavar="N",
                        help=f"messages read ahead of playback (default {DEFAULT_READ_AHEAD})")
    parser.add_argument("-d", "--delay", type=non_negative_float, default=0.0, metavar="S",
                        help="wait S wall seconds before playing (for discovery)")
    parser.add_argument("--foxglove", nargs="?", type=port_number, const=DEFAULT_PORT,
                        metavar="PORT", help="also serve what is played live to Foxglove on "
                        f"ws://127.0.0.1:PORT (default {DEFAULT_PORT})")
    parser.add_argument("--disable-keyboard-controls", action="store_true",
                        help="do not read the space key from the terminal")
    refuse(parser, "--qos-profile-overrides-path",
           reason="each topic is published with the QoS its recorded publishers offered")
    refuse(parser, "--services", "--exclude-services", reason="service events are not recorded")
    refuse(parser, "--storage-config-file", reason="the reader has no storage options")
    refuse(parser, "--message-order", reason="messages play in receive (log) time order")
    refuse(parser, "--wait-for-all-acked", "--disable-loan-message",
           reason="not implemented in pronk bag play")


def playback_options(args: argparse.Namespace) -> PlaybackOptions:
    """The core's options from the parsed command line (-e and --playback-until-* read the
    bag's summary: its topic names, its start)."""
    topics, duration = list(args.topics), args.playback_duration
    until_ns = [t for t in (args.playback_until_nsec, args.playback_until_sec and
                            round(args.playback_until_sec * 1e9)) if t]
    if args.regex or until_ns:
        import re

        from pronk_ros.bag.reader import read_bag_summary

        summary = read_bag_summary(args.bag)
        if args.regex:
            found = [t.metadata.name for t in summary.topics
                     if re.search(args.regex, t.metadata.name)]
            if not found:
                raise PronkError(f"-e {args.regex!r}: no topic of {args.bag} matches")
            topics += found
        if until_ns:
            first = min(f.start_ns for f in summary.files) + round(args.start_offset * 1e9)
            left = (min(until_ns) - first) * 1e-9
            if left <= 0.0:
                raise PronkError("--playback-until-*: that time is not after the start of "
                                 f"playback ({_seconds(first)})")
            duration = left if duration is None else min(duration, left)
    exclude = "|".join(filter(None, [args.exclude, exact_names(args.exclude_topics)]))
    return PlaybackOptions(
        rate=args.rate, loop=args.loop, start_offset_s=args.start_offset,
        playback_duration_s=duration, topics=tuple(dict.fromkeys(topics)),
        exclude=exclude, remaps=tuple(parse_remap(r) for r in args.remap),
        clock_hz=args.clock, start_paused=args.start_paused, read_ahead=args.read_ahead,
        delay_s=args.delay)


@contextmanager
def no_controls(player: Player) -> Iterator[None]:
    """--disable-keyboard-controls: the terminal is left alone."""
    yield


#: Keys read on a terminal: space, up arrow, down arrow (as ros2 bag play reads them).
PAUSE, FASTER, SLOWER = b" ", b"\x1b[A", b"\x1b[B"
RATE_STEP = 0.1  # one arrow key press: the rate times 1.1 or 0.9


def press(player: Player, keys: bytes) -> None:
    """Act on the keys read from the terminal: pause, or the rate up or down 10 %."""
    from pronk_ros.ros.player_node import MAX_RATE, MIN_RATE

    at = 0
    while at < len(keys):
        if keys.startswith(PAUSE, at):
            player.toggle_pause()
            at += len(PAUSE)
        elif keys.startswith((FASTER, SLOWER), at):
            faster = keys.startswith(FASTER, at)
            rate = player.rate * (1 + RATE_STEP if faster else 1 - RATE_STEP)
            player.set_rate(min(max(rate, MIN_RATE), MAX_RATE))
            print(f"{PROG}: rate {player.rate:.3g}", file=sys.stderr, flush=True)
            at += len(FASTER)
        else:
            at += 1


@contextmanager
def keyboard_controls(player: Player) -> Iterator[None]:
    """While stdin is a terminal: space toggles pause, the arrows up and down change the rate
    (cbreak mode, restored afterwards)."""
    if not sys.stdin.isatty():
        yield
        return
    import termios
    import tty

    fd = sys.stdin.fileno()
    saved = termios.tcgetattr(fd)
    stop = threading.Event()

    def read_keys() -> None:
        while not stop.is_set():
            ready, _, _ = select.select([fd], [], [], 0.1)
            if ready:
                press(player, os.read(fd, 64))

    tty.setcbreak(fd)
    reader = threading.Thread(target=read_keys, name="pronk_player keys", daemon=True)
    reader.start()
    try:
        yield
    finally:
        stop.set()
        reader.join(timeout=1.0)
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _seconds(ns: int) -> str:
    seconds, nanoseconds = divmod(ns, 1_000_000_000)
    return f"{seconds}.{nanoseconds:09d}"


def _announce(plan: PlaybackPlan) -> None:
    count = sum(t.message_count for t in plan.topics)
    keys = ", space pauses, arrows up/down change the rate" if sys.stdin.isatty() else ""
    state = "paused" if plan.options.start_paused else "playing"
    print(f"{PROG}: {state} {plan.bag}: {_count(len(plan.topics), 'topic')}, "
          f"{_count(count, 'message')}, bag time "
          f"{_seconds(plan.start_ns)} to {_seconds(plan.end_ns)} at rate "
          f"{plan.options.rate:g}{keys}; pause service /pronk_player/pause", file=sys.stderr,
          flush=True)


def _on_pause(paused: bool, bag_ns: int) -> None:
    print(f"{PROG}: {'paused' if paused else 'resumed'} at bag time {_seconds(bag_ns)}",
          file=sys.stderr, flush=True)


def result_text(result: PlaybackResult) -> str:
    """The closing line: what was played, how long it took."""
    catch_up = f" ({result.catch_up} latched from before the start)" if result.catch_up else ""
    passes = f" in {result.loops} passes" if result.loops > 1 else ""
    stopped = "; stopped" if result.stopped else ""
    clock = (f", {_count(result.clock_messages, 'clock message')}" if result.clock_messages
             else "")
    topics = sum(1 for n in result.published.values() if n)
    return (f"{PROG}: played {_count(result.messages, 'message')}{catch_up} on "
            f"{_count(topics, 'topic')}{passes}{clock} in {result.wall_s:.3f} s{stopped}")


def run(args: argparse.Namespace) -> int:
    options = playback_options(args)
    domain = os.environ.get("ROS_DOMAIN_ID", "")
    if domain and not (domain.isdigit() and int(domain) <= 232):
        # FastDDS ends the process without a word from Python on such a domain.
        raise PronkError(f"ROS_DOMAIN_ID must be an integer in [0, 232]; got {domain!r}")
    from rclpy._rclpy_pybind11 import RCLError

    from pronk_ros.ros.player_node import play_bag

    def warn(text: str) -> None:
        print(f"{PROG}: warning: {text}", file=sys.stderr, flush=True)

    try:
        controls = no_controls if args.disable_keyboard_controls else keyboard_controls
        result = play_bag(args.bag, options, warn=warn, controls=controls,
                          on_pause=_on_pause, on_start=_announce, foxglove_port=args.foxglove)
    except RCLError as exc:  # e.g. an invalid ROS_DOMAIN_ID
        raise PronkError(f"ROS: {str(exc).splitlines()[0]}") from None
    print(result_text(result), flush=True)
    return 0
