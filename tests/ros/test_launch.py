"""The launcher: respawn on request, Ctrl-C stops everything, no orphans, a summary."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pronk_ros.cli import main
from pronk_ros.ros.environment import ros_environment
from pronk_ros.ros.launch import format_value, parse_overrides
from tests.harness import published, start_launch

pytestmark = pytest.mark.ros


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def start_launcher(ros_domain: int, *args: str) -> subprocess.Popen:
    return start_launch(ros_domain, "--param", "pronk_sim:plant:=slip", "--no-record", *args)


def read_until(process: subprocess.Popen, pattern: str, lines: list[str],
               timeout: float = 60.0) -> re.Match:
    deadline = time.monotonic() + timeout
    assert process.stdout is not None
    for line in process.stdout:
        lines.append(line)
        match = re.search(pattern, line)
        if match:
            return match
        if time.monotonic() > deadline:
            break
    raise AssertionError(f"{pattern!r} never appeared:\n" + "".join(lines))


def test_ctrl_c_stops_every_node_and_leaves_no_orphans(ros_domain) -> None:
    launcher = start_launcher(ros_domain, "--mode", "realtime", "--strides", "5000")
    lines: list[str] = []
    started = read_until(launcher, r"started (.*)", lines)
    pids = [int(p) for p in re.findall(r"pid (\d+)", started.group(1))]
    assert len(pids) == 3
    read_until(launcher, r"plant, scenario", lines)
    launcher.send_signal(signal.SIGINT)
    rest, _ = launcher.communicate(timeout=60)
    output = "".join(lines) + rest
    assert launcher.returncode == 130, output  # an interrupted run: as shells report Ctrl-C
    assert "=== pronk launch" in output and "strides:" in output
    deadline = time.monotonic() + 10
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(p) for p in pids), output
    assert len(re.findall(r"returncode 0 \(SIGINT\)", output)) == 3, output


def test_a_respawned_adapter_comes_back(ros_domain, collector_factory) -> None:
    from pronk_msgs.msg import StiffnessEstimate

    from pronk_ros.ros import topics

    collector = collector_factory({topics.STIFFNESS: StiffnessEstimate})
    launcher = start_launcher(ros_domain, "--mode", "realtime", "--rate-factor", "4",
                              "--strides", "150", "--respawn", "pronk_adapter",
                              "--respawn-delay", "0.2",
                              "--param", "pronk_sim:on_fall:=reset",
                              "--miss-budget", "1")  # about the respawn, not the deadlines
    lines: list[str] = []
    started = read_until(launcher, r"pronk_adapter \(pid (\d+)\)", lines)
    assert collector.wait_for(topics.STIFFNESS, 5, timeout=120), "".join(lines)  # it adapts
    os.kill(int(started.group(1)), signal.SIGKILL)
    respawned = read_until(launcher, r"respawned pronk_adapter \(pid (\d+)", lines)
    assert alive(int(respawned.group(1)))
    rest, _ = launcher.communicate(timeout=120)
    output = "".join(lines) + rest
    assert "respawns:         1" in output, output
    assert launcher.returncode == 0, output
    assert "pronk_sim: 150 strides" in output, output


def test_override_parsing_and_parameter_spelling() -> None:
    assert parse_overrides(["pronk_adapter:gain:=0.8", "pronk_sim:plant:=slip"]) == {
        "pronk_adapter": {"gain": 0.8}, "pronk_sim": {"plant": "slip"}}
    with pytest.raises(ValueError, match="NODE:NAME:=VALUE"):
        parse_overrides(["gain:=0.8"])
    assert format_value(True) == "true" and format_value(0.1 + 0.2) == "0.30000000000000004"


@pytest.mark.parametrize("item", ["pronk_adapter:gain:=.nan", "pronk_adapter:gain:=-.inf",
                                  "pronk_adapter:gain:=nan", "pronk_adapter:gain:=[1,"])
def test_overrides_that_are_not_finite_scalars_are_refused(item: str) -> None:
    with pytest.raises(ValueError, match="pronk_adapter:gain"):
        parse_overrides([item])


@pytest.mark.parametrize("argv", [
    ["--rate-factor", "0"], ["--rate-factor", "-2"], ["--rate-factor", "nan"],
    ["--domain-id", "999"], ["--domain-id", "-1"], ["--strides", "0"],
    ["--respawn-delay", "inf"], ["--body-state-rate", "-1"],
])
def test_launch_numbers_out_of_range_are_usage_errors(argv: list[str], capsys) -> None:
    """Before: --rate-factor 0 and --domain-id 999 ended in tracebacks."""
    with pytest.raises(SystemExit) as raised:
        main(["launch", *argv])
    assert raised.value.code == 2
    err = capsys.readouterr().err
    assert argv[0] in err and "Traceback" not in err


def scenario_cases(tmp_path: Path) -> dict[str, Path]:
    (tmp_path / "malformed.yaml").write_text("strides: [1, 2\nplant: :")
    (tmp_path / "latin1.yaml").write_bytes("description: Schrödinger\n".encode("latin-1"))
    (tmp_path / "folder.yaml").mkdir()
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    return {p.stem: p for p in tmp_path.iterdir()}


@pytest.mark.parametrize(("case", "says"), [
    ("malformed", "cannot be read: while parsing"), ("latin1", "'utf-8' codec can't decode"),
    ("folder", "Is a directory"), ("list", "is not a YAML mapping")])
def test_unreadable_scenarios_are_one_line_errors(tmp_path: Path, case: str, says: str,
                                                  capsys) -> None:
    scenario = scenario_cases(tmp_path)[case]
    assert main(["launch", "--scenario", str(scenario), "--no-record"]) == 1
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and err.startswith("pronk launch: error:") and says in err, err


def test_a_bag_that_cannot_be_written_stops_the_launch_before_it_starts(tmp_path: Path,
                                                                        capsys) -> None:
    """Before: the recorder died on it after every node had started, then a traceback."""
    (tmp_path / "file").write_text("not a directory")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("mine")
    for bag, says in ((tmp_path / "file" / "bag", "cannot write a bag at"),
                      (tmp_path / "full", "already exists")):
        assert main(["launch", "--bag", str(bag), "--strides", "2"]) == 1
        out, err = capsys.readouterr()
        assert err.count("\n") == 1 and says in err and "started" not in out, err
    assert (tmp_path / "full" / "x").read_text() == "mine"


def test_unknown_nodes_and_parameters_in_param_are_refused(ros_domain: int, capsys) -> None:
    """Before: both were silently ignored and the run went ahead without the override."""
    assert main(["launch", "--no-record", "--param", "pronk_simulator:plant:=slip"]) == 1
    err = capsys.readouterr().err
    assert err.strip() == ("pronk launch: error: --param names unknown node pronk_simulator "
                           "(the nodes are pronk_sim, pronk_controller, pronk_adapter)")
    launcher = start_launcher(ros_domain, "--param", "pronk_sim:plnt:=slip", "--strides", "3")
    output, _ = launcher.communicate(timeout=120)
    assert launcher.returncode == 1, output
    assert ("pronk_sim: error: unknown parameter plnt (the parameters of pronk_sim are "
            in output), output


def test_a_full_disk_gives_one_clear_line_and_an_orderly_stop(small_disk: Path, tmp_path: Path,
                                                              ros_domain: int) -> None:
    """Before: the ENOSPC line, then a traceback from the recorder's close."""
    result = subprocess.run(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--param", "pronk_sim:plant:=slip",
         "--strides", "400", "--no-colour", "--bag", str(small_disk / "bag"),
         "--domain-id", str(ros_domain)],
        env=ros_environment(domain_id=ros_domain), capture_output=True, text=True, timeout=300)
    output = result.stdout + result.stderr
    assert result.returncode == 1, output
    recorder = [line for line in output.splitlines() if line.startswith("[pronk_recorder]")]
    assert any("No space left on device (ENOSPC)" in line for line in recorder), output
    assert any("pronk bag recover" in line for line in recorder), output
    assert not any("Traceback" in line for line in recorder), output
    assert "died:             pronk_recorder exited with 1" in output
    assert len(re.findall(r"process: +pronk_\w+: returncode", output)) == 4, output
    copy = tmp_path / "copy"
    shutil.copytree(small_disk / "bag", copy)
    recovered = subprocess.run([sys.executable, "-m", "pronk_ros.cli", "bag", "recover",
                                str(copy)], capture_output=True, text=True, timeout=120)
    assert recovered.returncode in (0, 3), recovered.stdout + recovered.stderr
    kept = int(re.search(r"kept (\d+) messages", recovered.stdout).group(1))
    print(f"full disk: the bag keeps {kept} messages after recover")
    assert kept > 0


#: A hostile peer that joined the run's partition (its name is no secret: discovery announces
#: it): three bad apexes once the controller, the adapter and the monitor read /pronk/apex.
HOSTILE_APEXES = """
import math, time
import rclpy
from pronk_msgs.msg import ApexState
from pronk_ros.ros import topics
from pronk_ros.ros.environment import enforce_localhost
from pronk_ros.ros.graph import wait_for_matched
enforce_localhost()
rclpy.init()
node = rclpy.create_node("hostile_apex")
publisher = node.create_publisher(ApexState, topics.APEX, topics.GAIT_QOS)
assert wait_for_matched(publisher, 3, timeout=60), "no run readers"
for bad in (ApexState(stride=2, height=math.nan, speed=1.6),
            ApexState(stride=3, height=-1.0, speed=1.6),
            ApexState(stride=4, height=0.2, speed=math.inf)):
    publisher.publish(bad)
assert publisher.wait_for_all_acked(rclpy.duration.Duration(seconds=30))
print("sent", flush=True)
"""


def test_hostile_apexes_neither_blind_nor_fool_the_summary(ros_domain: int,
                                                           ros_processes) -> None:
    """Before: the first NaN apex killed the monitor thread; the summary stayed at the
    strides seen until then ("misses: none"). The hostile peer is in the run partition (a
    process outside it never reaches the monitor: test_floods.py)."""
    from pronk_ros.ros.environment import PARTITION_VARIABLE

    launcher = start_launcher(ros_domain, "--mode", "realtime", "--rate-factor", "2",
                              "--strides", "40")
    lines: list[str] = []
    partition = read_until(launcher, r"run partition (\S+)", lines)[1]
    read_until(launcher, r"plant, scenario", lines)
    hostile = ros_processes.start("hostile", [sys.executable, "-c", HOSTILE_APEXES],
                                  env={PARTITION_VARIABLE: partition})
    assert hostile.wait(60) == 0, hostile.output
    rest, _ = launcher.communicate(timeout=120)
    output = "".join(lines) + rest
    assert re.search(r"strides: +40\n", output), output
    assert "monitor.rejected_apex 3" in output, output
    assert re.search(r"final error: .*norm \d+\.\d+%", output), output


def test_missed_strides_beyond_the_budget_fail_the_launch(ros_domain: int,
                                                          collector_factory) -> None:
    """Before: a run whose controller froze for seconds reported misses and exited 0."""
    from pronk_msgs.msg import ApexState

    from pronk_ros.ros import topics

    collector = collector_factory({topics.APEX: ApexState})
    launcher = start_launcher(ros_domain, "--mode", "realtime", "--rate-factor", "4",
                              "--strides", "60", "--no-adapter", "--param",
                              "pronk_sim:on_fall:=reset")
    lines: list[str] = []
    pid = int(read_until(launcher, r"pronk_controller \(pid (\d+)\)", lines)[1])
    assert collector.wait_for(topics.APEX, 5, timeout=60), "".join(lines)
    os.kill(pid, signal.SIGSTOP)
    # 8 apexes while it is stopped (was: 3 s of wall time): at least 7 strides missed, over
    # the 5 % budget of 60 (3), however fast the simulator's wall clock runs here.
    assert collector.wait_for(topics.APEX, len(collector.messages[topics.APEX]) + 8,
                              timeout=120), "".join(lines)
    os.kill(pid, signal.SIGCONT)
    rest, _ = launcher.communicate(timeout=180)
    output = "".join(lines) + rest
    missed = re.search(r"missed strides: +(\d+) of 60 \(budget 5%\) \(over budget\)", output)
    assert missed and int(missed[1]) > 3, output
    assert launcher.returncode == 1, output
    assert re.search(r"final error: .*norm \d+\.\d+%", output), output


#: Apexes the run goes on for while the recorder is stopped: four times its queue's depth.
STOPPED_FOR = 20


def test_a_bag_that_lost_messages_fails_the_launch(tmp_path: Path, ros_domain: int,
                                                   collector_factory) -> None:
    """Before: a recorder that lost messages (stopped, with a short queue) still gave exit 0."""
    from pronk_msgs.msg import ApexState

    from pronk_ros.ros import topics

    apexes = collector_factory({topics.APEX: ApexState})
    launcher = start_launch(ros_domain, "--param", "pronk_sim:plant:=slip", "--strides", "80",
                            "--bag", str(tmp_path / "lossy"), "--param",
                            "pronk_recorder:queue_depth:=5", cwd=str(tmp_path))
    lines: list[str] = []
    pid = int(read_until(launcher, r"pronk_recorder \(pid (\d+)\)", lines)[1])
    apexes.wait_until(lambda: apexes.messages[topics.APEX], 120, "the run's first apex",
                      lambda: "".join(lines))
    os.kill(pid, signal.SIGSTOP)  # the lockstep run goes on at full speed meanwhile
    try:
        # Not a time: STOPPED_FOR strides the recorder cannot have taken (the run is 80 long,
        # and a stopped process takes none: the writers' resent backlog overflows its queue).
        stopped_at = len(apexes.messages[topics.APEX])
        apexes.wait_until(lambda: len(apexes.messages[topics.APEX]) >= stopped_at + STOPPED_FOR,
                          120, f"{STOPPED_FOR} apexes while the recorder is stopped (from "
                          f"apex {stopped_at} on)")
    finally:
        os.kill(pid, signal.SIGCONT)
    rest, _ = launcher.communicate(timeout=240)
    output = "".join(lines) + rest
    lost = re.search(r"bag lost: +MESSAGES \(sequence gaps (\d+), DDS lost (\d+)\)", output)
    assert lost and int(lost[1]) + int(lost[2]) > 0, output
    assert launcher.returncode == 1, output
    assert re.search(r"final k_hat: +\d+\.\d N/m", output), output


def test_a_killed_controller_is_respawned_and_resumes_from_the_last_estimate(
        ros_domain: int, collector_factory) -> None:
    """Before: without --respawn the run ended with the controller; with it, the new controller
    started from the scenario's k_hat (9600 N/m, not the converged ~16900): +31 % height error
    for ~8 strides.

    The run is endless and stopped (Ctrl-C) once the new process has answered: at 07df93f a
    150-stride run on the faster CI machine had answered every stride before the kill, the
    controller was respawned as the run ended and stopped before it answered one."""
    from pronk_msgs.msg import LegCommand, StiffnessEstimate

    from pronk_ros.core.scenario import load_scenario
    from pronk_ros.ros import topics

    collector = collector_factory({topics.LEG_COMMAND: LegCommand,
                                   topics.STIFFNESS: StiffnessEstimate})
    launcher = start_launcher(ros_domain, "--strides", "100000", "--respawn-delay", "0.2")
    lines: list[str] = []
    pid = int(read_until(launcher, r"pronk_controller \(pid (\d+)\)", lines)[1])
    assert collector.wait_for(topics.LEG_COMMAND, 30, timeout=120), "".join(lines)
    os.kill(pid, signal.SIGKILL)
    read_until(launcher, r"respawned pronk_controller \(pid \d+, 1/3\)", lines)

    def new_writer() -> int:
        """How many commands the respawned controller (a new writer: its sequence numbers
        start again at 1) has sent so far."""
        numbers = [i["publication_sequence_number"] for i in
                   list(collector.infos[topics.LEG_COMMAND])[30:]]
        return len(numbers) - numbers.index(1) if 1 in numbers else 0
    collector.wait_until(lambda: new_writer() >= 3, timeout=120,
                         what="3 commands of the respawned controller",
                         context=lambda: "".join(lines))
    launcher.send_signal(signal.SIGINT)
    rest, _ = launcher.communicate(timeout=240)
    output = "".join(lines) + rest
    assert launcher.returncode == 130, output  # interrupted, nothing else wrong
    assert "respawns:         1" in output and "died:" not in output, output
    assert len(re.findall(r"process: .* returncode 0 \(SIGINT\)", output)) == 3, output
    # Every node has stopped: what the respawned controller and the adapter say they
    # published is all in, or on its way.
    answers = published(output, "pronk_controller")[topics.LEG_COMMAND]
    sent = published(output, "pronk_adapter")[topics.STIFFNESS]
    collector.wait_until(
        lambda: (len(collector.messages[topics.STIFFNESS]) >= sent and [
            i["publication_sequence_number"] for i in collector.infos[topics.LEG_COMMAND][
                -answers:]] == list(range(1, answers + 1))),
        timeout=30, what=f"the respawned controller's {answers} commands and {sent} estimates",
        context=lambda: output)
    commands = collector.messages[topics.LEG_COMMAND]
    estimates = collector.messages[topics.STIFFNESS]
    resumed = commands[-answers]  # the first answer of the new process
    answered = commands[-answers - 1].stride  # the last one of the killed process
    before = [m.stiffness for m in estimates if m.stride <= resumed.stride]
    initial = load_scenario("stiffness_low_20").map_params().stiffness
    assert resumed.map_stiffness == before[-1] != initial, (resumed, before[-3:])
    print(f"controller killed after stride {answered}; the respawned one "
          f"answered stride {resumed.stride} with k_hat {resumed.map_stiffness:.1f} N/m "
          f"(scenario {initial:.1f})")


def test_a_respawned_recorder_is_told_to_append() -> None:
    """The default suite's part of the SIGKILL test below (slow: ~30 s of launch): only a
    respawned recorder gets ``append`` (a first one still refuses an existing directory)."""
    from pronk_ros.core.scenario import load_scenario
    from pronk_ros.ros.launch import LaunchOptions, node_specs
    from pronk_ros.ros.recorder_node import recorder_spec

    options = LaunchOptions(respawn=("pronk_recorder",),
                            extra_nodes=(recorder_spec(Path("bag"), adapter=True),))
    recorder = node_specs(options, load_scenario(options.scenario))[-1]
    assert recorder.respawn and "append:=true" in recorder.argv(respawned=True)
    assert not any("append" in arg for arg in recorder.argv())


@pytest.mark.slow
def test_a_killed_recorder_is_respawned_and_appends_a_split_to_the_same_bag(
        tmp_path: Path, ros_domain: int, collector_factory) -> None:
    """Before: the respawned recorder refused the existing bag directory and died again, so the
    rest of the run was never recorded. Lockstep, stopped by Ctrl-C once the new recorder has
    recorded apexes: independent of the machine's speed."""
    from diagnostic_msgs.msg import DiagnosticArray

    from pronk_ros.bag.reader import read_bag_summary, read_messages
    from pronk_ros.ros import topics
    from tests.bag.bag_samples import read_anyreader

    bag = tmp_path / "respawned"
    first, second = bag / "respawned_0.mcap", bag / "respawned_1.mcap"
    collector = collector_factory({topics.DIAGNOSTICS: DiagnosticArray})
    launcher = start_launch(ros_domain, "--param", "pronk_sim:plant:=slip", "--strides",
                            "100000", "--bag", str(bag), "--respawn", "pronk_recorder",
                            "--respawn-delay", "0")
    lines: list[str] = []

    def apexes_reach(storage: Path) -> None:
        """Until the recorder started last says it recorded apexes and a chunk written after
        that is on disk (every second)."""
        since = len(collector.messages[topics.DIAGNOSTICS])
        deadline = time.monotonic() + 120
        while not any(v.key == "recorded /pronk/apex" for m in
                      collector.messages[topics.DIAGNOSTICS][since:] for s in m.status
                      if s.name == "/pronk_recorder" for v in s.values):
            assert time.monotonic() < deadline and launcher.poll() is None, "".join(lines)
            time.sleep(0.05)
        size = storage.stat().st_size
        while storage.stat().st_size == size:
            assert time.monotonic() < deadline, "".join(lines)
            time.sleep(0.05)

    pid = int(read_until(launcher, r"pronk_recorder \(pid (\d+)\)", lines)[1])
    apexes_reach(first)
    os.kill(pid, signal.SIGKILL)
    read_until(launcher, r"respawned pronk_recorder \(pid \d+, 1/3\)", lines)
    apexes_reach(second)
    launcher.send_signal(signal.SIGINT)
    rest, _ = launcher.communicate(timeout=120)
    output = "".join(lines) + rest
    assert launcher.returncode == 130, output
    assert re.search(r"bag lost: +MESSAGES \(sequence gaps \d+, DDS lost \d+, recorder "
                     r"respawned 1x", output), output
    summary = read_bag_summary(bag)  # what `pronk bag info` reads: metadata.yaml and each file
    assert [f.path for f in summary.metadata.files] == [first.name, second.name]
    assert not summary.warnings, summary.warnings
    by_topic = {t.metadata.name: t.message_count for t in summary.topics}
    assert summary.metadata.message_count == sum(by_topic.values())
    strides = [d.message.stride for d in read_anyreader(bag) if d.topic == topics.APEX]
    assert len(strides) == by_topic[topics.APEX]  # rosbags reads every file, all of each
    per_file = [sum(1 for _ in read_messages(path, topics=[topics.APEX]))
                for path in (first, second)]
    assert sum(per_file) == len(strides) and min(per_file) > 0, (per_file, output)
    jumps = [(a, b) for a, b in zip(strides, strides[1:], strict=False) if b != a + 1]
    print(f"apexes {per_file} in the two files; strides {strides[0]}..{strides[-1]}, "
          f"not recorded while the recorder was down: {jumps}")
    assert len(jumps) == 1 and jumps[0][1] > jumps[0][0], jumps  # one hole, at the kill
    info = subprocess.run([sys.executable, "-m", "pronk_ros.cli", "bag", "info", str(bag)],
                          capture_output=True, text=True, timeout=60)
    assert info.returncode == 0, info.stdout + info.stderr
    assert f"Messages:          {summary.metadata.message_count}" in info.stdout, info.stdout


@pytest.mark.parametrize("module", ["pronk_ros.ros.controller_node",
                                    "pronk_ros.ros.recorder_node"])
def test_a_launched_node_sigint_while_it_still_imports_ends_with_0(ros_domain: int, module: str,
                                                                   tmp_path: Path) -> None:
    """Before: Python's default handler raised KeyboardInterrupt in the node's imports and the
    process ended with -2 (SIGINT), not the 0 of an orderly stop. The launcher starts its nodes
    with SIGINT blocked until their handler is in place (`defer_sigint`)."""
    from pronk_ros.ros.processes import ManagedProcess

    argv = [sys.executable, "-m", module, "--ros-args", "-p", f"output:={tmp_path / 'bag'}",
            "-p", "all:=true"] if "recorder" in module else [sys.executable, "-m", module]
    node = ManagedProcess("node", argv, ros_environment(domain_id=ros_domain),
                          defer_sigint=True)
    node.send(signal.SIGINT)  # Popen returns once exec is done: the interpreter is starting
    code = node.wait(60)
    report = node.stop()  # the rest of the ladder only if the SIGINT did not end it
    assert code == 0 and report.signals == ("SIGINT",), (report, node.output)
    assert "Traceback" not in node.output, node.output
