"""Network hygiene: every process is loopback-only in its own domain and no socket of the suite
binds anything but loopback (the generated Fast DDS profile), whatever the caller's environment
says; an automatic domain is one nobody uses."""

from __future__ import annotations

import contextlib
import ipaddress
import os
import re
import socket
import subprocess
import sys
import time
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest

from pronk_ros.core.errors import PronkError
from pronk_ros.ros.environment import (
    AUTOMATIC_DOMAINS,
    DOMAIN_GAIN,
    HEARTBEAT_PERIOD_NS,
    LOCK_BASE,
    PARTITION_VARIABLE,
    PORT_BASE,
    PROFILE_VARIABLE,
    LoopbackError,
    domain_in_use,
    loopback_profile_file,
    remove_stale_profiles,
    reserved_domain,
    ros_environment,
    run_partition,
    run_profile_file,
)


def test_session_environment_is_loopback_only(ros_domain: int) -> None:
    assert os.environ[PROFILE_VARIABLE] == str(loopback_profile_file())
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert os.environ["SKIP_DEFAULT_XML_FILE"] == "1"
    assert os.environ["ROS_DOMAIN_ID"] == str(ros_domain)
    assert 1 <= ros_domain <= 101


def test_child_processes_receive_the_profile_and_the_domain(ros_processes, ros_domain) -> None:
    code = (f"import os; print('profile=' + os.environ['{PROFILE_VARIABLE}']); "
            "print('domain=' + os.environ['ROS_DOMAIN_ID'])")
    child = ros_processes.start("env-probe", [sys.executable, "-c", code])
    assert child.wait(30) == 0
    assert child.wait_for_output(f"domain={ros_domain}", timeout=5)
    assert f"profile={loopback_profile_file()}" in child.output


def test_the_profile_is_well_formed_and_names_only_loopback() -> None:
    root = ElementTree.parse(loopback_profile_file()).getroot()
    text = {e.tag.rpartition("}")[2]: (e.text or "").strip() for e in root.iter()}
    assert text["useBuiltinTransports"] == "false"
    addresses = [(e.text or "").strip() for e in root.iter() if e.tag.endswith("address")]
    assert addresses and all(ipaddress.ip_address(a).is_loopback for a in addresses)
    assert loopback_profile_file() == loopback_profile_file()  # written once, by content


def test_a_run_partition_profile_puts_writers_in_both_and_readers_in_the_run_only() -> None:
    with run_partition(["/pronk/apex", "/pronk/leg_command"]) as partition:
        profile = run_profile_file(partition)
        root = ElementTree.parse(profile).getroot()
        env = ros_environment({PARTITION_VARIABLE: partition, PROFILE_VARIABLE: "/tmp/x.xml"})
    assert not profile.exists()  # removed with the run
    assert env[PROFILE_VARIABLE] == str(profile) and env[PARTITION_VARIABLE] == partition
    endpoints = {}
    for element in root.iter():
        kind = element.tag.rpartition("}")[2]
        if kind in ("data_writer", "data_reader"):
            values = {e.tag.rpartition("}")[2]: (e.text or "") for e in element.iter()}
            endpoints[kind, element.get("profile_name")] = values
    for topic in ("/pronk/apex", "/pronk/leg_command"):
        writer, reader = endpoints["data_writer", topic], endpoints["data_reader", topic]
        assert writer["value"] == f";{partition}"  # "" is the default partition
        assert writer["nanosec"] == str(HEARTBEAT_PERIOD_NS)  # the default profile's, repeated
        assert reader["value"] == partition
    assert ("data_writer", "pronk_ros_writer") in endpoints  # every other topic: the default


def test_a_stale_or_malformed_run_partition_is_refused() -> None:
    with run_partition(["/pronk/apex"]) as partition:
        pass
    with pytest.raises(LoopbackError, match="is gone"):
        ros_environment({PARTITION_VARIABLE: partition})
    with pytest.raises(LoopbackError, match="not a run partition"):
        ros_environment({PARTITION_VARIABLE: "../../etc/profile"})
    assert PARTITION_VARIABLE not in ros_environment({PARTITION_VARIABLE: ""})


#: A launcher's run partition, held until the process is killed.
HOLD_PARTITION = """
import sys, time
from pronk_ros.ros.environment import run_partition, run_profile_file
with run_partition(["/pronk/apex"]) as partition:
    print(run_profile_file(partition), flush=True)
    time.sleep(60)
"""


def test_the_profiles_of_sigkilled_launchers_are_removed_by_the_next_launch() -> None:
    holders = [subprocess.Popen([sys.executable, "-c", HOLD_PARTITION], stdout=subprocess.PIPE,
                                text=True) for _ in range(2)]
    try:
        dead, alive = (Path(h.stdout.readline().strip()) for h in holders)  # type: ignore[union-attr]
        assert dead.is_file() and alive.is_file()
        holders[0].kill()  # SIGKILL: its run_partition never removes its file
        holders[0].wait(10)
        partial = dead.with_name(f".{dead.name}.{holders[0].pid}")  # a dead writer's half file
        partial.write_text("<?xml", encoding="utf-8")
        assert dead.is_file()
        with run_partition(["/pronk/apex"]) as partition:  # the next launch
            mine = run_profile_file(partition)
            assert not dead.exists() and not partial.exists()
            assert alive.is_file() and mine.is_file()  # a live launcher's file stays
            assert mine not in remove_stale_profiles()
    finally:
        for holder in holders:
            holder.kill()
            holder.wait(10)
            holder.stdout.close()  # type: ignore[union-attr]


#: In the run partition: a writer and a reader of /pronk/apex; prints how many writers the
#: reader is matched with once its writer reached the test's reader (discovery went both ways).
RUN_ENDPOINTS = """
import time
import rclpy
from pronk_msgs.msg import ApexState
from pronk_ros.ros import topics
from pronk_ros.ros.environment import enforce_localhost
from pronk_ros.ros.graph import wait_for_matched
enforce_localhost()
rclpy.init()
node = rclpy.create_node("run_endpoints")
writer = node.create_publisher(ApexState, topics.APEX, topics.GAIT_QOS)
reader = node.create_subscription(ApexState, topics.APEX, lambda _: None, topics.GAIT_QOS)
assert wait_for_matched(writer, 2, timeout=60)  # its own reader and the test's
print("reader matched", reader.get_publisher_count(), flush=True)
try:
    time.sleep(60)
except KeyboardInterrupt:  # the test's stop
    pass
"""


@pytest.mark.ros
def test_a_writer_outside_the_run_partition_is_never_matched_with_its_readers(
        ros_processes) -> None:
    """The test's process is in the default partition, like any process a launch did not
    start: its reader sees the run's writer, its writer never reaches the run's reader."""
    from pronk_msgs.msg import ApexState

    from pronk_ros.ros import topics
    from pronk_ros.ros.spin import OwnNode

    with run_partition([topics.APEX]) as partition, OwnNode("outsider", hidden=True) as own:
        writer = own.node.create_publisher(ApexState, topics.APEX, topics.GAIT_QOS)
        reader = own.node.create_subscription(ApexState, topics.APEX, lambda _: None,
                                              topics.GAIT_QOS)
        child = ros_processes.start("run endpoints", [sys.executable, "-c", RUN_ENDPOINTS],
                                    env={PARTITION_VARIABLE: partition})
        assert child.wait_for_output("reader matched", timeout=60), child.output
        time.sleep(1.0)  # a later match of the outsider's writer would show below
        in_run = int(re.search(r"reader matched (\d+)", child.output)[1])
        assert (in_run, reader.get_publisher_count(), writer.get_subscription_count()) == (
            1, 2, 1), child.output  # run: its own writer; outsider: both writers, own reader
        child.stop()


def test_wider_discovery_and_foreign_profiles_are_overridden() -> None:
    env = ros_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
                           "FASTRTPS_DEFAULT_PROFILES_FILE": "/tmp/anything.xml",
                           "FASTDDS_DEFAULT_PROFILES_FILE": "/tmp/anything.xml",
                           "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4", "ROS_LOCALHOST_ONLY": "0",
                           "ROS_STATIC_PEERS": "127.0.0.1;localhost"}, domain_id=42)
    assert env[PROFILE_VARIABLE] == str(loopback_profile_file())
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert env["ROS_DOMAIN_ID"] == "42"
    for gone in ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTDDS_BUILTIN_TRANSPORTS",
                 "ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS"):
        assert gone not in env


@pytest.mark.parametrize(("name", "value"), [
    ("ROS_STATIC_PEERS", "127.0.0.2;192.0.2.7"), ("ROS_STATIC_PEERS", "robot.example.org"),
    ("ROS_DISCOVERY_SERVER", "192.0.2.7:11811"), ("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp")])
def test_peers_beyond_loopback_are_refused(name: str, value: str) -> None:
    with pytest.raises(LoopbackError, match=name):
        ros_environment({name: value})


def test_the_launcher_refuses_a_static_peer_off_the_host(ros_domain: int) -> None:
    env = ros_environment(domain_id=ros_domain)
    env["ROS_STATIC_PEERS"] = "192.0.2.7"
    result = subprocess.run([sys.executable, "-m", "pronk_ros.cli", "launch", "--no-record",
                             "--strides", "2", "--domain-id", str(ros_domain)],
                            env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [
        "pronk launch: error: ROS_STATIC_PEERS names 192.0.2.7, not a loopback address "
        "(every pronk_ros process stays on this host): unset it"]
    assert "started" not in result.stdout


def test_an_automatic_domain_is_never_one_with_dds_traffic() -> None:
    """Before: domain_coordinator handed out domains that a process outside it was using, and
    an explicit domain was not locked."""
    held: list[socket.socket] = []
    try:
        for domain in AUTOMATIC_DOMAINS:
            if domain_in_use(domain):
                continue
            probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            with contextlib.suppress(OSError):
                probe.bind(("127.0.0.1", PORT_BASE + DOMAIN_GAIN * domain + DOMAIN_GAIN - 1))
            held.append(probe)
            assert domain_in_use(domain)
        with pytest.raises(PronkError, match="no free ROS domain"), reserved_domain():
            pass
        freed = held.pop()
        domain = (freed.getsockname()[1] - PORT_BASE) // DOMAIN_GAIN
        freed.close()
        # An explicit domain (`--domain-id`) is locked too (before: not, so an automatic pick
        # could take it until the run bound its first socket); a locked one is still joined.
        with reserved_domain(domain) as explicit, reserved_domain(domain) as joined:
            assert explicit == joined == domain
            with pytest.raises(PronkError, match="no free ROS domain"), reserved_domain():
                pass
        with reserved_domain() as picked:
            assert picked == domain
            lock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            with pytest.raises(OSError):  # locked against domain_coordinator's users too
                lock.bind(("", LOCK_BASE + picked))
            lock.close()
    finally:
        for probe in held:
            probe.close()


def socket_addresses(pid: int) -> list[tuple[str, str, int]]:
    """(protocol, local address, port) of every IP socket process ``pid`` holds
    (/proc/<pid>/fd for its socket inodes, /proc/<pid>/net/{udp,tcp}{,6} for their addresses)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        with contextlib.suppress(OSError):
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
            if link.startswith("socket:["):
                inodes.add(link[8:-1])
    found = []
    for protocol in ("udp", "tcp", "udp6", "tcp6"):
        for row in Path(f"/proc/{pid}/net/{protocol}").read_text().splitlines()[1:]:
            fields = row.split()
            if fields[9] not in inodes:
                continue
            address, port = fields[1].rsplit(":", 1)
            raw = bytes.fromhex(address)
            # /proc prints each 32-bit word in host (little-endian) order
            packed = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
            found.append((protocol, str(ipaddress.ip_address(packed)), int(port, 16)))
    return found


def descendants(pid: int) -> list[int]:
    children = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        with contextlib.suppress(OSError):
            children += [int(c) for c in (task / "children").read_text().split()]
    return children + [d for c in children for d in descendants(c)]


@pytest.mark.ros
def test_no_socket_of_a_launch_binds_beyond_loopback(ros_domain: int, tmp_path) -> None:
    """Before the profile: every node bound UDP on 0.0.0.0 and on the host's own address."""
    launcher = subprocess.Popen(
        [sys.executable, "-m", "pronk_ros.cli", "launch", "--param", "pronk_sim:plant:=slip",
         "--mode", "realtime", "--strides", "5000", "--no-colour", "--bag",
         str(tmp_path / "bag"), "--domain-id", str(ros_domain)],
        env=ros_environment(domain_id=ros_domain), stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    lines = []
    try:
        assert launcher.stdout is not None
        for line in launcher.stdout:
            lines.append(line)
            if "plant, scenario" in line:
                break
        time.sleep(3.0)  # the recorder and the monitor have joined and matched every topic
        pids = [launcher.pid, *descendants(launcher.pid)]
        sockets = {pid: socket_addresses(pid) for pid in pids}
    finally:
        launcher.send_signal(2)
        rest, _ = launcher.communicate(timeout=60)
    output = "".join(lines) + rest
    assert len(pids) >= 5, output  # launcher, simulator, controller, adapter, recorder
    assert all(sockets[pid] for pid in pids), sockets  # every process talks DDS over UDP
    outside = {pid: [s for s in found if not ipaddress.ip_address(s[1]).is_loopback]
               for pid, found in sockets.items()}
    assert not any(outside.values()), (outside, output)
    assert re.search(r"strides: +\d+", output), output
