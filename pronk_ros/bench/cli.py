"""Start-up of `pronk` verbs against a bare `python -c "import rclpy"`, in the same run.

Each verb is started as a whole process (interpreter, imports, argument parsing, DDS
participant where it has one, exit), alternating with the baseline run by run, and the ratio
is taken pair by pair so that drifting load cancels; medians are printed. The goal is <= 1.5x
the baseline, wall and CPU (the split bag's: under 2 s). Yardsticks: rclpy init plus a default
create_node; plus a node made as a graph verb makes its own (hidden, no services, no code
generator), with Python's exit, and ended as a graph verb ends (`os._exit`: without Fast DDS's
100 ms sleep at exit, pronk_ros/cli/process_end.py): what no graph verb can go below.
Graph verbs run in a reserved, empty domain with a short --spin-time: what is measured is the
start, not discovery. `bag info` reads a small bag and a split bag of --files storage files
(written here, like a long recording split by size). Bytecode is cached as Python does by
default (PYTHONDONTWRITEBYTECODE is dropped: with it, every start compiles pronk's modules).

Then the phases of a node's start inside one process (median of --runs processes), wall and
CPU (all threads): where a default node's start goes, which parts a graph verb skips, and the
process's exit after its last line (seen from outside).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

BASELINE = "import rclpy"
NODE = ("import rclpy; rclpy.init(); node = rclpy.create_node('bench_cli'); "
        "node.destroy_node(); rclpy.shutdown()")
TOOL_NODE = ("from pronk_ros.cli.startup import without_message_code_generator; "
             "without_message_code_generator(); import rclpy; "
             "from rclpy.parameter import Parameter; rclpy.init(); "
             "node = rclpy.create_node('bench_cli', enable_rosout=False, "
             "start_parameter_services=False, parameter_overrides=["
             "Parameter('start_type_description_service', value=False)]); "
             "node.destroy_node(); rclpy.shutdown()")
#: The floor ended as a graph verb ends (pronk_ros.cli.process_end), without the exit handlers.
TOOL_NODE_ENDED = TOOL_NODE + "; import os; os._exit(0)"
#: In-process phases of a node's start: printed as JSON {phase: [wall, cpu]} by the child.
PHASES = """
import json, sys, time
phases, since = {}, [time.perf_counter(), time.process_time()]
def mark(name):
    phases[name] = [time.perf_counter() - since[0], time.process_time() - since[1]]
    since[:] = [time.perf_counter(), time.process_time()]
import rclpy
mark("import rclpy")
import rclpy.node, rclpy.executors
from rclpy.parameter import Parameter
mark("import rclpy.node")
rclpy.init()
mark("rclpy.init")
import rosidl_generator_py
mark("import rosidl_generator_py (code generator; verbs skip)")
tool = rclpy.create_node("bench_tool", enable_rosout=False, start_parameter_services=False,
    parameter_overrides=[Parameter("start_type_description_service", value=False)])
mark("DDS participant + a verb's hidden node")
full = rclpy.create_node("bench_full")
mark("+ a default node: rosout, services (numpy)")
full.destroy_node(); tool.destroy_node(); rclpy.shutdown()
mark("destroy both, shutdown")
print(json.dumps({"phases": phases, "end": [time.monotonic(), time.process_time()]}))
"""
#: The last phase, measured from outside: the child's Python finalization and C exit handlers.
EXIT_PHASE = "exit (finalization, C exit handlers)"
GOAL = 1.5
#: The split bag's own goal [s, wall]: reading --files storage files is work, not start-up.
SPLIT_BAG_GOAL = 2.0
T0_NS = 1_700_000_000_000_000_000
#: The topics of a launch's recording (without the robot view), with their types.
SUITE_TOPICS = {
    "/pronk/apex": "pronk_msgs/msg/ApexState",
    "/pronk/leg_command": "pronk_msgs/msg/LegCommand",
    "/pronk/stiffness": "pronk_msgs/msg/StiffnessEstimate",
    "/pronk/gait_event": "pronk_msgs/msg/GaitEvent",
    "/pronk/body_state": "pronk_msgs/msg/BodyState",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/rosout": "rcl_interfaces/msg/Log",
    "/parameter_events": "rcl_interfaces/msg/ParameterEvent",
}


def write_split_bag(path: Path, files: int, messages_per_file: int = 4) -> Path:
    """A bag of ``files`` storage files, every pronk_msgs topic of a launch in each."""
    from rclpy.serialization import serialize_message

    from pronk_ros.bag.qos import QosProfile
    from pronk_ros.bag.schema import type_hash
    from pronk_ros.bag.writer import BagWriter
    from pronk_ros.messages.introspection import message_class, message_type_name

    topics = {topic: message_class(name) for topic, name in SUITE_TOPICS.items()}
    step_ns = 10_000_000
    with BagWriter(path, split_duration_s=(messages_per_file - 0.5) * step_ns * 1e-9,
                   flush_interval_s=None) as writer:
        for topic, kind in topics.items():
            writer.add_topic(topic, message_type_name(kind), [QosProfile()],
                             type_hash(message_type_name(kind)))
        for i in range(files * messages_per_file):
            t = T0_NS + i * step_ns
            for topic, kind in topics.items():
                writer.write(topic, serialize_message(kind()), t, t)
    return path


def timed(argv: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(wall, user + system CPU) seconds of one run of ``argv``; RuntimeError if it fails."""
    import subprocess

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          text=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited with {done.returncode}: "
                           f"{done.stderr.strip()[-300:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def pronk_command() -> list[str]:
    """The `pronk` console script of this interpreter's environment (or `-m pronk_ros.cli`)."""
    script = Path(sys.executable).parent / "pronk"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "pronk_ros.cli"]


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench cli", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=7, help="paired runs per verb (default 7)")
    parser.add_argument("--files", type=int, default=150,
                        help="storage files of the split bag (default 150)")
    args = parser.parse_args(argv)

    from pronk_ros.ros.environment import domain_environment, reserved_domain

    pronk = pronk_command()
    with tempfile.TemporaryDirectory(prefix="pronk_bench_cli_") as tmp:
        small = write_split_bag(Path(tmp) / "small", 1)
        split = write_split_bag(Path(tmp) / "split", args.files)
        count = sum(1 for _ in split.glob("*.mcap"))
        split_name = f"pronk bag info ({count} files)"
        verbs = {
            "rclpy init + create_node": [sys.executable, "-c", NODE],
            "rclpy init + a verb's node": [sys.executable, "-c", TOOL_NODE],
            "  ... ended as a verb ends": [sys.executable, "-c", TOOL_NODE_ENDED],
            "pronk topic list": [*pronk, "topic", "list", "--spin-time", "0.01"],
            "pronk param list": [*pronk, "param", "list", "--spin-time", "0.01"],
            "pronk bag info (1 file)": [*pronk, "bag", "info", str(small)],
            split_name: [*pronk, "bag", "info", str(split)],
        }
        baseline = [sys.executable, "-c", BASELINE]
        with reserved_domain() as domain, domain_environment(domain) as env:
            env = {**env, "NO_COLOR": "1"}
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            timed(baseline, env)  # warm the page cache and the bytecode
            for command in verbs.values():
                timed(command, env)
            runs: dict[str, list[tuple[float, float, float, float]]] = {n: [] for n in verbs}
            base_walls: list[float] = []
            for _ in range(args.runs):
                for name, command in verbs.items():
                    wall_a, cpu_a = timed(command, env)
                    wall_b, cpu_b = timed(baseline, env)
                    base_walls.append(wall_b)
                    runs[name].append((wall_a, cpu_a, wall_a / wall_b, cpu_a / max(cpu_b, 1e-3)))
            phases = [phases_of_a_start(env) for _ in range(args.runs)]
    print(f"pronk bench cli: {args.runs} paired runs per verb, load {os.getloadavg()[0]:.1f}, "
          f"baseline `python -c \"{BASELINE}\"` median {statistics.median(base_walls):.3f} s "
          "wall")
    print(f"{'verb':<32} {'wall [s]':>9} {'cpu [s]':>8} {'x wall':>7} {'x cpu':>6}")
    worst = 0.0
    for name, values in runs.items():
        wall, cpu, ratio_wall, ratio_cpu = (statistics.median(v) for v in zip(*values,
                                                                              strict=True))
        if name.startswith("pronk") and name != split_name:
            worst = max(worst, ratio_wall, ratio_cpu)
        if name == split_name:
            split_wall = wall
        print(f"{name:<32} {wall:>9.3f} {cpu:>8.3f} {ratio_wall:>7.2f} {ratio_cpu:>6.2f}")
    verdict = "met" if worst <= GOAL else "not met"
    print(f"goal: every pronk verb but the split bag <= {GOAL:g}x the baseline (median ratios, "
          f"wall and CPU): {verdict} (worst {worst:.2f}x)")
    verdict = "met" if split_wall < SPLIT_BAG_GOAL else "not met"
    print(f"goal: {split_name} < {SPLIT_BAG_GOAL:g} s: {verdict} ({split_wall:.3f} s)")
    print(f"phases of a node's start in one process (median of {args.runs}):")
    print(f"{'phase':<56} {'wall [s]':>9} {'cpu [s]':>8}")
    for name in phases[0]:
        wall, cpu = (statistics.median(p[name][i] for p in phases) for i in (0, 1))
        print(f"{name:<56} {wall:>9.3f} {cpu:>8.3f}")
    return 0


def phases_of_a_start(env: dict[str, str]) -> dict[str, list[float]]:
    """{phase: [wall, cpu]} of one process running `PHASES`, its exit included (from its last
    line to its end: the monotonic clock is the system's, the CPU the child's rusage)."""
    import json
    import subprocess

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run([sys.executable, "-c", PHASES], env=env, capture_output=True,
                          text=True, check=True)
    ended = time.monotonic()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    report = json.loads(done.stdout.splitlines()[-1])
    phases: dict[str, list[float]] = report["phases"]
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    phases[EXIT_PHASE] = [ended - report["end"][0], cpu - report["end"][1]]
    return phases
