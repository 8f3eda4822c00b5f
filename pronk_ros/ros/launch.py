"""Launching the node suite: separate processes, own domain, supervised, summarised.

Starts pronk_sim, pronk_controller and (unless disabled) pronk_adapter as separate processes
with the scenario and parameter overrides, in a fresh ROS_DOMAIN_ID with loopback-only
discovery, prefixes and colours their output, and watches the run through a monitor node.
The controller and the adapter are respawned by default (`DEFAULT_RESPAWN`, at most
``respawn_limit`` times each): the simulator's fallback keeps the robot pronking meanwhile and
the new process resumes from the adapter's last estimate (transient local).
Every process of the launch is in a run partition of its own (`environment.run_partition`):
the suite's readers take only the run's writers, whose messages every tool on the domain still
sees. The launch ends when the simulator finishes or a node dies (unless it is to be respawned),
stopping everything with SIGINT -> SIGTERM -> SIGKILL escalation; Ctrl-C does the same. The
simulator stops first, then the rest of the suite; each node waits for its readers'
acknowledgements and logs what it published per topic; the recorder, stopped last, is told those
counts (`published_counts`) and takes messages until it has the last one of each topic.
"""

from __future__ import annotations

import json
import math
import re
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from pronk_ros.core.closed_loop import weighted_error
from pronk_ros.core.errors import PronkError
from pronk_ros.core.scenario import Scenario
from pronk_ros.core.states import Apex
from pronk_ros.ros.environment import (
    dds_running,
    domain_environment,
    reserved_domain,
    ros_environment,
    run_partition,
)
from pronk_ros.ros.processes import ManagedProcess, StopReport

#: Spellings of non-finite numbers that YAML or rcl would turn into NaN or infinity.
NOT_FINITE = {"nan", "inf", "infinity"}
COLOURS = ("\033[36m", "\033[33m", "\033[35m", "\033[32m", "\033[34m")
RESET = "\033[0m"
POLL = 0.05  # s
SIM = "pronk_sim"
MONITOR = "pronk_launch_monitor"
#: The nodes respawned unless the launch says otherwise: both keep no state a restart loses.
DEFAULT_RESPAWN = ("pronk_controller", "pronk_adapter")


@dataclass(frozen=True)
class NodeSpec:
    """A node process to launch: its name, module and ROS parameters."""

    name: str
    module: str
    parameters: dict[str, object] = field(default_factory=dict)
    respawn: bool = False
    #: Parameters a respawned process gets on top (the recorder appends to its bag).
    respawn_parameters: dict[str, object] = field(default_factory=dict)
    #: An observer told the suite's final publish counts by its ``published_counts`` file.
    published_counts: bool = False

    def argv(self, respawned: bool = False) -> list[str]:
        args = [sys.executable, "-m", self.module, "--ros-args"]
        parameters = {**self.parameters, **(self.respawn_parameters if respawned else {})}
        for key, value in parameters.items():
            args += ["-p", f"{key}:={format_value(value)}"]
        return args


def format_value(value: object) -> str:
    """A parameter value as --ros-args spells it (floats round-trip exactly)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


@dataclass
class LaunchOptions:
    """What to launch and how (the `pronk launch` arguments)."""

    scenario: str = "stiffness_low_20"
    adapter: bool = True
    mode: str = "lockstep"
    strides: int | None = None
    rate_factor: float = 1.0
    body_state_rate: float = 100.0
    robot_view: bool = True
    overrides: dict[str, dict[str, object]] = field(default_factory=dict)
    respawn: tuple[str, ...] = DEFAULT_RESPAWN
    respawn_delay: float = 1.0
    respawn_limit: int = 3
    domain_id: int | None = None
    colour: bool = True
    extra_nodes: tuple[NodeSpec, ...] = ()
    monitor_subscribers: int = 1
    status_every: float = 0.0  # s, wall: a progress line this often (0: none)
    miss_budget: float = 0.05  # fraction of the strides that may run on a fallback command
    #: The monitor in the run partition: True in a process that had no DDS participant before
    #: (`pronk launch`); False for a launch inside a process that did or will have others (a
    #: test's), which would otherwise keep this run's partition on the suite's topics for good.
    monitor_in_partition: bool = True


def node_specs(options: LaunchOptions, scenario: Scenario) -> list[NodeSpec]:
    """The suite's processes with their parameters (overrides win)."""
    common = {"scenario": options.scenario}
    listeners = 1 + int(options.adapter) + options.monitor_subscribers + len(options.extra_nodes)
    sim = {**common, "mode": options.mode, "rate_factor": float(options.rate_factor),
           "body_state_rate": float(options.body_state_rate),
           "robot_view": options.robot_view, "subscribers": listeners}
    if options.strides is not None:
        sim["strides"] = options.strides
    controller = {**common, "wait_for_estimate": options.adapter}
    if options.mode == "realtime":
        # Never wait for an estimate past the command deadline (~60 ms of simulated flight).
        controller["estimate_timeout"] = 0.02 / options.rate_factor
    specs = [NodeSpec("pronk_sim", "pronk_ros.ros.sim_node", sim),
             NodeSpec("pronk_controller", "pronk_ros.ros.controller_node", controller)]
    if options.adapter:
        specs.append(NodeSpec("pronk_adapter", "pronk_ros.ros.adapter_node",
                              {**common, "enabled": True}))
    specs += list(options.extra_nodes)
    sim["subscriber_nodes"] = [*([MONITOR] if options.monitor_subscribers else []),
                               *(spec.name for spec in specs[1:])]
    check_override_nodes(options.overrides, [spec.name for spec in specs])
    out = []
    for spec in specs:
        parameters = {**spec.parameters, **options.overrides.get(spec.name, {})}
        out.append(replace(spec, parameters=parameters, respawn=spec.name in options.respawn))
    return out


@dataclass
class LaunchSummary:
    """What the launch saw."""

    strides: int = 0
    final_apex: Apex | None = None
    final_error: float | None = None
    final_stiffness: float | None = None
    falls: int = 0
    misses: dict[str, int] = field(default_factory=dict)
    reports: list[StopReport] = field(default_factory=list)
    replaced: list[StopReport] = field(default_factory=list)  # died, then respawned
    deaths: list[str] = field(default_factory=list)
    respawns: int = 0
    interrupted: bool = False
    wall_time: float = 0.0
    missed_strides: int = 0  # strides the simulator ran on a fallback command
    miss_budget: float = 0.05  # fraction of the strides allowed to be missed
    bag_loss: tuple[int, int] | None = None  # the recorder's sequence gaps and DDS losses
    bag_unrecorded: int = 0  # messages published at the end that the recorder never got
    recorder_respawns: int = 0  # each one a stretch of the run the bag does not hold

    @property
    def over_budget(self) -> bool:
        return self.missed_strides > self.miss_budget * self.strides

    @property
    def ok(self) -> bool:
        """Nothing died, nothing was interrupted, every process ended cleanly, the bag lost
        nothing and the missed strides stayed within the budget."""
        return (not self.deaths and not self.interrupted and all(r.clean for r in self.reports)
                and not any(self.bag_loss or ()) and not self.bag_unrecorded
                and not self.recorder_respawns
                and not self.over_budget)

    def text(self, target: Apex) -> str:
        lines = [f"strides:          {self.strides}"]
        if self.final_apex is not None:
            lines.append(f"final apex:       z = {self.final_apex.height:.4f} m, "
                         f"ydot = {self.final_apex.speed:.4f} m/s (target {target.height} m, "
                         f"{target.speed} m/s)")
            e_z = (self.final_apex.height - target.height) / target.height
            e_v = (self.final_apex.speed - target.speed) / target.speed
            lines.append(f"final error:      e_z = {e_z:+.2%}, e_ydot = {e_v:+.2%}, "
                         f"norm {self.final_error:.2%}")
        if self.final_stiffness is not None:
            lines.append(f"final k_hat:      {self.final_stiffness:.1f} N/m")
        misses = ", ".join(f"{k} {v}" for k, v in sorted(self.misses.items())) or "none"
        over = " (over budget)" if self.over_budget else ""
        lines += [f"misses:           {misses}",
                  f"missed strides:   {self.missed_strides} of {self.strides} (budget "
                  f"{self.miss_budget:.0%}){over}"]
        if self.bag_loss is not None:
            gaps, lost = self.bag_loss
            down, tail = self.recorder_respawns, self.bag_unrecorded
            respawned = (f", recorder respawned {down}x: nothing recorded while it was down"
                         if down else "")
            end = f", missing at the end {tail}" if tail else ""
            lines.append(f"bag lost:         "
                         f"{'none' if gaps + lost + down + tail == 0 else 'MESSAGES'} "
                         f"(sequence gaps {gaps}, DDS lost {lost}{end}{respawned})")
        lines += [f"falls:            {self.falls}",
                  f"respawns:         {self.respawns}",
                  f"wall time:        {self.wall_time:.1f} s"]
        lines += [f"process:          {r.describe()}" for r in self.reports]
        lines += [f"respawned after:  {r.describe()}" for r in self.replaced]
        lines += [f"died:             {d}" for d in self.deaths]
        return "\n".join(lines)


class Monitor:
    """An in-process node that watches apexes, estimates and diagnostics (the simulator's
    count falls: no gait event reader, whose ten nested events a stride were most of what the
    monitor decoded)."""

    def __init__(self, summary: LaunchSummary, target: Apex) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from pronk_msgs.msg import ApexState, StiffnessEstimate
        from rclpy.experimental import EventsExecutor

        from pronk_ros.ros import topics
        from pronk_ros.ros.envelope import screened_subscription
        from pronk_ros.ros.run_identity import RunFollower

        self.summary = summary
        self.run = RunFollower()
        self.target = target
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node(MONITOR, context=self.context)
        # Screened on their envelopes (a flood of another run's messages is rejected undecoded)
        # and spun by the events executor: a wait-set executor costs ~0.4 ms per message here.
        screened_subscription(self.node, ApexState, topics.APEX, self.on_apex, topics.GAIT_QOS,
                              lambda m: self.run.foreign(m.run_id, m.stride),
                              lambda _: self.count("monitor.rejected_apex"))
        screened_subscription(
            self.node, StiffnessEstimate, topics.STIFFNESS, self.on_estimate, topics.GAIT_QOS,
            lambda m: self.run.answer_problem(m.run_id, m.stride, m.stamp),
            lambda _: self.count("monitor.rejected_estimate"))
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.on_diagnostics,
                                      topics.DIAGNOSTICS_QOS)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.spin, name="monitor", daemon=True)
        self.thread.start()

    def spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception:  # a bad message must not blind the summary
                if not self.context.ok():
                    return
                self.count("monitor.callback_error")

    def count(self, key: str) -> None:
        self.summary.misses[key] = self.summary.misses.get(key, 0) + 1

    def on_apex(self, message) -> None:
        try:
            apex = Apex(message.height, message.speed, message.pitch,
                        message.pitch_rate).require_sane()
            error = weighted_error(apex, self.target)
        except (PronkError, ArithmeticError):
            error = math.nan
        stamp = message.header.stamp
        if (not math.isfinite(error)  # NaN, a non-positive height, or absurdly far off
                or self.run.admit_apex(message.run_id, message.stride, stamp)):
            self.count("monitor.rejected_apex")
            return
        self.summary.strides = max(self.summary.strides, message.stride)
        self.summary.final_apex = apex
        self.summary.final_error = error

    def on_estimate(self, message) -> None:
        if (not (math.isfinite(message.stiffness) and message.stiffness > 0.0)
                or self.run.answer_problem(message.run_id, message.stride, message.header.stamp)):
            self.count("monitor.rejected_estimate")
            return
        self.summary.final_stiffness = message.stiffness

    def on_diagnostics(self, message) -> None:
        for status in message.status:
            node = status.name.rsplit("/", 1)[-1]
            for item in status.values:
                if item.key.startswith("missed") or item.key.startswith("rejected"):
                    self.summary.misses[f"{node}.{item.key}"] = int(item.value)
                elif node == SIM and item.key == "falls":
                    self.summary.falls = int(float(item.value))

    def close(self) -> None:
        """Leave the graph at once (a later launch must not count this subscriber)."""
        self.context.try_shutdown()
        self.thread.join(timeout=2.0)
        self.node.destroy_node()


def printer(colour: bool) -> Callable[[str, str], None]:
    lock = threading.Lock()
    colours: dict[str, str] = {}

    def emit(name: str, line: str) -> None:
        with lock:
            if colour:
                code = colours.setdefault(name, COLOURS[len(colours) % len(COLOURS)])
                print(f"{code}[{name}]{RESET} {line}", flush=True)
            else:
                print(f"[{name}] {line}", flush=True)

    return emit


def launch(options: LaunchOptions, scenario: Scenario,
           on_ready: Callable[[int], None] | None = None) -> LaunchSummary:
    """Run the suite until the simulator finishes or a node dies; return what happened."""
    summary = LaunchSummary()
    emit = printer(options.colour and sys.stdout.isatty())
    started = time.monotonic()
    interrupted = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda *_: interrupted.set())
    previous_term = signal.signal(signal.SIGTERM, lambda *_: interrupted.set())
    from pronk_ros.ros import topics

    # The in-process monitor joins the partition only in a process of its own (`pronk launch`):
    # Fast DDS reads a process's profile once (`dds_running`).
    fresh = options.monitor_in_partition and not dds_running()
    with (reserved_domain(options.domain_id) as domain,
          run_partition(topics.TOPIC_QOS) as partition,
          domain_environment(domain, partition if fresh else None),
          tempfile.TemporaryDirectory(prefix="pronk_launch_") as scratch):
        env = ros_environment(domain_id=domain, partition=partition)
        counts_file = Path(scratch) / "published_counts.json"
        specs = node_specs(options, scenario)
        run_nodes = [MONITOR, *(spec.name for spec in specs)]
        specs = [replace(spec, parameters={**spec.parameters, "expected_nodes": run_nodes,
                                           "published_counts": str(counts_file)})
                 if spec.published_counts else spec for spec in specs]
        monitor = Monitor(summary, scenario.target)
        running: dict[str, ManagedProcess] = {}
        attempts: dict[str, int] = {}
        try:
            for spec in specs:
                running[spec.name] = ManagedProcess(spec.name, spec.argv(), env, on_line=emit,
                                                    defer_sigint=True)
            emit("launch", f"domain {domain}: started " + ", ".join(
                f"{name} (pid {process.pid})" for name, process in running.items()))
            emit("launch", f"run partition {partition}" + ("" if fresh else (
                " (the monitor: default partition, this process had DDS before the launch)")))
            if on_ready is not None:
                on_ready(domain)
            strides = next(s.parameters.get("strides", scenario.strides) for s in specs
                           if s.name == "pronk_sim")
            next_status = time.monotonic() + options.status_every
            while not interrupted.is_set():
                if options.status_every and time.monotonic() >= next_status:
                    emit("launch", status_line(summary, strides, time.monotonic() - started))
                    next_status += options.status_every
                sim = running["pronk_sim"]
                if not sim.running():
                    break
                for spec in specs:
                    process = running[spec.name]
                    if process.running() or spec.name == "pronk_sim":
                        continue
                    code = process.popen.returncode
                    emit("launch", f"{spec.name} died (exit code {code})")
                    if spec.respawn and attempts.get(spec.name, 0) < options.respawn_limit:
                        attempts[spec.name] = attempts.get(spec.name, 0) + 1
                        time.sleep(options.respawn_delay)
                        summary.replaced.append(process.report())
                        running[spec.name] = ManagedProcess(spec.name, spec.argv(True), env,
                                                            on_line=emit, defer_sigint=True)
                        summary.respawns += 1
                        emit("launch", f"respawned {spec.name} (pid {running[spec.name].pid}, "
                                       f"{attempts[spec.name]}/{options.respawn_limit})")
                    else:
                        summary.deaths.append(f"{spec.name} exited with {code}")
                        interrupted.set()
                        break
                time.sleep(POLL)
            summary.interrupted = interrupted.is_set() and not summary.deaths
        finally:
            # The simulator first: it ends on a complete stride and waits for its answers (a
            # controller stopped before it would leave it pronking on its fallback); then the
            # rest of the suite, observers (the recorder) last, told what the suite published.
            observers = [spec.name for spec in options.extra_nodes]
            suite = [SIM, *(n for n in reversed(list(running)) if n not in observers + [SIM])]
            for name in suite:
                summary.reports.append(running[name].stop())
            write_published_counts(counts_file, [running[name] for name in suite])
            for name in observers:
                summary.reports.append(running[name].stop())
            monitor.close()
            account_final_counts(summary, running, options.miss_budget)
            signal.signal(signal.SIGINT, previous)
            signal.signal(signal.SIGTERM, previous_term)
    summary.wall_time = time.monotonic() - started
    return summary


def status_line(summary: LaunchSummary, strides: int, elapsed: float) -> str:
    """The launch's progress so far, in one line (never the summary's own wording)."""
    parts = [f"stride {summary.strides}/{strides}", f"{elapsed:.0f} s"]
    if summary.final_error is not None:
        parts.append(f"apex error {summary.final_error:.2%}")
    if summary.final_stiffness is not None:
        parts.append(f"k_hat {summary.final_stiffness:.1f} N/m")
    misses = sum(summary.misses.values())
    parts += [f"misses {misses}", f"falls {summary.falls}"]
    return "status: " + ", ".join(parts)


def published_counts(output: str, name: str) -> dict[str, int]:
    """{topic: messages} of the ``NAME: published TOPIC N, ...`` line a suite node logs when it
    stops (`SuiteNode.published_line`); {} if it logged none (it was killed) or published
    nothing (it was stopped before it started: a node respawned as the run ended)."""
    for line in reversed(output.splitlines()):
        if line.startswith(f"{name}: published "):
            return {topic: int(n) for topic, n in re.findall(r"(/\S+) (\d+)", line)}
    return {}


def write_published_counts(path: Path, processes: Sequence[ManagedProcess]) -> None:
    """The final count of every topic one of ``processes`` alone published, as JSON (the
    recorder's ``published_counts``: it then waits for the last message of each)."""
    counts: dict[str, int] = {}
    shared: set[str] = set()
    for process in processes:
        for topic, n in published_counts(process.output, process.name).items():
            if topic in counts:
                shared.add(topic)
            counts[topic] = n
    path.write_text(json.dumps({t: n for t, n in counts.items() if t not in shared}),
                    encoding="utf-8")


def final_counts(output: str, name: str) -> dict[str, int]:
    """The ``key=N`` counters of the summary line a node logs when it stops."""
    for line in reversed(output.splitlines()):
        if line.startswith(f"{name}: "):
            return {key: int(n) for key, n in re.findall(r"(\w+)=(\d+)", line)}
    return {}


def account_final_counts(summary: LaunchSummary, processes: Mapping[str, ManagedProcess],
                         budget: float) -> None:
    """The nodes' own final counts (the monitor's diagnostics lag by up to a second), the
    simulator's falls, the strides run on a fallback command, and what the recorder lost."""
    summary.miss_budget = budget
    for name, process in processes.items():
        output = process.output
        counts = final_counts(output, name)
        summary.misses.update({f"{name}.{k}": n for k, n in counts.items()
                               if k.startswith(("missed", "rejected"))})
        if name == "pronk_sim":
            summary.missed_strides = (counts.get("missed_deadline", 0)
                                      + counts.get("missed_command", 0))
            if falls := re.search(rf"^{name}: \d+ strides, (\d+) falls", output, re.MULTILINE):
                summary.falls = int(falls[1])
        if loss := re.search(r"sequence gaps (\d+), DDS lost (\d+)"
                             r"(?:, missing at the end (\d+))?", output):
            summary.bag_loss = (int(loss[1]), int(loss[2]))
            summary.bag_unrecorded = int(loss[3] or 0)
            summary.recorder_respawns = sum(r.name == name for r in summary.replaced)


def parse_overrides(items: Sequence[str]) -> dict[str, dict[str, object]]:
    """``node:name:=value`` items (values as YAML scalars, finite numbers) by node name."""
    import yaml

    out: dict[str, dict[str, object]] = {}
    for item in items:
        head, sep, value = item.partition(":=")
        node, colon, name = head.partition(":")
        if not sep or not colon or not node or not name:
            raise ValueError(f"parameter override {item!r} is not NODE:NAME:=VALUE")
        try:
            parsed = yaml.safe_load(value)
        except yaml.YAMLError:
            raise ValueError(f"parameter override {item!r}: {value!r} is not a YAML "
                             f"scalar") from None
        spelled = value.strip().lower().lstrip("+-.")
        if (isinstance(parsed, float) and not math.isfinite(parsed)) or spelled in NOT_FINITE:
            raise ValueError(f"parameter override {item!r}: the value must be finite")
        out.setdefault(node, {})[name] = parsed
    return out


def check_override_nodes(overrides: Mapping[str, object], nodes: Sequence[str]) -> None:
    """Raise PronkError naming an override for a node that is not launched."""
    if unknown := sorted(set(overrides) - set(nodes)):
        raise PronkError(f"--param names unknown node{'s' if len(unknown) > 1 else ''} "
                         f"{', '.join(unknown)} (the nodes are {', '.join(nodes)})")
