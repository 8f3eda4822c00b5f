"""The environment every ROS process of the project runs in: loopback-only DDS, own domain.

The discovery range alone does not keep DDS on loopback: with ``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST`` rmw_fastrtps adds an any-address unicast locator and a UDP transport on every
interface, so each node binds UDP sockets on 0.0.0.0 and on the host's external address. Every
process therefore loads the Fast DDS profile generated here (`loopback_profile`: UDPv4 on
127.0.0.1 only, no built-in transports, discovery by unicast to 127.0.0.1) and
leaves the range to it (``SYSTEM_DEFAULT``: rmw then changes nothing of the profile). Variables
that would point DDS elsewhere (static peers, a discovery server, another profile, other
built-in transports) are removed; a peer or discovery server that is not a loopback address is
refused rather than silently dropped.

A launch also puts its processes in a run partition (`run_partition`): on the suite's own topics
every writer publishes in the default partition and in the run's, every reader takes only the
run's, so a publisher that is not in the run (a flood of hostile messages) is never matched with
the run's readers and its messages are never sent to them. A process started on its own (no
`PARTITION_VARIABLE`) stays in the default partition.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import re
import sys
import tempfile
import zlib
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

from pronk_ros.core.errors import PronkError

#: Discovery as the loopback profile sets it (unicast to 127.0.0.1); see the module docstring.
DISCOVERY_RANGE = "SYSTEM_DEFAULT"
RMW = "rmw_fastrtps_cpp"
#: The profile variable of rmw_fastrtps in Jazzy (Fast DDS 2.14; Fast DDS 3 reads FASTDDS_...).
PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
#: Variables that would add transports, peers, servers or another profile: never passed on.
SCRUBBED = ("ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER", "ROS_SUPER_CLIENT", "ROS_LOCALHOST_ONLY",
            "FASTDDS_ENVIRONMENT_FILE", "FASTDDS_BUILTIN_TRANSPORTS",
            "RMW_FASTRTPS_USE_QOS_FROM_XML", "FASTDDS_DEFAULT_PROFILES_FILE", PROFILE_VARIABLE)
#: The run partition a launch hands to its processes (`run_partition`); unset: none.
PARTITION_VARIABLE = "PRONK_RUN_PARTITION"
PARTITION_PATTERN = re.compile(r"pronk_run_[0-9a-f]{16}")
#: The line of a run's profile that names the launcher that wrote it (`remove_stale_profiles`).
OWNER_PATTERN = re.compile(r"<!-- launcher pid (\d+) -->")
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


#: Participants of one domain that unicast discovery reaches on this host (rmw's LOCALHOST value;
#: Fast DDS's default, 4, is fewer than one launch has).
INITIAL_PEERS_RANGE = 32
#: How often a reliable writer with unacknowledged samples sends a heartbeat [ns]. Readers
#: acknowledge, and ask again for what they lost, only in answer to one; a low-rate writer gets
#: no heartbeat piggybacked on its data, so Fast DDS's default, 3 s, made every acknowledgement
#: wait up to 3 s and left a datagram dropped at a full socket buffer (a loaded machine drops
#: them by the million) missing that long: a node that stopped meanwhile lost it for good.
HEARTBEAT_PERIOD_NS = 100_000_000
#: Period of each participant's announcement [s] (Fast DDS: 3). A new participant often learns
#: of the others only from their next one: with 3 s, a 1 s watch of the graph missed some or all
#: of 3 live publishers in 2 of 10 runs; with 1 s, a 1.2 s watch found all in 10 of 10.
ANNOUNCEMENT_PERIOD_S = 1


#: Every writer's timing: a topic's own profile (`run_profile`) replaces the default one whole.
WRITER_TIMES = (f"<times><heartbeatPeriod><sec>0</sec><nanosec>{HEARTBEAT_PERIOD_NS}</nanosec>"
                f"</heartbeatPeriod></times>")


def loopback_profile(partitioned: str = "", owner: str = "") -> str:
    """The Fast DDS XML profile of every pronk_ros process: no socket beyond 127.0.0.1.

    No shared-memory transport: a peer SIGKILLed while it held its port's interprocess mutex
    leaves it locked, and every later publish to that port blocks in Fast DDS for good (seen:
    a simulator hung 50 min in ``SharedMemManager::Port::regenerate_port`` under ``publish``,
    with the GIL held, so no SIGINT or SIGTERM handler ran; only SIGKILL ended it). Every
    writer heartbeats every `HEARTBEAT_PERIOD_NS`; every participant announces itself every
    `ANNOUNCEMENT_PERIOD_S`. ``partitioned``: the topics' own profiles (`run_profile`);
    ``owner``: a comment line naming the process the file belongs to (`OWNER_PATTERN`).
    """
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- Generated by pronk_ros/ros/environment.py: loopback-only DDS. -->
{owner}<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>pronk_udp</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>{INITIAL_PEERS_RANGE}</maxInitialPeersRange>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="pronk_ros_loopback" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement><sec>{ANNOUNCEMENT_PERIOD_S}</sec></leaseAnnouncement>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>pronk_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <data_writer profile_name="pronk_ros_writer" is_default_profile="true">
      {WRITER_TIMES}
    </data_writer>
{partitioned}  </profiles>
</dds>
"""


def partitions_property(partitions: str) -> str:
    """Fast DDS's per-endpoint partitions (a ';'-separated list; an empty entry is the default
    partition). The publisher and subscriber that rmw_fastrtps shares among a process's
    endpoints carry none; the XML ``<partition>`` element refuses the empty name."""
    return (f"<propertiesPolicy><properties><property><name>partitions</name>"
            f"<value>{partitions}</value></property></properties></propertiesPolicy>")


def run_profile(partition: str, topics: Iterable[str], owner: int | None = None) -> str:
    """`loopback_profile` with ``partition`` on ``topics``: rmw_fastrtps gives a writer or reader
    the profile named like its topic (the ROS name, before mangling to rt/...), if there is
    one, in place of the default one. Writers: the default partition and ``partition``;
    readers: ``partition`` only."""
    check_partition(partition)
    entries = []
    for topic in sorted(topics):
        entries.append(f"""    <data_writer profile_name="{topic}">
      {WRITER_TIMES}
      {partitions_property(";" + partition)}
    </data_writer>
    <data_reader profile_name="{topic}">
      {partitions_property(partition)}
    </data_reader>
""")
    return loopback_profile("".join(entries),
                            "" if owner is None else f"<!-- launcher pid {owner} -->\n")


def profile_folder() -> Path:
    """This user's folder of generated profiles (mode 0700, refused if anyone else owns it)."""
    folder = Path(tempfile.gettempdir()) / f"pronk_ros-{os.getuid()}"
    folder.mkdir(mode=0o700, exist_ok=True)
    if folder.is_symlink() or folder.lstat().st_uid != os.getuid():
        raise LoopbackError(f"{folder} is not this user's own directory: remove it")
    return folder


def write_profile(path: Path, text: str) -> Path:
    """``text`` at ``path`` unless it is there already; atomic: concurrent processes never read
    half a profile."""
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        partial = path.with_name(f".{path.name}.{os.getpid()}")
        partial.write_text(text, encoding="utf-8")
        partial.replace(path)
    return path


def loopback_profile_file() -> Path:
    """`loopback_profile` in a file of this user's (named by its content's CRC-32, written once;
    zlib, not hashlib, which would add 4 ms to every tool's start)."""
    text = loopback_profile()
    name = f"fastdds_loopback_{zlib.crc32(text.encode()):08x}.xml"
    return write_profile(profile_folder() / name, text)


def check_partition(partition: str) -> None:
    """LoopbackError unless ``partition`` is a run partition's name (`run_partition`)."""
    if not PARTITION_PATTERN.fullmatch(partition):
        raise LoopbackError(f"{PARTITION_VARIABLE}={partition!r} is not a run partition "
                            f"(pronk_run_ and 16 hex digits, made by a launch): unset it")


def run_profile_file(partition: str) -> Path:
    """Where `run_partition` keeps the profile of ``partition``."""
    check_partition(partition)
    return profile_folder() / f"fastdds_{partition}.xml"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_profiles() -> list[Path]:
    """Remove the run profiles of launchers that are gone (SIGKILLed: no ``finally`` ran) and the
    half-written files of dead writers (`write_profile`); return what was removed. A file whose
    owner is unknown (written before owners were recorded) stays."""
    removed = []
    for path in profile_folder().glob("*fastdds_*"):
        if path.name.startswith("."):  # .NAME.PID, a writer's partial file
            pid = path.suffix[1:]
        else:
            if not PARTITION_PATTERN.fullmatch(path.stem.removeprefix("fastdds_")):
                continue  # the loopback profiles are shared and live on
            try:
                owner = OWNER_PATTERN.search(path.read_text(encoding="utf-8", errors="replace"))
            except OSError:
                continue
            pid = owner.group(1) if owner else ""
        if pid.isdigit() and not _alive(int(pid)):
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


@contextlib.contextmanager
def run_partition(topics: Iterable[str]) -> Iterator[str]:
    """A new run partition on ``topics`` for the block: its random name, its profile written
    (`run_profile`) for every process that gets the name in `PARTITION_VARIABLE`, removed after.

    A random name keeps two launches on one domain apart; it is no secret: every participant
    announces its endpoints' partitions in discovery, so a process that reads them can join.
    The profile names this process; the profiles of dead launchers are removed first.
    """
    import secrets  # here: only a launch makes a partition

    remove_stale_profiles()
    partition = f"pronk_run_{secrets.token_hex(8)}"
    path = write_profile(run_profile_file(partition),
                         run_profile(partition, topics, owner=os.getpid()))
    try:
        yield partition
    finally:
        path.unlink(missing_ok=True)


def ros_environment(base: Mapping[str, str] | None = None, domain_id: int | None = None,
                    partition: str | None = None) -> dict[str, str]:
    """A child-process environment: loopback-only DDS, the given domain, unbuffered output.

    ``partition`` (else the base's `PARTITION_VARIABLE`, if set) puts the process in that run
    partition: its profile is the run's (`run_partition`), which must still exist.
    ``AMENT_PREFIX_PATH`` defaults to this interpreter's prefix (the venv) so share files such as
    ``.msg`` definitions resolve through the ament index.
    """
    env = dict(os.environ if base is None else base)
    check_loopback(env)
    partition = partition or env.pop(PARTITION_VARIABLE, None) or None
    for name in SCRUBBED:
        env.pop(name, None)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DISCOVERY_RANGE
    if partition is None:
        env[PROFILE_VARIABLE] = str(loopback_profile_file())
    else:
        profile = run_profile_file(partition)
        if not profile.is_file():
            raise LoopbackError(f"{PARTITION_VARIABLE}={partition}: its profile {profile} is "
                                f"gone (the launch that made it has ended): unset it")
        env[PROFILE_VARIABLE] = str(profile)
        env[PARTITION_VARIABLE] = partition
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
    for name in (*SCRUBBED, PARTITION_VARIABLE):
        os.environ.pop(name, None)
    os.environ.update(env)


def partition_note() -> str:
    """What this process's run partition is, for its log (after `enforce_localhost`)."""
    if partition := os.environ.get(PARTITION_VARIABLE):
        return (f"in run partition {partition}: its readers of the suite's topics take only "
                f"the run's writers")
    return ("in the default partition (started on its own, not by a launch): every publisher "
            "on the domain reaches its readers")


def dds_running() -> bool:
    """True while this process has a Fast DDS participant (its threads are named ``dds.*``).

    Fast DDS reads the profile file once, for a process's first participant: a process that
    has had one keeps that profile, and with it its partitions, whatever the variable says
    later.
    """
    tasks = Path("/proc/self/task")
    with contextlib.suppress(OSError):
        return any((task / "comm").read_text(errors="replace").startswith("dds.")
                   for task in tasks.iterdir())
    return False


@contextlib.contextmanager
def domain_environment(domain_id: int, partition: str | None = None) -> Iterator[dict[str, str]]:
    """This process's environment switched to ``domain_id`` (loopback only; in ``partition``
    if given), then restored.

    In-process nodes created inside join that domain; the environment for child processes is
    yielded.
    """
    saved = dict(os.environ)
    env = ros_environment(domain_id=domain_id, partition=partition)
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
    launch with an explicit ``--domain-id``). A given domain is locked too when its lock is
    free, so that no automatic pick takes it before its first socket is bound; a held lock is
    another run of the same domain, which the caller chose to join.
    """
    import socket  # here: every tool imports this module, only a launch reserves a domain

    if domain_id is not None:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as lock:
            with contextlib.suppress(OSError):
                lock.bind(("127.0.0.1", LOCK_BASE + domain_id))
            yield domain_id
        return
    import random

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
