"""Network hygiene: every process is loopback-only in its own domain, whatever the caller's
environment says, and an automatic domain is one nobody uses."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys

import pytest

from pronk_ros.core.errors import PronkError
from pronk_ros.ros.environment import (
    AUTOMATIC_DOMAINS,
    DOMAIN_GAIN,
    LOCK_BASE,
    PORT_BASE,
    LoopbackError,
    domain_in_use,
    reserved_domain,
    ros_environment,
)


def test_session_environment_is_loopback_only(ros_domain: int) -> None:
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert os.environ["SKIP_DEFAULT_XML_FILE"] == "1"
    assert os.environ["ROS_DOMAIN_ID"] == str(ros_domain)
    assert 1 <= ros_domain <= 101


def test_child_processes_receive_the_range_and_the_domain(ros_processes, ros_domain) -> None:
    code = ("import os; print('range=' + os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']); "
            "print('domain=' + os.environ['ROS_DOMAIN_ID'])")
    child = ros_processes.start("env-probe", [sys.executable, "-c", code])
    assert child.wait(30) == 0
    assert child.wait_for_output(f"domain={ros_domain}", timeout=5)
    assert "range=LOCALHOST" in child.output


def test_wider_discovery_and_foreign_profiles_are_overridden() -> None:
    env = ros_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
                           "FASTRTPS_DEFAULT_PROFILES_FILE": "/tmp/anything.xml",
                           "FASTDDS_DEFAULT_PROFILES_FILE": "/tmp/anything.xml",
                           "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4", "ROS_LOCALHOST_ONLY": "0",
                           "ROS_STATIC_PEERS": "127.0.0.1;localhost"}, domain_id=42)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["ROS_DOMAIN_ID"] == "42"
    for gone in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE",
                 "FASTDDS_BUILTIN_TRANSPORTS", "ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS"):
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
    """Before: domain_coordinator handed out domains that a process outside it was using."""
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
        with reserved_domain() as picked:
            assert picked == domain
            lock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            with pytest.raises(OSError):  # locked against domain_coordinator's users too
                lock.bind(("", LOCK_BASE + picked))
            lock.close()
    finally:
        for probe in held:
            probe.close()
