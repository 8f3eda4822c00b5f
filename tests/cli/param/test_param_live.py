"""pronk param against real suite nodes over DDS: live changes, refusals, listings, YAML.

The verbs run in-process (the dispatcher's exit codes and one-line errors included); the nodes
are separate processes, which the harness checks end cleanly after the test.
"""

from __future__ import annotations

import time

import pytest
import yaml
from pronk_msgs.msg import StiffnessEstimate

from pronk_ros.cli import main
from pronk_ros.ros import topics

pytestmark = pytest.mark.ros

ADAPTER = "pronk_ros.ros.adapter_node"
DEADLINE = "30"  # s: generous discovery and answer deadline on a loaded 2-core machine
GRAPH_WATCH = "10"  # s: a fixed watch of the graph (why 10: tests/cli/node/test_node_live.py)


def run_cli(capfd, *argv: str) -> tuple[int, str, str]:
    """Exit code, stdout and stderr of `pronk param ARGV`."""
    code = main(["param", *argv])
    out, err = capfd.readouterr()
    return code, out, err


def wait_until(done, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not done() and time.monotonic() < deadline:
        time.sleep(0.05)
    return done()


def test_set_gain_reaches_the_next_estimates_and_bad_values_are_refused(
        ros_processes, collector_factory, capfd) -> None:
    adapter = ros_processes.start_module("adapter", ADAPTER)
    controller = ros_processes.start_module("controller", "pronk_ros.ros.controller_node")
    # Matched before the run starts: a transient-local reader that joins a full-speed run
    # late was seen to miss a few live estimates while the history was handed over.
    collector = collector_factory({topics.STIFFNESS: StiffnessEstimate})
    assert collector.wait_matched(topics.STIFFNESS, 1, timeout=60), adapter.output
    # Realtime at rate 1 (a few estimates a second): at full speed (lockstep) this process's
    # reader, busy with the verbs, fell over a thousand estimates behind under load and lost
    # 336 of them (2 of 4 runs at load 10-24). A missed deadline only plays the fallback.
    sim = ros_processes.start_module(
        "sim", "pronk_ros.ros.sim_node", "--ros-args", "-p", "plant:=slip", "-p",
        "strides:=100000", "-p", "subscribers:=2", "-p", "body_state_rate:=0.0", "-p",
        "robot_view:=false", "-p", "startup_timeout:=120.0", "-p", "mode:=realtime")
    estimates = collector.messages[topics.STIFFNESS]
    assert collector.wait_for(topics.STIFFNESS, 2, timeout=120), sim.output

    before = len(estimates)
    code, out, err = run_cli(capfd, "set", "/pronk_adapter", "gain", "0.9",
                             "--timeout", DEADLINE)
    assert (code, out, err) == (0, "Set parameter successful\n", "")
    # Estimates already on their way arrive first: wait for a new-gain one, then three more.
    assert wait_until(lambda: any(m.gain == 0.9 for m in estimates), 60), sim.output
    assert collector.wait_for(topics.STIFFNESS, len(estimates) + 3, timeout=60), sim.output
    gains = [m.gain for m in estimates]
    switch = gains.index(0.9)  # the first estimate after the change, and every later one
    assert switch >= before and set(gains[:switch]) == {0.5} and set(gains[switch:]) == {0.9}
    strides = [m.stride for m in estimates]
    assert strides == list(range(strides[0], strides[0] + len(strides)))  # none lost

    for value, reason in (("5.0", "Parameter gain out of range Min: 0.0, Max: 2.5, value: 5.0"),
                          ("7", "Wrong parameter type"),
                          ("fast", "Wrong parameter type")):
        code, out, err = run_cli(capfd, "set", "pronk_adapter", "gain", value,
                                 "--timeout", DEADLINE)
        assert code == 1 and out == "", err
        [line] = err.strip().splitlines()
        assert line.startswith("pronk param: error: Setting parameter failed: "), err
        assert reason in line and "Traceback" not in err
    count = len(estimates)
    assert collector.wait_for(topics.STIFFNESS, count + 2, timeout=60), sim.output
    assert {m.gain for m in estimates[count:]} == {0.9}
    assert all(p.running for p in (adapter, controller, sim))
    code, out, err = run_cli(capfd, "get", "/pronk_adapter", "gain", "--timeout", DEADLINE)
    assert (code, out) == (0, "Double value is: 0.9\n"), err
    code, out, err = run_cli(capfd, "get", "/pronk_adapter", "gain", "--hide-type")
    assert (code, out) == (0, "0.9\n"), err


def test_list_describe_dump_load_and_delete_on_a_live_adapter(ros_processes, capfd,
                                                              tmp_path) -> None:
    ros_processes.start_module("adapter", ADAPTER)
    ros_processes.start_module("controller", "pronk_ros.ros.controller_node")
    code, out, err = run_cli(capfd, "list", "/pronk_adapter", "--timeout", DEADLINE)
    assert code == 0, err
    names = [line.removeprefix("  ") for line in out.splitlines()]
    assert out.startswith("  ") and names == sorted(names)
    assert {"enabled", "gain", "law", "literal_gain", "band_low", "band_high", "scenario",
            "use_sim_time"} <= set(names)
    assert not any(name.startswith(("map_", "target_")) for name in names)  # the controller's

    code, out, err = run_cli(capfd, "list", "/pronk_adapter", "--param-type", "--filter",
                             "gain|law$")
    assert (code, out) == (0, "  gain (type: double)\n  law (type: string)\n"), err

    # Every node: a header per node, both suite nodes after discovery, each with its own set.
    code, out, err = run_cli(capfd, "list", "--spin-time", GRAPH_WATCH, "--param-prefixes",
                             "map_stiffness_error", "target_height", "use_sim_time")
    assert code == 0, err
    assert ("/pronk_adapter:\n  use_sim_time\n/pronk_controller:\n  map_stiffness_error\n"
            "  target_height\n  use_sim_time\n") in out

    code, out, err = run_cli(capfd, "describe", "/pronk_adapter", "gain", "law", "scenario")
    assert code == 0, err
    assert out.startswith("Parameter name: gain\n  Type: double\n  Description: MIT-rule gain "
                          "gamma [-]\n  Constraints:\n    Min value: 0.0\n"
                          "    Max value: 2.5\nParameter name: law\n  Type: string\n")
    assert out.endswith("  Constraints:\n    Read only: true\n")
    code, out, err = run_cli(capfd, "describe", "/pronk_adapter", "gain", "gian")
    assert (code, out) == (1, "")
    assert err == "pronk param: error: parameter(s) not declared on /pronk_adapter: gian\n"

    code, out, err = run_cli(capfd, "dump", "/pronk_adapter")
    assert code == 0, err
    dumped = yaml.safe_load(out)
    values = dumped["/pronk_adapter"]["ros__parameters"]
    assert values["gain"] == 0.5 and values["scenario"] == "stiffness_low_20"
    values.update(gain=1.25, band_low=0.2)
    for read_only in ("scenario", "start_type_description_service"):
        del values[read_only]  # a load would be refused
    path = tmp_path / "adapter.yaml"
    path.write_text(yaml.safe_dump(dumped))
    code, out, err = run_cli(capfd, "load", "pronk_adapter", str(path))
    assert code == 0, err
    assert "Set parameter gain successful\n" in out
    assert "Set parameter band_low successful\n" in out
    code, out, err = run_cli(capfd, "get", "/pronk_adapter", "band_low")
    assert (code, out) == (0, "Double value is: 0.2\n"), err

    path.write_text("pronk_adapter:\n  ros__parameters:\n    gain: 9.0\n    band_low: 0.3\n")
    code, out, err = run_cli(capfd, "load", "/pronk_adapter", str(path))
    assert code == 1
    assert ("Set parameter gain failed: Parameter gain out of range Min: 0.0, Max: 2.5, "
            "value: 9.0\n") in err
    assert "Set parameter band_low successful\n" in out  # each parameter on its own, as ros2

    code, out, err = run_cli(capfd, "delete", "/pronk_adapter", "gain")
    assert code == 1 and out == "", err
    assert err.startswith("pronk param: error: Deleting parameter failed")
    code, out, err = run_cli(capfd, "get", "/pronk_adapter", "gain", "--hide-type")
    assert (code, out) == (0, "1.25\n"), err


def test_a_missing_node_is_one_line_after_the_timeout(capfd) -> None:
    code, out, err = run_cli(capfd, "get", "/pronk_nobody", "gain", "--timeout", "0.5")
    assert code == 1 and out == ""
    assert err == ("pronk param: error: node '/pronk_nobody' not found (not in the graph "
                   "after 0.5 s)\n")
    code, out, err = run_cli(capfd, "set", "/pronk_nobody", "gain")
    assert code == 2 and err.startswith("pronk param: error: parameters must be name/value")
