"""Analysis of closed-loop runs: per-stride series, figures in the seed's style, the report.

Everything here reads results (a `ClosedLoopRun`, or the same series rebuilt from a recording)
and never runs the ROS graph.
"""
