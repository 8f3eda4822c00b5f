"""rosbag2-convention MCAP bags: write, read, summarize and recover them without a ROS graph."""
