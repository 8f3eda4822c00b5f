"""Node parameters: invalid values are refused with a reason, live or at start-up."""

from __future__ import annotations

import math
import sys

import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from tests.harness import answered

pytestmark = pytest.mark.ros


@pytest.mark.parametrize(("node", "module", "name", "value", "reason"), [
    ("pronk_controller", "pronk_ros.ros.controller_node", "target_height", -0.1, "out of range"),
    ("pronk_controller", "pronk_ros.ros.controller_node", "map_stiffness_error", math.nan,
     "value: nan"),
    ("pronk_controller", "pronk_ros.ros.controller_node", "map_stiffness_error", -5.0,
     "out of range"),
    ("pronk_adapter", "pronk_ros.ros.adapter_node", "gain", 5.0, "out of range"),
    ("pronk_adapter", "pronk_ros.ros.adapter_node", "law", "kalman", "one of"),
])
def test_out_of_range_values_are_refused_with_a_reason(node, module, name, value, reason,
                                                       ros_processes, collector_factory):
    ros_processes.start_module(node, module)
    collector = collector_factory({})
    client = AsyncParameterClient(collector.node, node)
    assert client.wait_for_services(timeout_sec=60)
    result = answered(lambda: client.set_parameters([Parameter(name, value=value)]))
    assert not result.results[0].successful
    assert reason in result.results[0].reason and name in result.results[0].reason
    good = 0.2 if name == "target_height" else (0.9 if name == "gain" else None)
    if good is not None:
        ok = answered(lambda: client.set_parameters([Parameter(name, value=good)]))
        assert ok.results[0].successful
        got = answered(lambda: client.get_parameters([name]))
        assert got.values[0].double_value == good


def test_params_file_and_bad_overrides_at_start_up(tmp_path, ros_processes,
                                                   collector_factory) -> None:
    params = tmp_path / "controller.yaml"
    params.write_text("pronk_controller:\n  ros__parameters:\n    target_speed: 1.4\n")
    ros_processes.start_module("pronk_controller", "pronk_ros.ros.controller_node",
                               "--ros-args", "--params-file", str(params))
    collector = collector_factory({})
    client = AsyncParameterClient(collector.node, "pronk_controller")
    assert client.wait_for_services(timeout_sec=60)
    got = answered(lambda: client.get_parameters(["target_speed"]))
    assert got.values[0].double_value == 1.4
    bad = ros_processes.start("bad", [sys.executable, "-m", "pronk_ros.ros.adapter_node",
                                      "--ros-args", "-p", "gain:=9.0"])
    ros_processes.allow_abnormal_exit("bad")
    assert bad.wait(60) == 1
    assert "gain" in bad.output and "Traceback" not in bad.output


def test_only_the_controller_declares_the_map(ros_processes, collector_factory) -> None:
    """The adapter takes the sensitivity with each command: no map parameters of its own."""
    ros_processes.start_module("pronk_controller", "pronk_ros.ros.controller_node")
    ros_processes.start_module("pronk_adapter", "pronk_ros.ros.adapter_node")
    collector = collector_factory({})
    declared = {}
    for node in ("pronk_controller", "pronk_adapter"):
        client = AsyncParameterClient(collector.node, node)
        assert client.wait_for_services(timeout_sec=60)
        declared[node] = set(answered(lambda c=client: c.list_parameters()).result.names)
    map_names = {"map_stiffness_error", "map_damping_error", "map_mass_error", "variant",
                 "map_output_bias", "target_height", "target_speed"}
    assert map_names <= declared["pronk_controller"]
    assert not map_names & declared["pronk_adapter"]
    assert {"gain", "law", "band_low", "band_high", "max_step", "bias_limit"} <= declared[
        "pronk_adapter"]
