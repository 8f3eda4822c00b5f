"""What a `pronk` process leaves out at start-up that a ROS library would load for it.

rosidl_generator_py's ``__init__`` imports the message code generator (rosidl_parser's grammar,
lark: ~40 ms of CPU, a quarter of bare rclpy's start) only to offer `generate_py`, which a
running process never calls. Every generated message class imports the package for one function,
`import_type_support`, when its type support is first needed (a node's /parameter_events
publisher). `without_message_code_generator` enters the package without its ``__init__`` and
gives it that function from the package's own module.
"""

from __future__ import annotations

import importlib.util
import sys

PACKAGE = "rosidl_generator_py"


def without_message_code_generator() -> None:
    """Make ``import rosidl_generator_py`` skip the code generator (no-op once imported)."""
    if PACKAGE in sys.modules or (spec := importlib.util.find_spec(PACKAGE)) is None:
        return
    package = importlib.util.module_from_spec(spec)
    sys.modules[PACKAGE] = package
    from rosidl_generator_py.import_type_support_impl import import_type_support

    package.import_type_support = import_type_support
    package.__all__ = ["import_type_support"]
