"""pronk_ros: adaptive dead-beat control of the planar pronking hexapod (Slimpod) on ROS 2."""

__version__ = "0.1.0"
