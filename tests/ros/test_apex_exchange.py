"""Two separate processes exchange ApexState messages over real DDS."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from tests.harness import native_stacks

PEERS = str(Path(__file__).with_name("apex_peers.py"))


@pytest.mark.ros
def test_publisher_and_subscriber_processes_exchange_apex_states(ros_processes) -> None:
    subscriber = ros_processes.start("subscriber", [sys.executable, PEERS, "subscribe", "50"])
    assert subscriber.wait_for_output("subscribed", timeout=60), subscriber.output
    publisher = ros_processes.start("publisher", [sys.executable, PEERS, "publish", "50"])
    code = publisher.wait(60)
    # Once it hung after "published 50" (a quiet suite run): where, if it does again.
    assert code == 0, publisher.output + ("" if code is not None else
                                          "\n" + native_stacks(publisher.pid))
    assert subscriber.wait(60) == 0, subscriber.output
    assert "received 50 intact" in subscriber.output
