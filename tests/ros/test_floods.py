"""Floods: hostile processes publishing NaN on every input topic of the suite (5 kHz asked of
each) during a realtime run at rate 1: nothing of the flood reaches a node of the run (no rejection
counted), the misses stay within the launch's budget (5 %: none on a quiet machine; with two CPU
hogs on top of the flooders 0-1 of 40 in 5 runs of this test, 1-3 of 40 in 5 of 5 at 76100ea),
the bag holds the run whole and /rosout grows by at most a few lines a second.

The flooders are in the default partition, as any process on the domain that was not started by
the launch; the run's readers take only the run partition (`environment.run_partition`), so DDS
never sends them a hostile message. A reader in the default partition (an inspection tool's: it
is never spun, so the flood costs this process nothing in Python) is matched with both the
flooders and the run's writers: the flood is on the network and the run stays visible.

Before (every reader in the default partition): the nodes screened the flood in Python, a reader
taking r of the λ messages a second arriving keeps a given one with probability r / (r + λ), and
39 of 40 strides missed their deadline in 4 runs at load 13-19 (9 of 40 in two, 19 of 40 in
one); the recorder lost ~99 % of the flood and exited 1. Judged on counts, never on elapsed time.
"""

from __future__ import annotations

import os
import re
import subprocess
import threading
import time
from collections import Counter
from pathlib import Path

import pytest
from pronk_msgs.msg import ApexState, GaitEvent, LegCommand, StiffnessEstimate
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from pronk_ros.ros import topics
from pronk_ros.ros.spin import OwnNode
from tests.bag.bag_samples import read_anyreader
from tests.harness import start_launch

pytestmark = pytest.mark.ros

FLOOD_RATE = 5000  # messages per wall second on each input topic
INPUTS = {topics.APEX: ApexState, topics.STIFFNESS: StiffnessEstimate,
          topics.LEG_COMMAND: LegCommand}  # one flooder process each
STRIDES = 40
MISS_BUDGET = 0.05  # the launch's default: a run within it is clean (exit status 0)
MIN_FLOOD = 500  # messages per second each flooder must reach however loaded the machine
#: /rosout lines a node may add per second of flood: one per rejection cause and node
#: (controller: apex, estimate; adapter: apex, command; simulator: command) and a few others.
LINES_PER_SECOND = 8
EVENTS_PER_STRIDE = 4  # GaitEvents: touchdown, bottom, liftoff, apex
#: The inspection reader: takes nothing (never spun), so DDS keeps one message and drops the rest.
INSPECTION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                            reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)
TICK = os.sysconf("SC_CLK_TCK")


def summary_counters(output: str) -> dict[str, int]:
    line = re.search(r"^misses: +(.*)$", output, re.MULTILINE)
    assert line, output
    return {m[1]: int(m[2]) for m in re.finditer(r"([\w.]+) (\d+)", line[1])}


class CpuSampler:
    """CPU seconds of processes, read from /proc every SAMPLE s until each one exits (the last
    reading is at most SAMPLE s of its CPU short)."""

    SAMPLE = 0.2

    def __init__(self) -> None:
        self.pids: dict[str, int] = {}
        self.seconds: dict[str, float] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def watch(self, name: str, pid: int) -> None:
        self.pids[name] = pid

    def _run(self) -> None:
        while not self._stop.wait(self.SAMPLE):
            for name, pid in list(self.pids.items()):
                try:
                    fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
                except OSError:
                    continue
                self.seconds[name] = (int(fields[11]) + int(fields[12])) / TICK

    def close(self) -> dict[str, float]:
        self._stop.set()
        self._thread.join()
        return self.seconds


def read_launch(launcher: subprocess.Popen, cpu: CpuSampler) -> list[str]:
    """The launch's output lines, read in a thread; its nodes' pids handed to ``cpu``."""
    lines: list[str] = []

    def read() -> None:
        assert launcher.stdout is not None
        for line in launcher.stdout:
            lines.append(line)
            if "started pronk_sim" in line:
                for name, pid in re.findall(r"(\w+) \(pid (\d+)\)", line):
                    cpu.watch(name, int(pid))

    threading.Thread(target=read, daemon=True).start()
    return lines


def test_a_nan_flood_on_every_input_never_reaches_the_run(
        ros_domain: int, ros_processes, collector_factory, tmp_path: Path) -> None:
    bag = tmp_path / "flooded"
    events = collector_factory({topics.GAIT_EVENT: GaitEvent})
    cpu = CpuSampler()
    launcher = start_launch(ros_domain, "--param", "pronk_sim:plant:=slip", "--mode", "realtime",
                            "--rate-factor", "1", "--strides", str(STRIDES), "--bag", str(bag))
    cpu.watch("launcher", launcher.pid)
    lines = read_launch(launcher, cpu)
    flooders = [ros_processes.start_module(f"flooder {topic}", "tests.ros.flooder", topic,
                                           str(FLOOD_RATE)) for topic in INPUTS]
    for flooder in flooders:
        cpu.watch(flooder.name, flooder.pid)
    # The inspection reader only once the run is under way: the simulator starts when enough
    # readers of /pronk/apex are matched, and it cannot tell one outside the run from the run's.
    inspection = OwnNode("inspection", hidden=True)  # never spun
    try:
        assert events.wait_for(topics.GAIT_EVENT, 1, timeout=120), "".join(lines)
        seen = {topic: inspection.node.create_subscription(kind, topic, lambda _: None,
                                                           INSPECTION_QOS)
                for topic, kind in INPUTS.items()}
        for flooder in flooders:
            assert flooder.wait_for_output("flooding", timeout=60), flooder.output
        flooded_from = len(events.messages[topics.GAIT_EVENT]) // EVENTS_PER_STRIDE
        # Discovery matches the run's writers with the new reader some time after its creation.
        events.wait_until(lambda: all(sub.get_publisher_count() >= 2 for sub in seen.values()),
                          timeout=30, what="the inspection reader matched with a flooder and "
                          "the run's writer on every input", context=lambda: "".join(lines))
        matched = {topic: sub.get_publisher_count() for topic, sub in seen.items()}
        launcher.wait(timeout=600)
    finally:
        launcher.kill()
        inspection.close()
    sent = {}
    for flooder in flooders:
        flooder.stop()
        done = re.search(r"^sent (\S+) (\d+) in ([\d.]+) s$", flooder.output, re.M)
        assert done, flooder.output
        sent[done[1]] = (int(done[2]), float(done[3]))
    seconds = cpu.close()
    time.sleep(0.1)  # the reader thread takes the last lines
    output = "".join(lines)
    wall = float(re.search(r"^wall time: +([\d.]+) s", output, re.M)[1])
    counters = summary_counters(output)
    rosout = Counter(d.message.name for d in read_anyreader(bag) if d.topic == "/rosout")
    missed = re.search(r"^missed strides: +(\d+) of (\d+)", output, re.M)
    print(f"flood {FLOOD_RATE} Hz on 3 topics (sent { {t: c for t, (c, _) in sent.items()} } in "
          f"{min(s for _, s in sent.values()):.1f} s from stride {flooded_from}): missed "
          f"strides {missed and missed[1]}; "
          f"summary counters {counters}; inspection reader matched with {matched} writers; "
          f"CPU s over the {wall:.1f} s launch "
          f"{ {name: round(s, 2) for name, s in sorted(seconds.items())} }; "
          f"/rosout lines per node {dict(rosout)}")
    for topic, (count, flood_seconds) in sent.items():
        assert count >= MIN_FLOOD * flood_seconds, (topic, count, flood_seconds)  # it was on
    assert all(n >= 2 for n in matched.values()), matched  # a flooder and the run's writer
    assert flooded_from < STRIDES // 2, flooded_from  # the flood was on for most of the run
    assert "Traceback" not in output, output
    assert missed and int(missed[1]) <= MISS_BUDGET * STRIDES, output
    rejections = {k: n for k, n in counters.items() if n and ".missed_" not in k}
    assert not rejections, output  # nothing of the flood was taken by a node of the run
    assert launcher.returncode == 0, output  # every process clean, the bag lost nothing
    for node, lines_logged in rosout.items():
        assert lines_logged <= LINES_PER_SECOND * (wall + 10), (node, lines_logged, rosout)
