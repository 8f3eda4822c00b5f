"""Topic names and QoS profiles: the one place nodes, launcher, tools and tests take them from."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

APEX = "/pronk/apex"  # pronk_msgs/ApexState, once per stride
LEG_COMMAND = "/pronk/leg_command"  # pronk_msgs/LegCommand, answering each apex
STIFFNESS = "/pronk/stiffness"  # pronk_msgs/StiffnessEstimate, once per stride
GAIT_EVENT = "/pronk/gait_event"  # pronk_msgs/GaitEvent, each as it happens (realtime)
GAIT_EVENT_BATCH = "/pronk/gait_event_batch"  # pronk_msgs/GaitEventBatch, a stride's (lockstep)
BODY_STATE = "/pronk/body_state"  # pronk_msgs/BodyState at a fixed simulated rate (realtime)
BODY_STATE_BATCH = "/pronk/body_state_batch"  # pronk_msgs/BodyStateBatch, a stride's (lockstep)
CLOCK = "/clock"  # rosgraph_msgs/Clock from the simulator
DIAGNOSTICS = "/diagnostics"  # diagnostic_msgs/DiagnosticArray from every node
ROBOT_MARKERS = "/pronk/robot_markers"  # visualization_msgs/MarkerArray, with the body state
TF = "/tf"  # tf2_msgs/TFMessage: world -> body, with the body state
TF_STATIC = "/tf_static"  # tf2_msgs/TFMessage: body -> hip_i, once

#: Apexes and gait events (simulator -> everyone): reliable and deep enough for a lockstep
#: burst. Volatile: the simulator starts only once every expected reader is matched, and
#: transient-local writers were measured to lose samples to slow readers in full-speed runs.
GAIT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
#: Answers (LegCommand, StiffnessEstimate; one per stride): transient local, so a reader whose
#: match completes late (discovery on a loaded machine can take a second) still gets them.
ANSWER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The simulator's and controller's subscriptions to answers (they need only the latest): a
#: short history, so a restarted node catches up in a few strides, not a thousand, and an answer
#: behind a flood of hostile messages waits behind at most ten (1000 deep, a 5 kHz flood the
#: node cannot keep up with delays it 0.2 s, past every realtime deadline).
RECENT_ANSWER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                               reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Continuous state stream: reliable so recordings are complete.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: Simulated clock.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: Diagnostics, as diagnostic_updater publishes them.
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)

#: Static transforms, as tf2's static broadcaster offers them: the latest message to every
#: reader that joins later.
TF_STATIC_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


#: The profile each topic is published with (readers that want everything use it too).
TOPIC_QOS: dict[str, QoSProfile] = {
    APEX: GAIT_QOS, GAIT_EVENT: GAIT_QOS, GAIT_EVENT_BATCH: GAIT_QOS, LEG_COMMAND: ANSWER_QOS,
    STIFFNESS: ANSWER_QOS, BODY_STATE: STREAM_QOS, BODY_STATE_BATCH: STREAM_QOS,
    CLOCK: CLOCK_QOS, DIAGNOSTICS: DIAGNOSTICS_QOS, ROBOT_MARKERS: STREAM_QOS, TF: STREAM_QOS,
    TF_STATIC: TF_STATIC_QOS,
}
