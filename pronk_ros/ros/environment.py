"""The environment every ROS process of the project runs in: loopback-only DDS, own domain.

Variables that would point DDS elsewhere (static peers, a discovery server, another profile,
other built-in transports) are removed; a peer or discovery server that is not a loopback
address is refused rather than silently dropped.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import random
import socket
import sys
from collections.abc import Iterator, Mapping

from pronk_ros.core.errors import PronkError

#: DDS discovery never leaves loopback (ros2.md section 3: mandatory for every process we start).
DISCOVERY_RANGE = "LOCALHOST"
RMW = "rmw_fastrtps_cpp"
#: Variables that would add transports, peers, servers or another profile: never passed on.
SCRUBBED = ("ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER", "ROS_SUPER_CLIENT", "ROS_LOCALHOST_ONLY",
            "FASTDDS_ENVIRONMENT_FILE", "FASTDDS_BUILTIN_TRANSPORTS",
            "RMW_FASTRTPS_USE_QOS_FROM_XML", "FASTDDS_DEFAULT_PROFILES_FILE",
            "FASTRTPS_DEFAULT_PROFILES_FILE")
#: Variables that name peers: refused unless every entry is a loopback address.
PEER_VARIABLES = {"ROS_STATIC_PEERS": ";", "ROS_DISCOVERY_SERVER": ";"}


class LoopbackError(PronkError, ValueError):
    """The environment asks DDS to reach beyond this host."""


def is_loopback(address: str) -> bool:
    """True for ``localhost`` and for IP addresses in 127.0.0.0/8 or ::1 (a port may follow)."""
    host = address.strip()
    if host.startswith("["):  # [::1]:port
        host = host[1:].partition("]")[0]
    elif host.count(":") == 1:  # 127.0.0.1:11811
        host = host.partition(":")[0]
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_loopback(env: Mapping[str, str]) -> None:
    """Raise LoopbackError if a peer variable names anything but a loopback address."""
    for name, separator in PEER_VARIABLES.items():
        entries = [e for e in env.get(name, "").split(separator) if e.strip()]
        outside = [e.strip() for e in entries if not is_loopback(e)]
        if outside:
            raise LoopbackError(f"{name} names {', '.join(outside)}, not a loopback address "
                                f"(every pronk_ros process stays on this host): unset it")
    rmw = env.get("RMW_IMPLEMENTATION", RMW) or RMW
    if rmw != RMW:
        raise LoopbackError(f"RMW_IMPLEMENTATION={rmw}: the loopback profile is for {RMW}")


def ros_environment(base: Mapping[str, str] | None = None,
                    domain_id: int | None = None) -> dict[str, str]:
    """A child-process environment: loopback-only DDS, the given domain, unbuffered output.

    ``AMENT_PREFIX_PATH`` defaults to this interpreter's prefix (the venv) so share files such as
    ``.msg`` definitions resolve through the ament index.
    """
    env = dict(os.environ if base is None else base)
    check_loopback(env)
    for name in SCRUBBED:
        env.pop(name, None)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DISCOVERY_RANGE
    env["SKIP_DEFAULT_XML_FILE"] = "1"  # no DEFAULT_FASTRTPS_PROFILES.xml from the cwd
    env["RMW_IMPLEMENTATION"] = RMW
    if domain_id is not None:
        if not 0 <= domain_id <= 232:
            raise ValueError(f"ROS_DOMAIN_ID must lie in [0, 232], got {domain_id}")
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def enforce_localhost() -> None:
    """Make this process's DDS loopback-only; call before ``rclpy.init``."""
    env = ros_environment()
    for name in SCRUBBED:
        os.environ.pop(name, None)
    os.environ.update(env)


@contextlib.contextmanager
def domain_environment(domain_id: int) -> Iterator[dict[str, str]]:
    """This process's environment switched to ``domain_id`` (loopback only), then restored.

    In-process nodes created inside join that domain; the environment for child processes is
    yielded.
    """
    saved = dict(os.environ)
    env = ros_environment(domain_id=domain_id)
    os.environ.clear()
    os.environ.update(env)
    try:
        yield env
    finally:
        os.environ.clear()
        os.environ.update(saved)


#: RTPS port mapping (DDSI-RTPS 9.6.1.1, the defaults every DDS uses): domain d owns the UDP ports
#: [PORT_BASE + DOMAIN_GAIN * d, PORT_BASE + DOMAIN_GAIN * (d + 1)).
PORT_BASE = 7400
DOMAIN_GAIN = 250
#: A reserved domain d holds TCP 127.0.0.1:(LOCK_BASE + d) (domain_coordinator's lock ports, so
#: the two exclude each other; domain_coordinator itself binds them on 0.0.0.0).
LOCK_BASE = 32768
AUTOMATIC_DOMAINS = range(1, 101)


def bound_udp_ports() -> set[int]:
    """Local ports of every UDP socket in this network namespace (/proc/net/udp, udp6)."""
    ports: set[int] = set()
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        with contextlib.suppress(OSError), open(table, encoding="ascii") as rows:
            next(rows, None)
            for row in rows:
                local = row.split()[1]
                ports.add(int(local.rpartition(":")[2], 16))
    return ports


def domain_in_use(domain_id: int) -> bool:
    """True if any process on this host has a socket on one of the domain's RTPS ports."""
    low = PORT_BASE + DOMAIN_GAIN * domain_id
    return any(low <= port < low + DOMAIN_GAIN for port in bound_udp_ports())


@contextlib.contextmanager
def reserved_domain(domain_id: int | None = None) -> Iterator[int]:
    """``domain_id`` if given, else a free domain: locked for the block and seen unused.

    A domain counts as free when its lock port (shared with domain_coordinator) can be taken
    and no socket is bound on its RTPS ports (a ``ros2`` process started by hand, another
    launch with an explicit ``--domain-id``).
    """
    if domain_id is not None:
        yield domain_id
        return
    candidates = list(AUTOMATIC_DOMAINS)
    start = random.randrange(len(candidates))
    for candidate in candidates[start:] + candidates[:start]:
        lock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            lock.bind(("127.0.0.1", LOCK_BASE + candidate))
        except OSError:
            lock.close()
            continue
        try:
            if domain_in_use(candidate):
                continue
            yield candidate
            return
        finally:
            lock.close()
    raise PronkError(f"no free ROS domain in {AUTOMATIC_DOMAINS.start}.."
                     f"{AUTOMATIC_DOMAINS.stop - 1}: each is locked or has DDS traffic")
