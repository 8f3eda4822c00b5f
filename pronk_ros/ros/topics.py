"""Topic names and QoS profiles: the one place nodes, launcher, tools and tests take them from."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

APEX = "/pronk/apex"  # pronk_msgs/ApexState, once per stride
LEG_COMMAND = "/pronk/leg_command"  # pronk_msgs/LegCommand, answering each apex
STIFFNESS = "/pronk/stiffness"  # pronk_msgs/StiffnessEstimate, once per stride
GAIT_EVENT = "/pronk/gait_event"  # pronk_msgs/GaitEvent
BODY_STATE = "/pronk/body_state"  # pronk_msgs/BodyState at a fixed simulated rate
CLOCK = "/clock"  # rosgraph_msgs/Clock from the simulator
DIAGNOSTICS = "/diagnostics"  # diagnostic_msgs/DiagnosticArray from every node

#: Gait-level traffic: nothing may be lost, bursts of a lockstep run must fit the queue, and a
#: reader whose match completes late (discovery on a loaded machine can take a second) or that
#: joins late (a restarted adapter, a recorder) still receives the recent strides.
GAIT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Subscriptions of the controller and the adapter: transient local for a late match at
#: start-up, a short history so a restarted node catches up in a few strides, not a thousand.
RECENT_GAIT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Continuous state stream: reliable so recordings are complete.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: Simulated clock.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: Diagnostics, as diagnostic_updater publishes them.
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
