"""rosbag2-convention MCAP bags: write, read, summarize, convert and recover them without a ROS
graph.

Modules: `writer` (BagWriter), `reader` (summaries, messages), `info` (the `pronk bag info`
text), `recover` (after a SIGKILL), `reindex` (metadata.yaml from the storage files),
`convert` (rewrite with other compression, topics, window, splits), `schema` (message
definitions and type hashes), `qos` (offered QoS profiles), `metadata` (metadata.yaml and the
`rosbag2` record), `player` (timed replay), `export` (CSV / JSON Lines), `errors`. Messages
are decoded by `pronk_ros.messages`; `pronk_ros.analysis` reads a launched run's strides.
"""

from pronk_ros.bag.errors import (
    BagError,
    BagExistsError,
    BagFormatError,
    BagNotFoundError,
    DefinitionNotFoundError,
    UnknownTopicError,
)
from pronk_ros.bag.qos import QosProfile
from pronk_ros.bag.reader import BagMessage, BagSummary, read_bag_summary, read_messages
from pronk_ros.bag.recover import RecoveryResult, recover_bag
from pronk_ros.bag.schema import MessageDefinition, message_definition, type_hash
from pronk_ros.bag.writer import BagWriter

__all__ = [
    "BagError", "BagExistsError", "BagFormatError", "BagMessage", "BagNotFoundError",
    "BagSummary", "BagWriter", "DefinitionNotFoundError", "MessageDefinition", "QosProfile",
    "RecoveryResult", "UnknownTopicError", "message_definition", "read_bag_summary",
    "read_messages", "recover_bag", "type_hash",
]
