"""Bag storage throughput (messages/s, MB/s) and SIGKILL loss, against rosbags' rosbag2 writer.

Ours: `BagWriter` (rosbag2 MCAP conventions, lock, timed flush). Baseline: `rosbags.rosbag2.Writer`
with its MCAP storage (no timed flush, no type hash in the channels), same messages and
timestamps. Both write real serialized CDR (rclpy): a PoseStamped (~100 B) and a 16 KiB
UInt8MultiArray. The crash part runs a writer in a child process, SIGKILLs it mid-run, recovers
the bag and compares the messages kept with the messages the child had begun to write (a shared
counter it updates before every `write`).
"""

from __future__ import annotations

import argparse
import mmap
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from pronk_ros.bag.qos import QosProfile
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


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench record", description=__doc__)
    parser.add_argument("--min-time", type=float, default=1.0,
                        help="seconds of writing per measurement (default 1)")
    parser.add_argument("--crash-trials", type=int, default=3,
                        help="SIGKILL trials (default 3; 0 skips)")
    parser.add_argument("--flush-interval", type=float, default=0.05,
                        help="flush interval of the crash trials [s] (default 0.05)")
    parser.add_argument("--child", nargs=3, metavar=("BAG", "INTERVAL", "COUNTER"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        _child(Path(args.child[0]), float(args.child[1]), Path(args.child[2]))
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
    print(f"speedup: {ratio:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
