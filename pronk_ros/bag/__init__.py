"""rosbag2-convention MCAP bags: write, read, summarize, convert and recover them without a ROS
graph.

Modules: `writer` (BagWriter), `reader` (summaries, messages), `info` (the `pronk bag info`
text), `recover` (after a SIGKILL), `reindex` (metadata.yaml from the storage files),
`convert` (rewrite with other compression, topics, window, splits), `schema` (message
definitions and type hashes), `qos` (offered QoS profiles), `metadata` (metadata.yaml and the
`rosbag2` record), `player` (timed replay), `export` (CSV / JSON Lines), `errors`. Messages
are decoded by `pronk_ros.messages`; `pronk_ros.analysis` reads a launched run's strides.

Import from the modules themselves: the package imports none of them, so `pronk bag info`
loads no writer, recover or compression library.
"""
