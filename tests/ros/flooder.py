"""A hostile publisher process: NaN messages on one input topic of the suite (ApexState,
StiffnessEstimate or LegCommand) at RATE messages per wall second, until SIGINT or SIGTERM.

  python -m tests.ros.flooder TOPIC RATE

The topic is offered with the suite's own QoS (so it matches every reader, transient-local
ones included). Paced by the wall clock in SLICE steps; a starved flooder catches up at most
BACKLOG seconds, so it floods less rather than in long bursts. Prints ``flooding`` once the
topic has a reader, and ``sent <topic> N in T s`` at the end.
"""

from __future__ import annotations

import math
import signal
import sys
import time

import rclpy
from pronk_msgs.msg import ApexState, LegCommand, StiffnessEstimate

from pronk_ros.ros import topics
from pronk_ros.ros.environment import enforce_localhost
from pronk_ros.ros.graph import wait_for_matched

SLICE = 0.005  # s, wall clock
BACKLOG = 0.1  # s, wall clock
NAN = math.nan


def hostile_messages() -> dict[str, object]:
    return {
        topics.APEX: ApexState(stride=1, height=NAN, speed=NAN),
        topics.STIFFNESS: StiffnessEstimate(stride=1, stiffness=NAN),
        topics.LEG_COMMAND: LegCommand(stride=1, touchdown_angle=NAN),
    }


def main() -> int:
    topic, rate = sys.argv[1], float(sys.argv[2])
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    enforce_localhost()
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("hostile_flooder", enable_rosout=False,
                             start_parameter_services=False)
    message = hostile_messages()[topic]
    publisher = node.create_publisher(type(message), topic, topics.TOPIC_QOS[topic])
    if not wait_for_matched(publisher, timeout=60.0):
        print(f"no reader of {topic} appeared", flush=True)
        return 1
    print("flooding", flush=True)
    slot, sent = 0, 0  # the next message's place in the schedule; messages sent
    start = time.monotonic()
    while not stop:
        due = int((time.monotonic() - start) * rate)
        first = max(slot, due - int(rate * BACKLOG))
        for stride in range(first, due):
            message.stride = stride
            publisher.publish(message)
        sent += max(due - first, 0)
        slot = max(slot, due)
        time.sleep(SLICE)
    elapsed = time.monotonic() - start
    print(f"sent {topic} {sent} in {elapsed:.2f} s", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
