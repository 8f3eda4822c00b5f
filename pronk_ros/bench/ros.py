"""Lockstep strides per second through the ROS pipeline against the in-process runner, in two
configurations, each beside the in-process rate measured just before it:

* stripped: pronk_sim, pronk_controller, pronk_adapter as separate processes over DDS (in a
  reserved domain, loopback only), BodyState off, no recorder; a probe node receives every
  ApexState and LegCommand;
* stripped, composed: the same with the controller and the adapter as two nodes of one process
  on one executor (`pronk_ros.ros.composed`);
* main job: `pronk launch` as users run it (recorder on, BodyState at its default rate with the
  robot view, the launcher's monitor), read back from its bag; with the CPU per stride of each
  of its processes (their CPU times sampled every 0.1 s, between the first and the last sample
  within its strides, over the strides published between: start-up and shutdown excluded).

The answer latency of stride n is from the apex's publication to the publication of the command
answering it (both DDS source timestamps, stored in the bag as publish times): the hops to the
controller and the adapter, the adapter's update, its hop and the dead-beat solve; the last hop
back to the simulator is not included (a receive time would be the probe's or the recorder's,
late by however long their process waited for the CPU). The bag's sequence gaps are the
recorder's (the launch summary's ``bag lost`` line).

A stride's lockstep cycle is split at the three publications on its critical path (`hops`):
apex n -> estimate n (the hop to the adapter and its update), estimate n -> command n (the hop
to the controller and its solve; the solve alone is the command's ``solve_time``), command n ->
apex n+1 (the hop back to the simulator and the plant's stride).
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from pronk_ros.core.closed_loop import run_closed_loop
from pronk_ros.core.scenario import load_scenario
from pronk_ros.ros.environment import domain_environment, reserved_domain, ros_environment
from pronk_ros.ros.processes import ManagedProcess


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


#: The critical path of a lockstep stride, between the publications it is split at.
HOPS = (("apex -> estimate", "apex", "estimate", 0), ("estimate -> command", "estimate",
        "command", 0), ("command -> next apex", "command", "apex", 1))


def hops(published: dict[str, dict[int, int]]) -> dict[str, list[float]]:
    """Per hop of `HOPS`, its durations [s] over the strides that have both ends;
    ``published``: topic ("apex", "estimate", "command") -> stride -> publication [ns]."""
    out = {}
    for label, start, end, next_stride in HOPS:
        first, then = published[start], published[end]
        out[label] = [(then[n + next_stride] - first[n]) * 1e-9 for n in first
                      if n + next_stride in then]
    return out


def in_process_rate(scenario, strides: int, repeats: int) -> float:
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        run = run_closed_loop(scenario, strides=strides)
        elapsed = time.perf_counter() - start
        best = max(best, len(run.records) / elapsed)
    return best


@dataclass
class Run:
    """One lockstep run through ROS: its rate, and per topic of `HOPS` the publication [ns,
    DDS source timestamp] of each stride's message."""

    rate: float
    published: dict[str, dict[int, int]]
    solve_times: list[float]  # s, each command's own solve_time
    lost: str = ""  # the main job's ``bag lost`` line
    cpu: dict[str, float] = field(default_factory=dict)  # the main job's CPU per stride [s]

    def latency(self) -> list[float]:
        """Apex -> command publication per stride [s]."""
        apex, command = self.published["apex"], self.published["command"]
        return [(command[n] - apex[n]) * 1e-9 for n in apex if n in command]


def pipeline(scenario_name: str, plant: str, strides: int, body_rate: float,
             domain: int, robot_view: bool = True, composed: bool = False) -> Run:
    """One lockstep run through ROS; ``composed``: the controller and the adapter in one
    process."""
    with domain_environment(domain) as env:
        return _pipeline(scenario_name, plant, strides, body_rate, env, robot_view, composed)


def _pipeline(scenario_name: str, plant: str, strides: int, body_rate: float,
              env: dict[str, str], robot_view: bool, composed: bool) -> Run:
    from pronk_msgs.msg import ApexState, LegCommand, StiffnessEstimate

    from pronk_ros.ros import topics
    from pronk_ros.ros.spin import OwnNode

    probe = OwnNode("bench_probe")
    node = probe.node
    published: dict[str, dict[int, int]] = {"apex": {}, "estimate": {}, "command": {}}
    solve_times: list[float] = []

    def stamp(key: str):
        # DDS source timestamps [ns, system clock]: each message's publication.
        def record(message, info) -> None:
            published[key].setdefault(message.stride, info["source_timestamp"])
            if key == "command":
                solve_times.append(message.solve_time)
        return record

    node.create_subscription(ApexState, topics.APEX, stamp("apex"), topics.GAIT_QOS)
    node.create_subscription(StiffnessEstimate, topics.STIFFNESS, stamp("estimate"),
                             topics.ANSWER_QOS)
    node.create_subscription(LegCommand, topics.LEG_COMMAND, stamp("command"),
                             topics.ANSWER_QOS)
    common = ["--ros-args", "-p", f"scenario:={scenario_name}"]
    modules = ["composed"] if composed else ["controller_node", "adapter_node"]
    processes = [
        *(ManagedProcess(module, [sys.executable, "-m", f"pronk_ros.ros.{module}", *common],
                         env) for module in modules),
        ManagedProcess("sim", [sys.executable, "-m", "pronk_ros.ros.sim_node", *common,
                               "-p", f"plant:={plant}", "-p", f"strides:={strides}",
                               "-p", "subscribers:=3", "-p", f"body_state_rate:={body_rate}",
                               "-p", f"robot_view:={str(robot_view).lower()}"],
                       env),
    ]
    apex_at, command_at = published["apex"], published["command"]
    try:
        probe.spin_until(lambda: not processes[-1].running(), 120.0)
        probe.spin_until(lambda: len(command_at) > strides, 1.0)
    finally:
        for process in reversed(processes):
            process.stop()
        probe.close()
    print(f"probe received {len(apex_at)} apexes, {len(command_at)} commands", file=sys.stderr)
    if len(apex_at) < strides + 1:
        raise RuntimeError(f"the pipeline delivered {len(apex_at)} of {strides + 1} apexes:\n"
                           + processes[-1].output)
    rate = strides / ((apex_at[strides] - apex_at[0]) * 1e-9)
    return Run(rate, published, solve_times)


def main_job(scenario_name: str, plant: str, strides: int, domain: int) -> Run:
    """A lockstep `pronk launch` as the main job runs it, from its bag (``lost``: the
    summary's ``bag lost`` line)."""
    from rclpy.serialization import deserialize_message

    from pronk_ros.bag.reader import read_messages
    from pronk_ros.messages.introspection import message_class

    keys = {"/pronk/apex": "apex", "/pronk/stiffness": "estimate",
            "/pronk/leg_command": "command"}
    published: dict[str, dict[int, int]] = {key: {} for key in keys.values()}
    solve_times: list[float] = []
    with tempfile.TemporaryDirectory(prefix="pronk-bench-ros-") as tmp:
        bag = Path(tmp) / "main_job"
        with open(Path(tmp) / "out", "w+") as out, open(Path(tmp) / "err", "w+") as err:
            launch = subprocess.Popen(
                [sys.executable, "-m", "pronk_ros.cli", "launch", "--scenario", scenario_name,
                 "--param", f"pronk_sim:plant:={plant}", "--strides", str(strides),
                 "--no-colour", "--bag", str(bag), "--domain-id", str(domain)],
                env=ros_environment(domain_id=domain), stdout=out, stderr=err, text=True)
            cpu = process_cpu(launch, time.monotonic() + 900)
            out.seek(0)
            err.seek(0)
            stdout, stderr = out.read(), err.read()
        lost = re.search(r"^bag lost: +(.*)$", stdout, re.MULTILINE)
        if launch.returncode not in (0, 1) or lost is None:
            raise RuntimeError(f"pronk launch failed:\n{stdout[-3000:]}{stderr}")
        for record in read_messages(bag, list(keys)):
            message = deserialize_message(record.data, message_class(record.type_name))
            published[keys[record.topic]].setdefault(message.stride, record.publish_time_ns)
            if record.topic == "/pronk/leg_command":
                solve_times.append(message.solve_time)
    apex_at = published["apex"]
    last = max(apex_at)
    return Run(last / ((apex_at[last] - apex_at[0]) * 1e-9), published, solve_times, lost[1],
               cpu_per_stride(cpu, apex_at))


#: A main job's process by its command line (the launcher: the rest).
PROCESS_NAMES = (("sim_node", "simulator"), ("controller_node", "controller"),
                 ("adapter_node", "adapter"), ("recorder_node", "recorder"))


def process_cpu(launch: subprocess.Popen, deadline: float) -> list[tuple[int, dict[str, float]]]:
    """Until ``launch`` ends: every 0.1 s the wall time [ns, system clock, as DDS stamps] and
    the CPU time [s] of the launch and each of its node processes (by `PROCESS_NAMES`)."""
    import psutil

    samples: list[tuple[int, dict[str, float]]] = []
    root = psutil.Process(launch.pid)
    while launch.poll() is None:
        if time.monotonic() > deadline:
            launch.kill()
            raise RuntimeError("pronk launch did not end within 900 s")
        cpu: dict[str, float] = {}
        try:
            for process in [root, *root.children(recursive=True)]:
                command = " ".join(process.cmdline())
                name = next((n for key, n in PROCESS_NAMES if key in command), "launcher")
                times = process.cpu_times()
                cpu[name] = cpu.get(name, 0.0) + times.user + times.system
        except psutil.Error:
            pass  # a process ended meanwhile: take the next sample
        else:
            samples.append((time.time_ns(), cpu))
        time.sleep(0.1)
    return samples


def cpu_per_stride(samples: list[tuple[int, dict[str, float]]],
                   apex_at: dict[int, int]) -> dict[str, float]:
    """CPU per stride [s] of each process between the first and the last sample that fall
    within the strides (start-up and the end excluded), over the apexes published between."""
    times = sorted(apex_at.values())
    inside = [(t, cpu) for t, cpu in samples if times[0] <= t <= times[-1]]
    if len(inside) < 2:
        return {}
    (start, first), (end, final) = inside[0], inside[-1]
    strides = sum(start <= t <= end for t in times)
    if strides < 2 or set(first) != set(final):
        return {}
    return {name: (final[name] - first[name]) / strides for name in final}


def report(label: str, baseline: float, run: Run, figures: dict[str, float],
           key: str) -> None:
    latency = run.latency()
    figures.update({f"{key}_strides_per_s": run.rate,
                    f"{key}_in_process_strides_per_s": baseline,
                    f"{key}_ratio": run.rate / baseline,
                    f"{key}_latency_p50_ms": percentile(latency, 0.5) * 1e3,
                    f"{key}_latency_p99_ms": percentile(latency, 0.99) * 1e3})
    print(f"{label}: in-process runner {baseline:8.1f} strides/s, ROS {run.rate:8.1f} strides/s "
          f"= {run.rate / baseline:.3f} of in-process")
    print(f"  apex -> command latency: p50 {percentile(latency, 0.5) * 1e3:.3f} ms, "
          f"p99 {percentile(latency, 0.99) * 1e3:.3f} ms, "
          f"mean {statistics.fmean(latency) * 1e3:.3f} ms over {len(latency)} strides")
    parts = []
    for label, durations in hops(run.published).items():
        if durations:
            parts.append(f"{label} {percentile(durations, 0.5) * 1e3:.3f}/"
                         f"{percentile(durations, 0.99) * 1e3:.3f}")
    if run.solve_times:
        parts.append(f"(solve alone {percentile(run.solve_times, 0.5) * 1e3:.3f}/"
                     f"{percentile(run.solve_times, 0.99) * 1e3:.3f})")
    print(f"  per hop p50/p99 [ms]: {', '.join(parts)}")


def main(argv: list[str], figures: dict[str, float] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench ros", description=__doc__)
    parser.add_argument("--scenario", default="stiffness_low_20")
    parser.add_argument("--plant", choices=("slip", "slimpod"), default="slimpod")
    parser.add_argument("--strides", type=int, default=600)
    parser.add_argument("--body-state-rate", type=float, default=0.0,
                        help="stripped configuration: BodyState rate [Hz simulated] (0 = off)")
    parser.add_argument("--no-robot-view", action="store_true",
                        help="stripped configuration: no robot markers and TF with BodyState")
    parser.add_argument("--no-main-job", action="store_true",
                        help="only the stripped configuration")
    parser.add_argument("--no-composed", action="store_true",
                        help="no stripped run with the controller and the adapter composed")
    args = parser.parse_args(argv)
    figures = {} if figures is None else figures
    scenario = load_scenario(args.scenario).with_changes(plant=args.plant)
    baselines = min(args.strides, 200)
    view = "off" if args.no_robot_view or not args.body_state_rate else "on"
    print(f"scenario {args.scenario}, {args.plant} plant, {args.strides} lockstep strides")
    with reserved_domain() as domain:
        baseline = in_process_rate(scenario, baselines, repeats=3)
        stripped = pipeline(args.scenario, args.plant, args.strides, args.body_state_rate,
                            domain, not args.no_robot_view)
        report(f"stripped (BodyState {args.body_state_rate:g} Hz, robot view {view}, no "
               "recorder)", baseline, stripped, figures, "stripped")
        speedup = stripped.rate / baseline
        if not args.no_composed:
            composed_baseline = in_process_rate(scenario, baselines, repeats=3)
            composed = pipeline(args.scenario, args.plant, args.strides, args.body_state_rate,
                                domain, not args.no_robot_view, composed=True)
            report("stripped, composed (controller and adapter in one process)",
                   composed_baseline, composed, figures, "composed")
            print(f"  composed / default: {composed.rate / stripped.rate:.3f} (rates), "
                  f"{composed.rate / composed_baseline / speedup:.3f} (ratios to in-process)")
        if not args.no_main_job:
            job_baseline = in_process_rate(scenario, baselines, repeats=3)
            job = main_job(args.scenario, args.plant, args.strides, domain)
            report("main job (pronk launch: recorder, BodyState 100 Hz, robot view)",
                   job_baseline, job, figures, "main_job")
            print(f"  bag lost: {job.lost}")
            if job.cpu:
                print("  CPU per stride [ms]: " + ", ".join(
                    f"{name} {seconds * 1e3:.2f}" for name, seconds in job.cpu.items())
                      + f"; all {sum(job.cpu.values()) * 1e3:.2f}")
                figures.update({f"main_job_cpu_{name}_ms": seconds * 1e3
                                for name, seconds in job.cpu.items()})
            if gaps := re.search(r"sequence gaps (\d+), DDS lost (\d+)", job.lost):
                figures["main_job_sequence_gaps"] = float(gaps[1])
                figures["main_job_dds_lost"] = float(gaps[2])
            speedup = job.rate / job_baseline
    print("targets: main job >= 0.5 of in-process, zero sequence gaps, p99 < 1 ms; stripped "
          ">= 1000 strides/s")
    figures["speedup"] = speedup
    print(f"speedup: {speedup:.3f}  (ROS / in-process, the main job's unless --no-main-job; "
          "< 1 is the DDS cost)")
    return 0
