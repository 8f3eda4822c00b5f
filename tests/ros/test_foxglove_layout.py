"""The shipped Foxglove layout names only topics and fields the suite publishes."""

from __future__ import annotations

import json
from pathlib import Path

from pronk_ros.messages.introspection import message_class
from pronk_ros.ros import topics

LAYOUT = Path(__file__).parents[2] / "docs" / "foxglove" / "pronk_layout.json"
TYPES = {topics.APEX: "pronk_msgs/msg/ApexState", topics.LEG_COMMAND: "pronk_msgs/msg/LegCommand",
         topics.STIFFNESS: "pronk_msgs/msg/StiffnessEstimate"}


def panels(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return panels(node["first"]) + panels(node["second"])


def test_the_layout_shows_the_robot_the_apex_plots_and_the_diagnostics() -> None:
    layout = json.loads(LAYOUT.read_text())
    config = layout["configById"]
    assert sorted(panels(layout["layout"])) == sorted(config)
    kinds = sorted(name.split("!")[0] for name in config)
    assert kinds == ["3D", "DiagnosticSummary", "Plot", "Plot"]
    three_d = next(c for name, c in config.items() if name.startswith("3D!"))
    assert set(three_d["topics"]) == {topics.ROBOT_MARKERS}
    assert three_d["followTf"] == "body"
    diagnostics = next(c for name, c in config.items() if name.startswith("Diagnostic"))
    assert diagnostics["topicToRender"] == topics.DIAGNOSTICS
    for name, panel in config.items():
        for path in panel.get("paths", []):
            topic, field = path["value"].rsplit(".", 1)
            fields = message_class(TYPES[topic]).get_fields_and_field_types()
            assert fields[field] in ("double", "float"), (name, path["value"])
