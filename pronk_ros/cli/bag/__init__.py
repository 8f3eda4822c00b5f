"""Inspect and repair rosbag2-convention MCAP bags (like `ros2 bag`)."""

from __future__ import annotations

#: Sub-verb name -> module under pronk_ros.cli with `add_arguments(parser)` and `run(args)`;
#: the first line of the module's docstring is the sub-verb's help.
SUBVERBS: dict[str, str] = {
    "info": "bag.info",
    "recover": "bag.recover",
    "reindex": "bag.reindex",
    "convert": "bag.convert",
    "play": "bag.play",
    "export": "bag.export",
    "record": "bag.record",
    "analyze": "bag.analyze",
    "rerun": "bag.rerun",
    "animate": "bag.animate",
}
