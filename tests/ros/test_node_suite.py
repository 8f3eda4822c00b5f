"""The three nodes over real DDS in separate processes reproduce the in-process closed loop."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from pronk_msgs.msg import ApexState, LegCommand, StiffnessEstimate

from pronk_ros.core.closed_loop import run_closed_loop
from pronk_ros.core.exchange import ControllerStep
from pronk_ros.core.scenario import load_scenario
from pronk_ros.ros import topics

pytestmark = pytest.mark.ros
TOPICS = {topics.APEX: ApexState, topics.LEG_COMMAND: LegCommand,
          topics.STIFFNESS: StiffnessEstimate}


def start_suite(ros_processes, plant: str, strides: int, *, listeners: int,
                sim_args: tuple[str, ...] = (), adapter: bool = True,
                controller_args: tuple[str, ...] = (),
                adapter_args: tuple[str, ...] = (),
                scenario: str = "stiffness_low_20", composed: bool = False) -> None:
    """``composed``: the controller and the adapter as two nodes of one process, each node's
    own parameters prefixed with its name."""
    common = ("--ros-args", "-p", f"scenario:={scenario}")
    controller_args = ("-p", f"wait_for_estimate:={'true' if adapter else 'false'}",
                       *controller_args)
    if composed:
        assert adapter

        def prefixed(node: str, args: tuple[str, ...]) -> list[str]:
            return [f"{node}:{a}" if i % 2 else a for i, a in enumerate(args)]

        ros_processes.start_module("composed", "pronk_ros.ros.composed", *common,
                                   *prefixed("pronk_controller", controller_args),
                                   *prefixed("pronk_adapter", adapter_args))
    else:
        ros_processes.start_module("controller", "pronk_ros.ros.controller_node", *common,
                                   *controller_args)
    if adapter and not composed:
        ros_processes.start_module("adapter", "pronk_ros.ros.adapter_node", *common,
                                   *adapter_args)
    ros_processes.start_module("sim", "pronk_ros.ros.sim_node", *common, "-p",
                               f"plant:={plant}", "-p", f"strides:={strides}", "-p",
                               f"subscribers:={listeners}", "-p", "body_state_rate:=0.0",
                               *sim_args)


@pytest.mark.parametrize("adaptive, law", [(True, "mit"), (False, "mit"), (True, "mit2")],
                         ids=["adaptive", "fixed", "two-parameter"])
@pytest.mark.parametrize("plant", ["slip", "slimpod"])
def test_lockstep_nodes_equal_the_in_process_runner(plant, adaptive, law, ros_processes,
                                                    collector_factory) -> None:
    """The paper's law, no adaptation, and our two-parameter law (the adapter's ``law``
    option, which also moves the map's output bias). The two-parameter SLIP run has the
    controller and the adapter composed in one process (`pronk_ros.ros.composed`)."""
    strides = 25
    scenario = load_scenario("stiffness_low_20").with_changes(plant=plant, strides=strides)
    scenario = scenario.with_changes(adapter=replace(scenario.adapter, law=law))
    expected = run_closed_loop(scenario, adaptive=adaptive)
    assert expected.failure is None, "the reference run must complete"
    controller = ControllerStep(scenario)
    collector = collector_factory(TOPICS)
    start_suite(ros_processes, plant, strides, listeners=3 if adaptive else 2,
                adapter=adaptive, adapter_args=("-p", f"law:={law}"),
                composed=plant == "slip" and law == "mit2")
    sim = ros_processes.processes[-1]
    assert sim.wait(120) == 0, sim.output
    # Three writers: a datagram repaired late holds one topic back after another is all in
    # (CI: estimate 19 missing when the commands were all there). Wait for every stride read.
    answered = [r.stride for r in expected.records]
    collector.wait_for_strides({topics.APEX: range(strides + 1),
                                topics.LEG_COMMAND: {*answered, strides},
                                topics.STIFFNESS: [n for n in answered if n > 0 and adaptive]},
                               timeout=30)
    apexes = {m.stride: m for m in collector.messages[topics.APEX]}
    commands = {m.stride: m for m in collector.messages[topics.LEG_COMMAND]}
    estimates = {m.stride: m for m in collector.messages[topics.STIFFNESS]}
    assert sorted(apexes) == list(range(strides + 1))
    for record in expected.records:
        n = record.stride
        apex, command = apexes[n], commands[n]
        assert apex.height == pytest.approx(record.apex.height, abs=1e-9)
        assert apex.speed == pytest.approx(record.apex.speed, abs=1e-9)
        assert apex.pitch == pytest.approx(record.apex.pitch, abs=1e-9)
        u = record.solution.command
        assert command.touchdown_angle == pytest.approx(u.angle, abs=1e-9)
        assert command.input_set == scenario.input_set == "traction"
        assert command.hip_torque == pytest.approx(u.torque, abs=1e-9)
        assert command.touchdown_length == pytest.approx(u.r_td, abs=1e-9)
        assert command.liftoff_length == pytest.approx(u.r_lo, abs=1e-9)
        assert command.map_stiffness == pytest.approx(record.stiffness, abs=1e-9)
        assert command.map_output_bias == pytest.approx(record.output_bias, abs=1e-9)
        assert command.predicted_height == pytest.approx(record.solution.predicted_apex.height,
                                                         abs=1e-9)
        sensitivity = controller.sensitivity(record.apex, u, record.stiffness,
                                             record.output_bias)
        assert list(command.sensitivity_height) == pytest.approx(sensitivity.height, rel=1e-9)
        assert list(command.sensitivity_speed) == pytest.approx(sensitivity.speed, rel=1e-9)
        if n > 0 and adaptive:
            assert estimates[n].stiffness == pytest.approx(record.update.stiffness, abs=1e-9)
            assert estimates[n].accepted == record.update.accepted
            assert estimates[n].output_bias == pytest.approx(record.update.output_bias,
                                                             abs=1e-9)
    assert bool(estimates) == adaptive
    final = expected.apexes[-1]
    assert apexes[strides].height == pytest.approx(final.height, abs=1e-9)
    assert not math.isnan(commands[strides].predicted_height)
    moved = abs(expected.records[-1].output_bias - scenario.map_output_bias) > 1e-4
    assert moved == (law == "mit2")


def test_lockstep_constant_torque_on_the_bilateral_contact_equals_the_runner(
        ros_processes, collector_factory, tmp_path) -> None:
    """The earlier sessions' default, now an ablation (constant-torque SLIP-T on legs that may
    pull): LegCommand.input_set carries it to the simulator; the node suite is the in-process
    loop to 1e-9 (the default, traction on the honest contact, is the test above)."""
    strides = 15
    path = tmp_path / "torque_bilateral.yaml"
    path.write_text("strides: 15\nmap_stiffness_error: -0.2\ninput_set: torque\n"
                    "contact: bilateral\n", encoding="utf-8")
    scenario = load_scenario(path)
    expected = run_closed_loop(scenario, adaptive=True)
    assert expected.failure is None, "the reference run must complete"
    collector = collector_factory(TOPICS)
    start_suite(ros_processes, "slimpod", strides, listeners=3, scenario=str(path))
    sim = ros_processes.processes[-1]
    assert sim.wait(120) == 0, sim.output
    collector.wait_for_strides({topics.APEX: range(strides + 1),
                                topics.LEG_COMMAND: [r.stride for r in expected.records]},
                               timeout=30)
    apexes = {m.stride: m for m in collector.messages[topics.APEX]}
    commands = {m.stride: m for m in collector.messages[topics.LEG_COMMAND]}
    for record in expected.records:
        apex, command = apexes[record.stride], commands[record.stride]
        assert command.input_set == "torque"
        assert command.hip_torque == pytest.approx(record.solution.command.torque, abs=1e-9)
        assert apex.height == pytest.approx(record.apex.height, abs=1e-9)
        assert apex.speed == pytest.approx(record.apex.speed, abs=1e-9)
        assert apex.pitch == pytest.approx(record.apex.pitch, abs=1e-9)
    assert apexes[strides].height == pytest.approx(expected.apexes[-1].height, abs=1e-9)


def test_the_controller_loads_its_kernels_before_the_run_can_start(ros_processes) -> None:
    """The controller's first solve loads its compiled kernels (over 5 s under load: a lockstep
    run missed its first command). It does it before its ApexState reader exists, so nothing is
    loaded once the simulator, which waits for that reader, has started the run."""
    controller = ros_processes.start_module(
        "controller", "pronk_ros.ros.controller_node", "--ros-args", "-p",
        "scenario:=stiffness_low_20", "-p", "wait_for_estimate:=false",
        env={"NUMBA_DEBUG_CACHE": "1", "PYTHONUNBUFFERED": "1"})
    sim = ros_processes.start_module(
        "sim", "pronk_ros.ros.sim_node", "--ros-args", "-p", "scenario:=stiffness_low_20",
        "-p", "plant:=slip", "-p", "strides:=2", "-p", "subscribers:=1", "-p",
        "body_state_rate:=0.0")
    assert sim.wait(120) == 0, sim.output
    assert "missed_command" not in sim.output, sim.output
    lines = controller.output.splitlines()
    ready = next(i for i, line in enumerate(lines) if "ready: warm-up solve" in line)
    loads = [i for i, line in enumerate(lines) if line.startswith("[cache] ")]  # or compiled
    assert loads and max(loads) < ready, controller.output
