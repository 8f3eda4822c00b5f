"""Lockstep strides per second through the ROS pipeline against the in-process runner.

The baseline is `run_closed_loop` on the same scenario in this process. The pipeline is the
real suite (pronk_sim, pronk_controller, pronk_adapter as separate processes over DDS, in a
reserved domain, loopback only). A probe node receives every ApexState and LegCommand and
timestamps them on arrival; the answer latency of stride n is the time from apex n to the
command answering it (two DDS hops plus the adapter's update and the dead-beat solve).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from pronk_ros.core.closed_loop import run_closed_loop
from pronk_ros.core.scenario import load_scenario
from pronk_ros.ros.environment import domain_environment, reserved_domain
from pronk_ros.ros.processes import ManagedProcess


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def in_process_rate(scenario, strides: int, repeats: int) -> float:
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        run = run_closed_loop(scenario, strides=strides)
        elapsed = time.perf_counter() - start
        best = max(best, len(run.records) / elapsed)
    return best


def pipeline(scenario_name: str, plant: str, strides: int, body_rate: float,
             domain: int, robot_view: bool = True) -> tuple[float, list[float]]:
    """(strides/s, per-stride answer latencies [s]) of one lockstep run through ROS."""


    with domain_environment(domain) as env:
        return _pipeline(scenario_name, plant, strides, body_rate, env, robot_view)


def _pipeline(scenario_name: str, plant: str, strides: int, body_rate: float,
              env: dict[str, str], robot_view: bool) -> tuple[float, list[float]]:
    from pronk_msgs.msg import ApexState, LegCommand

    from pronk_ros.ros import topics
    from pronk_ros.ros.spin import OwnNode

    probe = OwnNode("bench_probe")
    node = probe.node
    apex_at: dict[int, float] = {}
    command_at: dict[int, float] = {}
    node.create_subscription(ApexState, topics.APEX,
                             lambda m: apex_at.setdefault(m.stride, time.perf_counter()),
                             topics.GAIT_QOS)
    node.create_subscription(LegCommand, topics.LEG_COMMAND,
                             lambda m: command_at.setdefault(m.stride, time.perf_counter()),
                             topics.ANSWER_QOS)
    common = ["--ros-args", "-p", f"scenario:={scenario_name}"]
    processes = [
        ManagedProcess("controller", [sys.executable, "-m", "pronk_ros.ros.controller_node",
                                      *common], env),
        ManagedProcess("adapter", [sys.executable, "-m", "pronk_ros.ros.adapter_node",
                                   *common], env),
        ManagedProcess("sim", [sys.executable, "-m", "pronk_ros.ros.sim_node", *common,
                               "-p", f"plant:={plant}", "-p", f"strides:={strides}",
                               "-p", "subscribers:=3", "-p", f"body_state_rate:={body_rate}",
                               "-p", f"robot_view:={str(robot_view).lower()}"],
                       env),
    ]
    try:
        probe.spin_until(lambda: not processes[-1].running(), 120.0)
        probe.spin_until(lambda: len(command_at) > strides, 1.0)
    finally:
        for process in reversed(processes):
            process.stop()
        probe.close()
    if len(apex_at) < strides + 1:
        print(f"probe received {len(apex_at)} apexes, {len(command_at)} commands", file=sys.stderr)
        raise RuntimeError(f"the pipeline delivered {len(apex_at)} of {strides + 1} apexes:\n"
                           + processes[-1].output)
    print(f"probe received {len(apex_at)} apexes, {len(command_at)} commands", file=sys.stderr)
    rate = strides / (apex_at[strides] - apex_at[0])
    latency = [command_at[n] - apex_at[n] for n in range(strides) if n in command_at]
    return rate, latency


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench ros", description=__doc__)
    parser.add_argument("--scenario", default="stiffness_low_20")
    parser.add_argument("--plant", choices=("slip", "slimpod"), default="slimpod")
    parser.add_argument("--strides", type=int, default=600)
    parser.add_argument("--body-state-rate", type=float, default=0.0,
                        help="BodyState rate during the run [Hz simulated] (0 = off)")
    parser.add_argument("--no-robot-view", action="store_true",
                        help="no robot markers and TF with the BodyState stream")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario).with_changes(plant=args.plant)
    baseline = in_process_rate(scenario, min(args.strides, 200), repeats=3)
    with reserved_domain() as domain:
        rate, latency = pipeline(args.scenario, args.plant, args.strides,
                                 args.body_state_rate, domain, not args.no_robot_view)
    view = "off" if args.no_robot_view or not args.body_state_rate else "on"
    print(f"scenario {args.scenario}, {args.plant} plant, {args.strides} lockstep strides, "
          f"BodyState {args.body_state_rate:g} Hz, robot view {view}")
    print(f"in-process runner:  {baseline:10.1f} strides/s")
    print(f"ROS pipeline:       {rate:10.1f} strides/s")
    print(f"apex -> command latency: p50 {percentile(latency, 0.5) * 1e3:.3f} ms, "
          f"p99 {percentile(latency, 0.99) * 1e3:.3f} ms, "
          f"mean {statistics.fmean(latency) * 1e3:.3f} ms over {len(latency)} strides")
    print(f"speedup: {rate / baseline:.3f}  (ROS pipeline / in-process; < 1 is the DDS cost)")
    return 0
