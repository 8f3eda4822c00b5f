"""A CLI process's message classes work without rosidl's code generator."""

from __future__ import annotations

import subprocess
import sys

PROBE = """
import sys
from pronk_ros.cli.startup import without_message_code_generator
without_message_code_generator()
without_message_code_generator()  # a second call changes nothing
from rclpy.serialization import deserialize_message, serialize_message
from pronk_msgs.msg import ApexState
from rcl_interfaces.msg import ParameterEvent
apex = ApexState(stride=7, height=0.31)
assert deserialize_message(serialize_message(apex), ApexState) == apex
ParameterEvent.__class__.__import_type_support__()
import rosidl_generator_py
print(rosidl_generator_py.__all__, 'lark' in sys.modules, 'rosidl_parser.parser' in sys.modules)
"""


def test_messages_serialize_without_the_code_generator() -> None:
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.split() == ["['import_type_support']", "False", "False"], done.stderr


def test_a_package_imported_before_is_left_whole() -> None:
    code = ("import rosidl_generator_py; from pronk_ros.cli.startup import "
            "without_message_code_generator; without_message_code_generator(); "
            "print(hasattr(rosidl_generator_py, 'generate_py'))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.split() == ["True"], done.stderr
