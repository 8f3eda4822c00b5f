"""Foxglove live view: a real WebSocket client speaking the Foxglove protocol to a launch and
to a bag being played; the server listens on 127.0.0.1 only."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import websockets
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from pronk_ros.bag.reader import read_bag_summary, read_messages
from pronk_ros.ros import topics
from pronk_ros.ros.environment import ros_environment
from pronk_ros.ros.robot_markers import BODY, TOES
from tests.conftest import SLIMPOD_STRIDES
from tests.harness import start_launch

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01  # server binary opcode: subscription id (u32), log time (u64), payload
LEAD = 2.0  # s of bag time played before the first marker: 4 s of wall at 0.5x
CLOSE_TIMEOUT = 1.0  # s: the client's wait for the server's answer to its close frame


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


async def _receive(port: int, topic: str, count: int, timeout: float,
                   on_connect: Callable[[], None], on_received: Callable[[], None]):
    """Connect, call ``on_connect`` (the server is up then), wait for ``topic`` to be
    advertised, subscribe, take ``count`` messages, call ``on_received`` (the connection is
    still open then).

    A subscription the server answers with "Unknown channel ID" is sent again: foxglove-sdk
    (0.30.3, `ConnectedClient::advertise_channels`) queues a channel's advertisement to a
    client before it enters the channel in that client's table, and refuses a subscription
    that arrives in between (seen in 1 of 10 launches at load 9: the subscription sent on the
    advertisement was refused, the run went on, no marker ever came).
    """
    deadline = time.monotonic() + timeout
    while True:
        try:
            connection = await websockets.connect(f"ws://127.0.0.1:{port}",
                                                  subprotocols=[SUBPROTOCOL], max_size=None,
                                                  close_timeout=CLOSE_TIMEOUT)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.1)
    on_connect()
    async with connection:
        assert connection.subprotocol == SUBPROTOCOL
        channels: dict[str, dict] = {}
        payloads: list[tuple[int, bytes]] = []
        subscribed = False
        while len(payloads) < count:
            left = deadline - time.monotonic()
            frame = await asyncio.wait_for(connection.recv(), timeout=max(left, 0.01))
            if isinstance(frame, str):
                message = json.loads(frame)
                if message["op"] == "advertise":
                    channels.update({c["topic"]: c for c in message["channels"]})
                if (message["op"] == "status" and topic in channels and message["message"]
                        == f"Unknown channel ID: {channels[topic]['id']}"):
                    print(f"subscription to {topic} refused, sent again: {message}")
                    subscribed = False
                if topic in channels and not subscribed:
                    await connection.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": 7, "channelId": channels[topic]["id"]}]}))
                    subscribed = True
                continue
            opcode, subscription, log_time = struct.unpack_from("<BIQ", frame)
            assert (opcode, subscription) == (MESSAGE_DATA, 7)
            payloads.append((log_time, bytes(frame[13:])))
        on_received()
        return channels, payloads


def receive(port: int, topic: str, count: int, timeout: float = 60.0,
            on_connect: Callable[[], None] = lambda: None,
            on_received: Callable[[], None] = lambda: None):
    return asyncio.run(_receive(port, topic, count, timeout, on_connect, on_received))


def decoder(channel: dict):
    schema = Schema(id=1, name=channel["schemaName"], encoding=channel["schemaEncoding"],
                    data=channel["schema"].encode())
    return DecoderFactory().decoder_for(channel["encoding"], schema)


def listening_addresses(pid: int) -> set[tuple[str, int]]:
    """(address, port) of every listening TCP socket of process ``pid`` (/proc/net/tcp*)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        target = os.readlink(fd) if fd.is_symlink() else ""
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = set()
    for table in ("tcp", "tcp6"):
        for line in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state == "0A" and inode in inodes:  # LISTEN
                address, port = local.split(":")
                found.add((address, int(port, 16)))
    return found


def pid_of(*needles: str) -> int:
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                argv = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if all(any(n.encode() in a for a in argv) for n in needles):
                return int(entry.name)
    raise AssertionError(f"no process with {needles} in its command line")


def serve_markers(process: subprocess.Popen, port: int, count: int, server_pid: Callable[[], int],
                  *, interrupt: bool = False) -> tuple[dict[str, dict], list[tuple[int, bytes]]]:
    """``count`` robot-marker messages from the Foxglove server of ``process`` (its server in
    process ``server_pid()``), which must listen on 127.0.0.1 only, then wait for ``process``
    to exit with 0, or with ``interrupt`` stop it by SIGINT once they arrived and wait for its
    130 (killed if the test fails first).

    The listening sockets are read as soon as the server accepts the client: `receive` returns
    only after the close handshake, which the server leaves unanswered (CLOSE_TIMEOUT), and
    the process may have exited by then.
    """
    listening: set[tuple[str, int]] = set()
    try:
        channels, payloads = receive(
            port, topics.ROBOT_MARKERS, count,
            on_connect=lambda: listening.update(listening_addresses(server_pid())),
            on_received=lambda: process.send_signal(signal.SIGINT) if interrupt else None)
        assert ("0100007F", port) in listening, listening  # 127.0.0.1, little-endian hex
        assert all(address == "0100007F" for address, _ in listening), listening
        output, _ = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            print(f"the served process was killed; its output:\n{process.communicate()[0]}")
    assert process.returncode == (130 if interrupt else 0), output
    return channels, payloads


def bag_schemas(bag: Path) -> dict[str, tuple[str, str, str]]:
    return {t.metadata.name: (t.metadata.type, t.definition.encoding, t.definition.text)
            for t in read_bag_summary(bag).topics}


def check_markers(channel: dict, payloads: list[tuple[int, bytes]]) -> None:
    decode = decoder(channel)
    for _, data in payloads:
        array = decode(data)
        by_key = {(m.ns, m.id): m for m in array.markers}
        assert by_key[(BODY, 0)].header.frame_id == "world"
        assert 0.05 < by_key[(BODY, 0)].pose.position.z < 0.5
        assert {(TOES, i) for i in range(3)} <= set(by_key)


@pytest.mark.ros
def test_a_launch_serves_the_recorded_channels_live_on_loopback(tmp_path: Path,
                                                                ros_domain: int) -> None:
    """The run lasts until the client has its markers, then stops by Ctrl-C (the recorder last,
    so the bag holds what was served); a fall resets instead of ending it.

    Before: in about 1 of 3 runs among other ROS tests no marker reached the client while the
    run went on (the server had refused its subscription, `_receive`); a retry-once hid it.
    """
    port, bag = free_port(), tmp_path / "live"
    launch = start_launch(ros_domain, "--scenario", "stiffness_low_20", "--mode", "realtime",
                          "--strides", "100000", "--param", "pronk_sim:on_fall:=reset",
                          "--bag", str(bag), "--foxglove", str(port))
    channels, payloads = serve_markers(launch, port, 20, lambda: pid_of(
        "pronk_ros.ros.recorder_node", str(bag)), interrupt=True)
    check_markers(channels[topics.ROBOT_MARKERS], payloads)
    stamps = [t for t, _ in payloads]
    assert stamps == sorted(stamps)
    recorded = bag_schemas(bag)
    for topic in (topics.ROBOT_MARKERS, topics.TF, topics.BODY_STATE, topics.APEX):
        channel = channels[topic]
        assert (channel["schemaName"], channel["schemaEncoding"],
                channel["schema"]) == recorded[topic]
        assert channel["encoding"] == "cdr"
    bag_data = {m.data for m in read_messages(bag, topics=[topics.ROBOT_MARKERS])}
    assert {data for _, data in payloads} <= bag_data  # the very bytes the bag holds


@pytest.mark.ros
def test_bag_play_serves_the_bag_live(slimpod_run_bag: Path, ros_domain: int) -> None:
    bag = slimpod_run_bag
    port = free_port()
    # Played from LEAD s of bag time before the first marker to the last one (the bag's start
    # and end are the launch's start-up and stop: seconds without markers, played at 0.5x).
    start_ns = min(m.log_time_ns for m in read_messages(bag))
    marker_ns = [m.log_time_ns for m in read_messages(bag, topics=[topics.ROBOT_MARKERS])]
    offset = max(0.0, (marker_ns[0] - start_ns) * 1e-9 - LEAD)
    duration = (marker_ns[-1] - start_ns) * 1e-9 - offset + 0.1
    play = subprocess.Popen(
        [sys.executable, "-m", "pronk_ros.cli", "bag", "play", str(bag), "--foxglove",
         str(port), "--delay", "4", "--rate", "0.5", "--start-offset", f"{offset:.3f}",
         "--playback-duration", f"{duration:.3f}"],
        env=ros_environment(domain_id=ros_domain), stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    # The lockstep bag holds one MarkerArray per stride (every instant of it).
    channels, payloads = serve_markers(play, port, SLIMPOD_STRIDES - 1, lambda: play.pid)
    check_markers(channels[topics.ROBOT_MARKERS], payloads)
    schemas = bag_schemas(bag)
    for topic, channel in channels.items():
        assert (channel["schemaName"], channel["schemaEncoding"],
                channel["schema"]) == schemas[topic]
    in_bag = [m.data for m in read_messages(bag, topics=[topics.ROBOT_MARKERS])]
    received = [data for _, data in payloads]
    start = in_bag.index(received[0])
    assert in_bag[start:start + len(received)] == received  # in order, none lost
