"""Floods: hostile processes publishing NaN on every input topic of the suite (5 kHz asked of
each) during a realtime run: every node counts its rejections into the launch summary and adds
at most a few /rosout lines per second to the bag.

Before: every rejected message logged a warning (9367 /rosout lines in one flood run). Judged on
counts only (rejections, log lines per second of flood), never on elapsed time. Not held yet:
deadlines. The nodes reject another run's messages on their envelope, undecoded (~29 us of CPU
a message with rclpy's and DDS's share, against ~40 decoded; the launcher's monitor took ~400
with a wait-set executor), but a 5 kHz flood on three topics still asks ~10,000 messages a
second of each node; on a loaded 2-core machine (load 11-19, each node got 10-14 % of a core)
they take a fifth to a third of them, the real apex, estimate or command waits behind hostile
ones or is pushed out (as a model: a reader that takes r of the λ messages a second arriving
at its full KEEP_LAST queue keeps a given one with probability r / (r + λ), whatever the
depth; a deeper queue only delays it more), and 9 of 40 strides missed in two runs, 39 of 40
in seven at load 10-19, 19 of 40 in one (rclpy of Jazzy has neither content filters nor the
publisher's GID to drop them before Python), so the test prints the misses and does not
assert them.
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import pytest

from pronk_ros.ros import topics
from tests.bag.bag_samples import read_anyreader
from tests.harness import start_launch

pytestmark = pytest.mark.ros

FLOOD_RATE = 5000  # messages per wall second on each input topic
INPUTS = (topics.APEX, topics.STIFFNESS, topics.LEG_COMMAND)  # one flooder process each
STRIDES = 40
MIN_FLOOD = 500  # messages per second each flooder must reach however loaded the machine
#: /rosout lines a node may add per second of flood: one per rejection cause and node
#: (controller: apex, estimate; adapter: apex, command; simulator: command) and a few others.
LINES_PER_SECOND = 8


def summary_counters(output: str) -> dict[str, int]:
    line = re.search(r"^misses: +(.*)$", output, re.MULTILINE)
    assert line, output
    return {m[1]: int(m[2]) for m in re.finditer(r"([\w.]+) (\d+)", line[1])}


def test_a_nan_flood_on_every_input_is_counted_and_logs_a_few_lines_a_second(
        ros_domain: int, ros_processes, tmp_path: Path) -> None:
    bag = tmp_path / "flooded"
    launcher = start_launch(ros_domain, "--param", "pronk_sim:plant:=slip", "--mode", "realtime",
                            "--rate-factor", "1", "--strides", str(STRIDES), "--bag", str(bag))
    flooders = [ros_processes.start_module(f"flooder {topic}", "tests.ros.flooder", topic,
                                           str(FLOOD_RATE)) for topic in INPUTS]
    try:
        output, _ = launcher.communicate(timeout=600)
    finally:
        launcher.kill()
    sent = {}
    for flooder in flooders:
        assert flooder.wait_for_output("flooding", timeout=1), flooder.output + output
        flooder.stop()
        done = re.search(r"^sent (\S+) (\d+) in ([\d.]+) s$", flooder.output, re.M)
        assert done, flooder.output
        sent[done[1]] = (int(done[2]), float(done[3]))
    flood_seconds = min(seconds for _, seconds in sent.values())
    counters = summary_counters(output)
    rosout = Counter(d.message.name for d in read_anyreader(bag) if d.topic == "/rosout")
    print(f"flood {FLOOD_RATE} Hz on 3 topics for {flood_seconds:.1f} s "
          f"(sent { {t: c for t, (c, _) in sent.items()} }): summary counters {counters}; "
          f"/rosout lines per node {dict(rosout)}")
    for topic, (count, seconds) in sent.items():
        assert count >= MIN_FLOOD * seconds, (topic, count, seconds)  # the flood was on
    assert "Traceback" not in output, output
    for key in ("pronk_controller.rejected_apex", "pronk_controller.rejected_estimate",
                "pronk_adapter.rejected_apex", "pronk_adapter.rejected_command",
                "pronk_sim.rejected_command"):
        assert counters.get(key, 0) > 0, (key, output)
    for node, lines in rosout.items():
        assert lines <= LINES_PER_SECOND * (flood_seconds + 10), (node, lines, rosout)
