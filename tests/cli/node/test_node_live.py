"""pronk node list|info against real suite nodes over DDS."""

from __future__ import annotations

import pytest
from rclpy.node import NodeNameNonExistentError

from pronk_ros.cli import main
from pronk_ros.ros.spin import OwnNode

pytestmark = pytest.mark.ros

DEADLINE = "30"  # s: generous discovery deadline on a loaded 2-core machine
# s: a fixed watch of a fresh participant must outlast a missed first discovery exchange (Fast DDS
# then waits for the next periodic participant announcement, 3 s apart): at load 3, a listing
# after 1 s missed a running node in 7 of 12 tries, and one watcher saw both only after 2.3 s.
GRAPH_WATCH = "10"


def run_cli(capfd, *argv: str) -> tuple[int, str, str]:
    code = main(["node", *argv])
    out, err = capfd.readouterr()
    return code, out, err


def subscribed(watch: OwnNode, node: str) -> set[str]:
    """The topics ``node`` (in /) subscribes to, as ``watch`` sees them (none if unknown)."""
    try:
        return {topic for topic, _ in watch.node.get_subscriber_names_and_types_by_node(node, "/")}
    except NodeNameNonExistentError:
        return set()


def test_list_and_info_show_the_suite_nodes_and_their_endpoints(ros_processes, capfd) -> None:
    ros_processes.start_module("controller", "pronk_ros.ros.controller_node")
    ros_processes.start_module("adapter", "pronk_ros.ros.adapter_node")
    # The controller is in the graph, with its services, seconds before its subscriptions (it
    # solves once first: its kernels load): info shows what is there, so wait for them. Under
    # two yes hogs info listed none in 4 of 5 runs without this wait.
    with OwnNode("node_live_watch") as watch:
        assert watch.spin_until(lambda: {"/pronk/apex", "/pronk/stiffness"} <= subscribed(
            watch, "pronk_controller"), float(DEADLINE) * 4)
    # info waits for the node, then for its endpoints to settle.
    code, out, err = run_cli(capfd, "info", "/pronk_controller", "--spin-time", DEADLINE)
    assert code == 0, err
    lines = out.splitlines()
    sections = ["  Subscribers:", "  Publishers:", "  Service Servers:", "  Service Clients:",
                "  Action Servers:", "  Action Clients:"]
    assert lines[0] == "/pronk_controller"
    assert [line for line in lines if not line.startswith("    ")][1:] == sections
    below = {title: lines[lines.index(title) + 1:] for title in sections}
    subscribers = below["  Subscribers:"][:below["  Subscribers:"].index("  Publishers:")]
    assert subscribers == ["    /pronk/apex: pronk_msgs/msg/ApexState",
                           "    /pronk/stiffness: pronk_msgs/msg/StiffnessEstimate"]
    publishers = below["  Publishers:"][:below["  Publishers:"].index("  Service Servers:")]
    assert {"    /pronk/leg_command: pronk_msgs/msg/LegCommand",
            "    /diagnostics: diagnostic_msgs/msg/DiagnosticArray",
            "    /parameter_events: rcl_interfaces/msg/ParameterEvent"} <= set(publishers)
    assert "    /pronk_controller/set_parameters: rcl_interfaces/srv/SetParameters" in lines
    assert "    /pronk_controller/get_parameters: rcl_interfaces/srv/GetParameters" in lines

    code, out, err = run_cli(capfd, "list", "--spin-time", GRAPH_WATCH)
    assert code == 0, err
    names = out.splitlines()
    assert {"/pronk_adapter", "/pronk_controller"} <= set(names) and names == sorted(names)
    assert not any(name.rsplit("/", 1)[-1].startswith("_") for name in names)
    code, out, err = run_cli(capfd, "list", "-a", "-c", "--spin-time", GRAPH_WATCH)
    assert code == 0 and int(out) >= 3, (out, err)  # the tool's own hidden node counts too


def test_info_on_a_missing_node_is_one_line(capfd) -> None:
    code, out, err = run_cli(capfd, "info", "/pronk_nobody", "--spin-time", "0.5")
    assert (code, out) == (1, "")
    assert err == ("pronk node: error: node '/pronk_nobody' not found (not in the graph after "
                   "0.5 s)\n")
