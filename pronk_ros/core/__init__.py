"""The functional core: physics, approximate return map, dead-beat control, adaptation.

Pure numpy/scipy. Nothing under this package may import rclpy (a test enforces it).
"""
