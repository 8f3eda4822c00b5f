"""pronk_msgs and other ROS messages without a ROS graph: below both `bag` and `ros`.

Modules: `introspection` (types by name, messages <-> plain data, YAML-like text, CSV rows) and
`conversions` (every pronk_msgs message <-> its core twin, both ways, validated once).
"""
