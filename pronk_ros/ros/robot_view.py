"""The simulator's robot view: markers and TF with every BodyState sample (realtime) or with
every stride's BodyStateBatch, the stride in one message each (lockstep)."""

from __future__ import annotations

import numpy as np
from rclpy.node import Node
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from pronk_ros.core.robot_geometry import (
    FRICTION,
    RobotPoses,
    held_loads,
    leg_loads_at,
    leg_set,
    robot_poses,
)
from pronk_ros.core.sampling import BodySamples
from pronk_ros.core.scenario import Scenario
from pronk_ros.core.states import Command, StrideResult
from pronk_ros.messages.conversions import time_msg
from pronk_ros.ros import topics
from pronk_ros.ros.robot_markers import RobotMessages, hip_transforms


class RobotView:
    """Publishers of /pronk/robot_markers, /tf and /tf_static (sent once) on ``node``."""

    def __init__(self, node: Node, scenario: Scenario) -> None:
        self.scenario = scenario
        self.legs = leg_set(scenario.plant_params(0))
        self.hip_offsets = self.legs.hip_offsets
        friction = scenario.slimpod_options().friction if scenario.plant == "slimpod" else None
        self.friction = FRICTION if friction is None else friction
        self.leg_angle = np.zeros(len(self.hip_offsets))  # the last drawn, held in flight
        self.encoder = RobotMessages(len(self.hip_offsets))
        self.marker_pub = node.create_publisher(MarkerArray, topics.ROBOT_MARKERS,
                                                topics.STREAM_QOS)
        self.tf_pub = node.create_publisher(TFMessage, topics.TF, topics.STREAM_QOS)
        self.static_pub = node.create_publisher(TFMessage, topics.TF_STATIC,
                                                topics.TF_STATIC_QOS)
        self.static_pub.publish(hip_transforms(self.hip_offsets,
                                               time_msg(scenario.initial.time)))

    @property
    def publishers(self) -> tuple:
        return self.marker_pub, self.tf_pub, self.static_pub

    def messages(self, samples: BodySamples, stride: int, result: StrideResult | None = None,
                 command: Command | None = None) -> list[tuple[bytes, bytes]]:
        """(markers, transform) of each sample of ``stride``, serialized: the robot from the
        stride's result and command, or with the legs held (the flight before the command)."""
        poses = self._poses(samples, stride, result, command)
        if poses is None:
            return []
        markers, transforms = self.encoder.encode(poses)
        return list(zip(markers, transforms, strict=True))

    def stride_messages(self, samples: BodySamples, stride: int, result: StrideResult,
                        command: Command) -> tuple[bytes, bytes] | None:
        """(markers, transforms) of every sample of ``stride`` in one message each, serialized
        (`RobotMessages.encode_stride`); None without samples."""
        poses = self._poses(samples, stride, result, command)
        return None if poses is None else self.encoder.encode_stride(poses)

    def _poses(self, samples: BodySamples, stride: int, result: StrideResult | None,
               command: Command | None) -> RobotPoses | None:
        if result is None or result.trajectory is None or command is None:
            loads = held_loads(self.leg_angle, samples.time)
        else:
            # The legs of the stride's plant: the same every stride without plant changes.
            legs = (leg_set(self.scenario.plant_params(stride)) if self.scenario.plant_changes
                    else self.legs)
            loads = leg_loads_at(result.trajectory, result.events, legs, command,
                                 samples.time, samples.leg_in_contact)
        if not len(samples):
            return None
        self.leg_angle = loads.leg_angle[-1]
        return robot_poses(samples, loads, self.hip_offsets, self.friction)

    def publish(self, markers: bytes, transform: bytes) -> None:
        self.marker_pub.publish(markers)
        self.tf_pub.publish(transform)
