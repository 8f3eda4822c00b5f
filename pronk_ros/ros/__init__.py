"""The thin ROS 2 shell: nodes, topic names and QoS, process supervision, graph helpers."""
