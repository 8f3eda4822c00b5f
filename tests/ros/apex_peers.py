"""Two peers for the DDS exchange test: `publish N` sends ApexStates, `subscribe N` checks them."""

from __future__ import annotations

import faulthandler
import signal
import sys
import time

import rclpy
from pronk_msgs.msg import ApexState
from rclpy.executors import ExternalShutdownException

from pronk_ros.ros.environment import enforce_localhost
from pronk_ros.ros.graph import wait_for_matched
from pronk_ros.ros.topics import APEX, GAIT_QOS


def expected(stride: int) -> ApexState:
    """The content of the stride-th message, known to both peers."""
    message = ApexState(stride=stride, height=0.195 + 1e-4 * stride, speed=1.6 - 1e-3 * stride,
                        pitch=-0.01 * stride, pitch_rate=0.5 / (stride + 1),
                        position=0.3 * stride)
    message.header.stamp.sec = stride
    message.header.stamp.nanosec = 1000 * stride
    message.header.frame_id = "world"
    return message


def publish(count: int) -> int:
    node = rclpy.create_node("apex_publisher")
    publisher = node.create_publisher(ApexState, APEX, GAIT_QOS)
    if not wait_for_matched(publisher, timeout=30.0):
        print("no subscriber appeared", flush=True)
        return 1
    for stride in range(count):
        publisher.publish(expected(stride))
    if not publisher.wait_for_all_acked(rclpy.duration.Duration(seconds=10)):
        print("not all messages were acknowledged", flush=True)
        return 1
    print(f"published {count}", flush=True)
    node.destroy_node()
    return 0


def subscribe(count: int) -> int:
    node = rclpy.create_node("apex_subscriber")
    received: list[ApexState] = []
    node.create_subscription(ApexState, APEX, received.append, GAIT_QOS)
    print("subscribed", flush=True)
    deadline = time.monotonic() + 30.0
    while len(received) < count and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    wrong = [m.stride for m in received if m != expected(m.stride)]
    strides = [m.stride for m in received]
    node.destroy_node()
    if strides != list(range(count)) or wrong:
        print(f"FAIL strides={strides} wrong={wrong}", flush=True)
        return 1
    print(f"received {count} intact", flush=True)
    return 0


def main() -> int:
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # the stop ladder's last word
    enforce_localhost()
    # No rclpy handlers: they keep SIGTERM caught to the process's end, so a peer stuck in C
    # (DDS's teardown) would not answer it; Python's SIGINT and the default SIGTERM do.
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    role, count = sys.argv[1], int(sys.argv[2])
    try:
        return publish(count) if role == "publish" else subscribe(count)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 1
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
