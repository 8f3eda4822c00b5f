"""`pronk bag play` throughput at maximum rate (messages/s) against reading the same bag.

A bag of N pronk_msgs/BodyState messages (1 kHz of bag time, ~150 B each) is written to a
temporary directory. Baseline: the same messages read from the bag (`read_messages`), nothing
published. Measured, best of the repeats:

* the playback core with a no-op publish (read-ahead, scheduling, no DDS);
* `play_bag` at rate 1e6 (bag waits of microseconds) publishing over DDS with no reader;
* the same with one reliable reader in another process (keep_last 1000 like the project's
  readers, and keep_all), started paused and resumed once the reader is matched; the reader
  counts what it received (loss shows up there);
* timed playback at a few rates with the keep_last reader: where loss begins.

The speedup is the rate of the last case over the baseline (< 1: the cost of publishing).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from pronk_ros.bag.player import PlaybackOptions, Player, playback_plan
from pronk_ros.bag.qos import QosProfile
from pronk_ros.bag.reader import read_bag_summary, read_messages
from pronk_ros.bag.schema import type_hash

TOPIC = "/bench/body_state"
TYPE = "pronk_msgs/msg/BodyState"
T0_NS = 1_700_000_000_000_000_000
STEP_NS = 1_000_000  # 1 kHz of bag time
MAX_RATE = 1e6
#: Reader histories: keep_last 1000 as the project's own readers; keep_all pushes back on the
#: writer (a reliable reader then never overwrites what it has not taken).
HISTORIES = ("keep_last", "keep_all")
#: Timed playback (rate x 1 kHz messages/s) of the first SWEEP_MESSAGES: where loss begins.
SWEEP_RATES = (2.0, 5.0, 10.0, 20.0)
SWEEP_MESSAGES = 4000


def write_bench_bag(path: Path, count: int) -> Path:
    """`count` BodyState messages on TOPIC, reliable and volatile as recorded."""
    from pronk_msgs.msg import BodyState
    from rclpy.serialization import serialize_message

    from pronk_ros.bag.writer import BagWriter

    with BagWriter(path) as writer:
        writer.add_topic(TOPIC, TYPE, [QosProfile()], type_hash(TYPE))
        for i in range(count):
            message = BodyState(stride=i // 500, y=i * 1e-3, z=0.2 + 1e-6 * i, y_dot=1.6,
                                leg_length=[0.2, 0.21, 0.19], hip_torque=[0.1 * i, 0.0, -0.1],
                                leg_in_contact=[i % 2 == 0] * 3)
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(i * STEP_NS, 10**9)
            writer.write(TOPIC, serialize_message(message), T0_NS + i * STEP_NS,
                         T0_NS + i * STEP_NS)
    return path


def read_rate(bag: Path) -> float:
    start = time.perf_counter()
    count = sum(1 for _ in read_messages(bag))
    return count / (time.perf_counter() - start)


def core_rate(bag: Path) -> float:
    """Messages/s of the playback core publishing nowhere (first to last publication)."""
    plan = playback_plan(read_bag_summary(bag), PlaybackOptions(rate=MAX_RATE))
    result = Player(plan, lambda topic, data: None).play()
    return result.messages / result.wall_s


def dds_rate(bag: Path, reader: str | None, rate: float = MAX_RATE,
             duration_s: float | None = None) -> tuple[float, int | None, float]:
    """(published messages/s, messages received by a reader of that history (keep_last,
    keep_all) or None without one, resume to all acknowledged [s])."""
    from pronk_ros.ros.player_node import play_bag

    receiver = None
    matched = threading.Event()
    if reader is not None:
        receiver = subprocess.Popen(
            [sys.executable, "-m", "pronk_ros.bench.play", "--receive", reader],
            stdout=subprocess.PIPE, text=True, env=os.environ.copy())
    resumed_at: list[float] = []

    @contextmanager
    def controls(player: Player) -> Iterator[None]:
        def resume() -> None:
            if receiver is not None:
                matched.wait(60)
            resumed_at.append(time.perf_counter())
            player.set_paused(False)

        threading.Thread(target=resume, daemon=True).start()
        yield

    if receiver is not None:
        assert receiver.stdout is not None
        stdout = receiver.stdout

        def watch() -> None:
            for line in stdout:
                if line.startswith("matched"):
                    matched.set()
                    return

        threading.Thread(target=watch, daemon=True).start()
    options = PlaybackOptions(rate=rate, start_paused=True, playback_duration_s=duration_s)
    result = play_bag(bag, options, warn=lambda text: print(f"warning: {text}",
                                                            file=sys.stderr),
                      controls=controls)
    done = time.perf_counter() - resumed_at[0]
    received = None
    if receiver is not None:
        time.sleep(0.5)  # what is still in flight
        receiver.send_signal(signal.SIGINT)
        out, _ = receiver.communicate(timeout=30)
        received = int(out.split()[-1])
    return result.messages / result.wall_s, received, done


def receive(history: str) -> int:
    """The reader process: count raw BodyState messages on TOPIC until SIGINT."""
    import rclpy
    from pronk_msgs.msg import BodyState
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from pronk_ros.ros.environment import enforce_localhost

    enforce_localhost()
    rclpy.init()
    node = rclpy.create_node("bench_play_reader")
    count = [0]
    qos = QoSProfile(history=HistoryPolicy[history.upper()], depth=1000,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    subscription = node.create_subscription(
        BodyState, TOPIC, lambda data: count.__setitem__(0, count[0] + 1), qos, raw=True)
    announced = False
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.05)
            if not announced and subscription.get_publisher_count() > 0:
                print("matched", flush=True)
                announced = True
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        print(f"received {count[0]}", flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench play", description=__doc__)
    parser.add_argument("--messages", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--receive", choices=HISTORIES, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.receive:
        return receive(args.receive)
    from pronk_ros.ros.environment import reserved_domain, ros_environment

    with tempfile.TemporaryDirectory() as root, reserved_domain() as domain:
        os.environ.update(ros_environment(domain_id=domain))
        bag = write_bench_bag(Path(root) / "bench", args.messages)
        size = read_bag_summary(bag).size_bytes
        baseline = max(read_rate(bag) for _ in range(args.repeats))
        core = max(core_rate(bag) for _ in range(args.repeats))
        alone = max(dds_rate(bag, reader=None)[0] for _ in range(args.repeats))
        runs = {history: [dds_rate(bag, reader=history) for _ in range(args.repeats)]
                for history in HISTORIES}
        sweep = {rate: dds_rate(bag, "keep_last", rate, (SWEEP_MESSAGES - 1) * STEP_NS / 1e9)
                 for rate in SWEEP_RATES}
    print(f"{args.messages} BodyState messages, {size / args.messages:.0f} B/message on disk, "
          f"best of {args.repeats}")
    print(f"read from the bag (baseline):  {baseline:10.0f} messages/s")
    print(f"playback core, no DDS:         {core:10.0f} messages/s "
          f"({core / baseline:.2f} x baseline)")
    print(f"bag play, no reader:           {alone:10.0f} messages/s "
          f"({alone / baseline:.2f} x baseline)")
    for history, measured in runs.items():
        rate, _, done = max(measured, key=lambda run: run[0])
        received = ", ".join(f"{r}" for _, r, _ in measured)
        print(f"bag play, {history + ' reader:':20}{rate:10.0f} messages/s "
              f"({rate / baseline:.2f} x baseline), resume to all acknowledged {done:.2f} s; "
              f"received {received} of {args.messages}")
    for rate, (published, received, _) in sweep.items():
        print(f"bag play at rate {rate:g} ({rate * 1e9 / STEP_NS:.0f} messages/s), keep_last "
              f"reader: published {published:.0f} messages/s, received {received} of "
              f"{SWEEP_MESSAGES}")
    rate = max(run[0] for run in runs["keep_last"])
    print(f"speedup: {rate / baseline:.3f}  (bag play with a keep_last reader / reading the "
          f"bag)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
