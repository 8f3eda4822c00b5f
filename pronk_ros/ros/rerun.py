"""Re-run a controller against a recorded plant: the "replay to test a new controller" workflow.

The recorded ApexStates of a bag are played, in lockstep, into a live pronk_controller and
pronk_adapter started with other parameters (e.g. another gain); a pronk_recorder writes what
they would have commanded into a new bag. Each apex is published as its recorded CDR bytes
once the command answering the previous one has arrived, so the replay is deterministic: with
the original parameters it reproduces the original commands exactly.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from pronk_ros.analysis.recorded_run import APEX_TYPE, RecordedRun, read_recorded_run
from pronk_ros.bag.errors import BagExistsError
from pronk_ros.bag.protection import refuse_output_in_bag
from pronk_ros.bag.reader import read_messages
from pronk_ros.core.errors import PronkError
from pronk_ros.ros import topics
from pronk_ros.ros.environment import domain_environment, reserved_domain
from pronk_ros.ros.launch import NodeSpec, check_override_nodes
from pronk_ros.ros.processes import ManagedProcess, StopReport

REPLAYED = (topics.APEX, topics.LEG_COMMAND, topics.STIFFNESS)


@dataclass(frozen=True)
class CommandDifference:
    """Largest |original - re-run| over the strides both bags answered."""

    strides: int
    angle: float  # rad
    r_td: float  # m
    map_stiffness: float  # N/m
    first_differing: int | None

    @property
    def identical(self) -> bool:
        return self.first_differing is None


def compare_commands(original: RecordedRun, rerun: RecordedRun) -> CommandDifference:
    """Stride-by-stride difference of the commands two recordings hold."""
    theirs = {s.stride: s for s in rerun.strides if s.command is not None}
    worst = {"angle": 0.0, "r_td": 0.0, "map_stiffness": 0.0}
    first = None
    compared = 0
    for row in original.strides:
        other = theirs.get(row.stride)
        if row.command is None or other is None or other.command is None:
            continue
        compared += 1
        deltas = {"angle": abs(row.command.angle - other.command.angle),
                  "r_td": abs(row.command.r_td - other.command.r_td),
                  "map_stiffness": abs((row.map_stiffness or math.nan)
                                       - (other.map_stiffness or math.nan))}
        for key, value in deltas.items():
            worst[key] = max(worst[key], value)
        if first is None and any(v != 0.0 for v in deltas.values()):
            first = row.stride
    return CommandDifference(compared, worst["angle"], worst["r_td"], worst["map_stiffness"],
                             first)


@dataclass
class RerunResult:
    """The new bag, how it compares with the original, and how the processes ended."""

    output: Path
    answered: int
    difference: CommandDifference
    reports: list[StopReport]


def wait_for_nodes(publisher, processes: list[ManagedProcess], timeout: float) -> None:
    """Wait until the apex ``publisher`` is matched with every process; PronkError at once if
    one exits."""
    from pronk_ros.ros.graph import wait_for_matched

    deadline = time.monotonic() + timeout
    while not wait_for_matched(publisher, len(processes), timeout=0.2):
        for process in processes:
            if not process.running():
                process.wait(1.0)
                last = process.output.strip().splitlines()[-1:] or ["no output"]
                raise PronkError(f"{process.name} exited with {process.popen.returncode} "
                                 f"before the re-run started: {last[0]}")
        if time.monotonic() > deadline:
            raise PronkError(f"the controller, adapter and recorder did not come up in "
                             f"{timeout:.0f} s")


def rerun(bag: Path, output: Path, scenario: str, overrides: dict[str, dict[str, object]],
          *, adapter: bool = True, answer_timeout: float = 5.0,
          domain_id: int | None = None) -> RerunResult:
    """Play ``bag``'s apexes into a fresh controller/adapter pair and record their answers."""
    from pronk_msgs.msg import ApexState, LegCommand
    from rclpy.serialization import deserialize_message

    from pronk_ros.ros.spin import OwnNode

    output = Path(output)
    refuse_output_in_bag(bag, output, directory=True)
    if output.exists():
        raise BagExistsError(f"{output} already exists; the re-run writes a new bag")
    original = read_recorded_run(bag)
    apexes = [(deserialize_message(m.data, ApexState).stride, m.data)
              for m in read_messages(bag, topics=[topics.APEX]) if m.type_name == APEX_TYPE]
    common = {"scenario": scenario}
    specs = [NodeSpec("pronk_controller", "pronk_ros.ros.controller_node",
                      {**common, "wait_for_estimate": adapter})]
    if adapter:
        specs.append(NodeSpec("pronk_adapter", "pronk_ros.ros.adapter_node", dict(common)))
    replayed = [t for t in REPLAYED if adapter or t != topics.STIFFNESS]
    specs.append(NodeSpec("pronk_recorder", "pronk_ros.ros.recorder_node",
                          {"output": str(output), "topics": replayed,
                           "expected_topics": replayed}))
    check_override_nodes(overrides, [s.name for s in specs])
    specs = [NodeSpec(s.name, s.module, {**s.parameters, **overrides.get(s.name, {})})
             for s in specs]
    answered: set[int] = set()
    with reserved_domain(domain_id) as domain, domain_environment(domain) as env:
        processes = [ManagedProcess(s.name, s.argv(), env,
                                    on_line=lambda n, line: print(f"[{n}] {line}",
                                                                  file=sys.stderr))
                     for s in specs]
        own = OwnNode("pronk_rerun")
        try:
            publisher = own.node.create_publisher(ApexState, topics.APEX, topics.GAIT_QOS)
            own.node.create_subscription(LegCommand, topics.LEG_COMMAND,
                                         lambda m: answered.add(m.stride), topics.GAIT_QOS)
            wait_for_nodes(publisher, processes, timeout=60.0)
            for stride, data in apexes:
                publisher.publish(data)
                own.spin_until(lambda stride=stride: stride in answered, answer_timeout)
            own.spin_for(1.0)
        finally:
            reports = [p.stop() for p in processes]
            own.close()
    difference = compare_commands(original, read_recorded_run(output))
    return RerunResult(output, len(answered), difference, reports)
