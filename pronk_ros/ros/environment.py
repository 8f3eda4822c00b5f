"""The environment every ROS process of the project runs in: loopback-only DDS, own domain."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator, Mapping

#: DDS discovery never leaves loopback (ros2.md section 3: mandatory for every process we start).
DISCOVERY_RANGE = "LOCALHOST"


def ros_environment(base: Mapping[str, str] | None = None,
                    domain_id: int | None = None) -> dict[str, str]:
    """A child-process environment: localhost-only discovery, the given domain, unbuffered output.

    ``AMENT_PREFIX_PATH`` defaults to this interpreter's prefix (the venv) so share files such as
    ``.msg`` definitions resolve through the ament index.
    """
    env = dict(os.environ if base is None else base)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DISCOVERY_RANGE
    if domain_id is not None:
        if not 0 <= domain_id <= 232:
            raise ValueError(f"ROS_DOMAIN_ID must lie in [0, 232], got {domain_id}")
        env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def enforce_localhost() -> None:
    """Make this process's DDS loopback-only; call before ``rclpy.init``."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DISCOVERY_RANGE
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)


@contextlib.contextmanager
def domain_environment(domain_id: int) -> Iterator[dict[str, str]]:
    """This process's environment switched to ``domain_id`` (loopback only), then restored.

    In-process nodes created inside join that domain; the environment for child processes is
    yielded.
    """
    saved = dict(os.environ)
    env = ros_environment(domain_id=domain_id)
    os.environ.update(env)
    try:
        yield env
    finally:
        os.environ.clear()
        os.environ.update(saved)
