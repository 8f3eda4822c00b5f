"""Bag storage throughput (messages/s, MB/s) and SIGKILL loss, against rosbags' rosbag2 writer.

Ours: `BagWriter` (rosbag2 MCAP conventions, lock, timed flush, chunk CRCs). Baseline:
`rosbags.rosbag2.Writer` with its MCAP storage (no timed flush, no type hash in the channels, no
chunk CRCs: it writes 0, which for 16 KiB messages is about a third of our time), same messages
and timestamps. Both write real serialized CDR (rclpy): a PoseStamped (~100 B) and a 16 KiB
UInt8MultiArray. The crash part runs a writer in a child process, SIGKILLs it mid-run, recovers
the bag and compares the messages kept with the messages the child had begun to write (a shared
counter it updates before every `write`).

Live part: a `pronk_recorder` process records what publisher processes send over DDS (reliable,
KEEP_LAST 1000 like the suite's streams): BodyState at its nominal rate, unthrottled BodyState
and 16 KiB messages (stress), and a sweep of increasing rates that finds the largest one
recorded without loss (received, from the recorder's per-topic counts, vs sent). Throughput is
what reached the bag over the span of its receive times, and per second of recorder CPU time.
Finally a lockstep `pronk launch` run at full speed is recorded and checked for gaps.
"""

from __future__ import annotations

import argparse
import math
import mmap
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pronk_ros.bag.qos import QosProfile
from pronk_ros.bag.reader import read_bag_summary, read_messages
from pronk_ros.bag.recover import recover_bag
from pronk_ros.bag.schema import type_hash
from pronk_ros.bag.writer import BagWriter

T0_NS = 1_700_000_000_000_000_000
PAYLOADS = {"pose": "geometry_msgs/msg/PoseStamped", "blob16k": "std_msgs/msg/UInt8MultiArray"}


def payload(kind: str) -> bytes:
    """A real serialized message of the given kind."""
    from rclpy.serialization import serialize_message

    if kind == "pose":
        from geometry_msgs.msg import PoseStamped

        msg = PoseStamped()
        msg.header.frame_id = "map"
        msg.pose.position.x, msg.pose.orientation.w = 1.25, 1.0
        return serialize_message(msg)
    from std_msgs.msg import UInt8MultiArray

    # Half repetitive, half varied: compressible the way sensor data is, not trivially.
    data = bytes((i * 7 + (i >> 5)) & 0xFF if i % 2 else 0 for i in range(16384))
    return serialize_message(UInt8MultiArray(data=list(data)))


def _ours(directory: Path, type_name: str, data: bytes, count: int, compression: str) -> Path:
    with BagWriter(directory, compression=compression) as writer:
        writer.add_topic("/bench", type_name, [QosProfile()], type_hash(type_name))
        for i in range(count):
            writer.write("/bench", data, T0_NS + i, T0_NS + i)
    return directory


def _rosbags(directory: Path, type_name: str, data: bytes, count: int, compression: str) -> Path:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    from rosbags.typesys import Stores, get_typestore

    writer = Writer(directory, version=9, storage_plugin=StoragePlugin.MCAP)
    if compression == "zstd":
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer:
        connection = writer.add_connection("/bench", type_name,
                                           typestore=get_typestore(Stores.ROS2_JAZZY))
        for i in range(count):
            writer.write(connection, T0_NS + i, data)
    return directory


def _rate(write: Callable[[Path, str, bytes, int, str], Path], type_name: str, data: bytes,
          compression: str, min_time: float, root: Path) -> tuple[float, float]:
    """Messages/s and MB/s of files written, best of repeated runs of >= min_time."""
    count, best, best_bytes_per_s = 1000, 0.0, 0.0
    elapsed_total = 0.0
    run = 0
    while elapsed_total < min_time or run < 3:
        directory = root / f"run{run}"
        start = time.perf_counter()
        write(directory, type_name, data, count, compression)
        elapsed = time.perf_counter() - start
        elapsed_total += elapsed
        if count / elapsed > best:
            best = count / elapsed
            best_bytes_per_s = sum(p.stat().st_size for p in directory.glob("*.mcap")) / elapsed
        shutil.rmtree(directory)
        if elapsed < 0.2:
            count *= 2
        run += 1
    return best, best_bytes_per_s / 1e6


def _child(bag: Path, interval: float, counter_path: Path) -> None:
    """Write forever, keeping the number of writes begun in the shared counter."""
    data = payload("pose")
    with counter_path.open("r+b") as counter_file:
        counter = mmap.mmap(counter_file.fileno(), 8)
        writer = BagWriter(bag, flush_interval_s=interval)
        name = "geometry_msgs/msg/PoseStamped"
        writer.add_topic("/bench", name, [QosProfile()], type_hash(name))
        i = 0
        while True:
            # Counted before the write: one cut short by the kill counts as written and lost.
            struct.pack_into("<Q", counter, 0, i + 1)
            writer.write("/bench", data, T0_NS + i, T0_NS + i)
            i += 1


def crash_trial(root: Path, interval: float, run_s: float) -> tuple[int, int, int, float]:
    """(written, kept, recover exit code, elapsed s) of one SIGKILL mid-run."""
    bag, counter = root / "crashed", root / "counter"
    counter.write_bytes(bytes(8))
    child = subprocess.Popen([sys.executable, "-m", "pronk_ros.bench.record", "--child",
                              str(bag), str(interval), str(counter)])
    try:
        deadline = time.monotonic() + 60.0
        while struct.unpack("<Q", counter.read_bytes())[0] == 0:  # started writing
            if time.monotonic() > deadline or child.poll() is not None:
                raise RuntimeError("the crash child did not start writing")
            time.sleep(0.01)
        started = time.monotonic()
        time.sleep(run_s)
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=30)
        elapsed = time.monotonic() - started
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    written = struct.unpack("<Q", counter.read_bytes())[0]
    result = recover_bag(bag)
    kept = result.message_count
    shutil.rmtree(bag)
    return written, kept, result.exit_code, elapsed


# -- the recorder over DDS ---------------------------------------------------------------------
NOMINAL_RATE = 100.0  # Hz: the simulator's default BodyState rate
SWEEP_RATES = (1000, 2000, 5000, 10000, 20000, 40000)  # messages/s


def _live_message(kind: str):
    """A BodyState as the Slimpod simulator publishes it, or a 16 KiB UInt8MultiArray."""
    if kind == "body":
        from pronk_msgs.msg import BodyState

        message = BodyState(y=1.0, z=0.2, leg_length=[0.2, 0.2, 0.2],
                            hip_torque=[0.1, 0.0, -0.1], leg_in_contact=[True, False, True])
        message.header.frame_id = "world"
        return message
    from std_msgs.msg import UInt8MultiArray

    return UInt8MultiArray(data=list(bytes(i * 7 & 0xFF for i in range(16384))))


def _publisher(topic: str, kind: str, rate: float, count: int) -> None:
    """Publish `count` messages at `rate` (0: as fast as possible); print what was sent."""
    import rclpy
    from rclpy.duration import Duration

    from pronk_ros.ros.environment import enforce_localhost
    from pronk_ros.ros.topics import STREAM_QOS

    enforce_localhost()
    rclpy.init()
    node = rclpy.create_node("bench_publisher")
    publisher = node.create_publisher(type(_live_message(kind)), topic, STREAM_QOS)
    deadline = time.monotonic() + 60.0
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.2)
    message = _live_message(kind)
    start = time.perf_counter()
    for i in range(count):
        if rate > 0:
            due = start + i / rate
            while (wait := due - time.perf_counter()) > 0:
                time.sleep(min(wait, 0.001))
        publisher.publish(message)
    elapsed = time.perf_counter() - start
    acked = publisher.wait_for_all_acked(Duration(seconds=10))
    print(f"sent {count} {elapsed:.6f} {int(acked)}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process [s]."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@dataclass(frozen=True)
class LiveTrial:
    """One publisher run into the recorder."""

    topic: str
    sent: int
    send_rate: float  # messages/s the publisher achieved
    cpu_s: float  # recorder CPU time during the trial [s]


def _live_trial(topic: str, kind: str, rate: float, count: int, recorder_pid: int,
                env: dict[str, str]) -> LiveTrial:
    before = _cpu_seconds(recorder_pid)
    result = subprocess.run([sys.executable, "-m", "pronk_ros.bench.record", "--publisher",
                             topic, kind, str(rate), str(count)],
                            env=env, capture_output=True, text=True, timeout=300)
    match = re.search(r"sent (\d+) (\S+) (\d)", result.stdout)
    if match is None:
        raise RuntimeError(f"the publisher failed: {result.stdout}{result.stderr}")
    time.sleep(0.3)  # let the recorder take what is still queued
    sent, elapsed = int(match[1]), float(match[2])
    return LiveTrial(topic, sent, sent / elapsed, _cpu_seconds(recorder_pid) - before)


@dataclass(frozen=True)
class Recorded:
    """What the bag holds of one topic."""

    count: int
    rate: float  # messages/s over the span of receive times
    mb_per_s: float


def _recorded(bag: Path) -> dict[str, Recorded]:
    times: dict[str, list[int]] = {}
    sizes: dict[str, int] = {}
    for message in read_messages(bag):
        times.setdefault(message.topic, []).append(message.log_time_ns)
        sizes[message.topic] = sizes.get(message.topic, 0) + len(message.data)
    out = {}
    for topic, stamps in times.items():
        span = (max(stamps) - min(stamps)) / 1e9 or math.inf
        out[topic] = Recorded(len(stamps), len(stamps) / span, sizes[topic] / span / 1e6)
    return out


def _live(root: Path, sweep_seconds: float, suite_strides: int) -> int:
    """Measure the recorder over DDS; return the largest lossless sweep rate (0 if none)."""
    from pronk_ros.ros.environment import reserved_domain, ros_environment
    from pronk_ros.ros.processes import ManagedProcess

    bag = root / "live"
    with reserved_domain() as domain:
        env = ros_environment(domain_id=domain)
        recorder = ManagedProcess("recorder", [
            sys.executable, "-m", "pronk_ros.ros.recorder_node", "--ros-args",
            "-p", f"output:={bag}", "-p", "regex:=^/bench/"], env)
        try:
            if not recorder.wait_for_output("recording to", 60):
                raise RuntimeError(f"the recorder did not start: {recorder.output}")
            nominal = _live_trial("/bench/nominal", "body", NOMINAL_RATE,
                                  int(5 * NOMINAL_RATE), recorder.pid, env)
            stress = [_live_trial("/bench/stress_body", "body", 0.0, 20000, recorder.pid, env),
                      _live_trial("/bench/stress_16k", "blob", 0.0, 2000, recorder.pid, env)]
            sweep = [_live_trial(f"/bench/rate_{rate}", "body", float(rate),
                                 max(100, int(rate * sweep_seconds)), recorder.pid, env)
                     for rate in SWEEP_RATES]
        finally:
            report = recorder.stop()
        if not report.clean:
            raise RuntimeError(f"the recorder did not stop cleanly: {report.describe()}\n"
                               f"{recorder.output}")
    recorded = _recorded(bag)
    none = Recorded(0, 0.0, 0.0)

    def line(label: str, trial: LiveTrial) -> str:
        got = recorded.get(trial.topic, none)
        per_cpu = got.count / trial.cpu_s if trial.cpu_s else math.inf
        return (f"  {label:24s} sent {trial.sent:6d} at {trial.send_rate:8.0f} msg/s, "
                f"recorded {got.count:6d} (lost {trial.sent - got.count}), "
                f"{got.rate:8.0f} msg/s {got.mb_per_s:7.2f} MB/s, "
                f"{per_cpu:8.0f} msg per recorder CPU-s")

    print("pronk_recorder over DDS (own process; publisher process, reliable KEEP_LAST 1000)")
    cpu = nominal.cpu_s / (nominal.sent / nominal.send_rate)
    print(line(f"BodyState {NOMINAL_RATE:g} Hz", nominal) + f", recorder CPU {cpu:.1%}")
    print(line("stress BodyState", stress[0]))
    print(line("stress 16 KiB", stress[1]))
    for rate, trial in zip(SWEEP_RATES, sweep, strict=True):
        print(line(f"sweep {rate} msg/s", trial))
    lossless = [rate for rate, trial in zip(SWEEP_RATES, sweep, strict=True)
                if recorded.get(trial.topic, none).count == trial.sent]
    # The largest rate up to which every rate of the sweep was lossless.
    largest = 0
    for rate in SWEEP_RATES:
        if rate not in lossless:
            break
        largest = rate
    print(f"  largest lossless rate: {largest} msg/s (lossless: {lossless or 'none'})")
    if suite_strides:
        _suite(root, suite_strides)
    return largest


def _suite(root: Path, strides: int) -> None:
    """A lockstep `pronk launch` at full speed, recorded: one ApexState, LegCommand and
    BodyStateBatch per stride, one /clock per apex but the last."""
    bag = root / "suite"
    started = time.monotonic()
    result = subprocess.run([sys.executable, "-m", "pronk_ros.cli", "launch", "--param",
                             "pronk_sim:plant:=slip", "--strides", str(strides),
                             "--body-state-rate", str(NOMINAL_RATE), "--no-colour",
                             "--bag", str(bag)], capture_output=True, text=True, timeout=600)
    wall = time.monotonic() - started
    if result.returncode != 0:
        raise RuntimeError(f"pronk launch failed:\n{result.stdout[-3000:]}{result.stderr}")
    summary = read_bag_summary(bag)
    counts = {t.metadata.name: t.message_count for t in summary.topics}
    span = (summary.end_ns - summary.start_ns) / 1e9
    apexes = counts.get("/pronk/apex", 0)
    print(f"lockstep pronk launch, {strides} strides, BodyState {NOMINAL_RATE:g} Hz "
          f"(SLIP, {wall:.1f} s wall): recorded {summary.message_count} messages, "
          f"{summary.message_count / span:.0f} msg/s {summary.size_bytes / span / 1e6:.2f} "
          f"MB/s over {span:.1f} s; ApexState {apexes}/{strides + 1}, "
          f"LegCommand {counts.get('/pronk/leg_command', 0)}/{strides + 1}, "
          f"BodyStateBatch {counts.get('/pronk/body_state_batch', 0)}/{strides}, "
          f"/clock {counts.get('/clock', 0)}/{strides}")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench record", description=__doc__)
    parser.add_argument("--min-time", type=float, default=1.0,
                        help="seconds of writing per measurement (default 1)")
    parser.add_argument("--crash-trials", type=int, default=3,
                        help="SIGKILL trials (default 3; 0 skips)")
    parser.add_argument("--flush-interval", type=float, default=0.05,
                        help="flush interval of the crash trials [s] (default 0.05)")
    parser.add_argument("--no-live", action="store_true",
                        help="skip the recorder-over-DDS part")
    parser.add_argument("--sweep-seconds", type=float, default=1.0,
                        help="publishing time per rate of the lossless-rate sweep (default 1)")
    parser.add_argument("--suite-strides", type=int, default=300,
                        help="strides of the recorded lockstep launch (default 300; 0 skips)")
    parser.add_argument("--child", nargs=3, metavar=("BAG", "INTERVAL", "COUNTER"),
                        help=argparse.SUPPRESS)
    parser.add_argument("--publisher", nargs=4, metavar=("TOPIC", "KIND", "RATE", "COUNT"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        _child(Path(args.child[0]), float(args.child[1]), Path(args.child[2]))
        return 0
    if args.publisher:
        topic, kind, rate, count = args.publisher
        _publisher(topic, kind, float(rate), int(count))
        return 0
    ratio = 0.0
    with tempfile.TemporaryDirectory(prefix="pronk-bench-record-") as tmp:
        root = Path(tmp)
        print("storage throughput, one topic, best of runs >= "
              f"{args.min_time:g} s (file MB/s = bytes on disk / s)")
        for kind, type_name in PAYLOADS.items():
            data = payload(kind)
            for compression in ("none", "zstd", "lz4"):
                rate, mbps = _rate(_ours, type_name, data, compression, args.min_time, root)
                line = (f"  {kind:8s} ({len(data):5d} B) {compression:4s}  ours "
                        f"{rate:9.0f} msg/s {rate * len(data) / 1e6:7.1f} MB/s payload "
                        f"{mbps:7.1f} MB/s file")
                if compression != "lz4":
                    base, base_mbps = _rate(_rosbags, type_name, data, compression,
                                            args.min_time, root)
                    line += f" | rosbags {base:9.0f} msg/s {base_mbps:7.1f} MB/s file"
                    line += f" | ratio {rate / base:.2f}"
                    if kind == "pose" and compression == "none":
                        ratio = rate / base
                print(line)
        if args.crash_trials:
            print(f"SIGKILL mid-run, flush interval {args.flush_interval:g} s, PoseStamped "
                  f"(written = writes begun, counted by the child)")
            for trial in range(args.crash_trials):
                written, kept, code, elapsed = crash_trial(root, args.flush_interval,
                                                           0.5 + 0.37 * trial)
                rate = written / elapsed if elapsed else 0.0
                lost = written - kept
                print(f"  trial {trial}: written {written}, kept {kept}, lost {lost} "
                      f"({lost / rate * 1e3 if rate else 0:.0f} ms of writing at "
                      f"{rate:.0f} msg/s), recover exit {code}")
        if not args.no_live:
            _live(root, args.sweep_seconds, args.suite_strides)
    print(f"speedup: {ratio:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
