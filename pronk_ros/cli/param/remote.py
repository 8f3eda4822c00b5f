"""One live node's parameters through rclpy's AsyncParameterClient, answers awaited with resends.

Discovery can announce a node's parameter services before their response writers have matched
this tool's readers; the RMW then drops the response. A request that leaves the node in the same
state however often it arrives (a list, a get, setting the same values) is sent again every
RESEND_PERIOD until one answer arrives or the deadline passes; a delete is sent once.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from rcl_interfaces.msg import Parameter, ParameterDescriptor, ParameterType, ParameterValue
from rclpy.parameter_client import AsyncParameterClient
from rclpy.task import Future

from pronk_ros.cli.node_names import wait_for_node
from pronk_ros.cli.topic.graph import ToolNode
from pronk_ros.core.errors import PronkError

RESEND_PERIOD = 1.0  # s: wait for an answer before sending the request again

#: ros2param's names of the parameter types.
TYPE_NAMES: dict[int, str] = {
    ParameterType.PARAMETER_BOOL: "boolean",
    ParameterType.PARAMETER_INTEGER: "integer",
    ParameterType.PARAMETER_DOUBLE: "double",
    ParameterType.PARAMETER_STRING: "string",
    ParameterType.PARAMETER_BYTE_ARRAY: "byte array",
    ParameterType.PARAMETER_BOOL_ARRAY: "boolean array",
    ParameterType.PARAMETER_INTEGER_ARRAY: "integer array",
    ParameterType.PARAMETER_DOUBLE_ARRAY: "double array",
    ParameterType.PARAMETER_STRING_ARRAY: "string array",
    ParameterType.PARAMETER_NOT_SET: "not set",
}


class ParameterServiceError(PronkError, TimeoutError):
    """The node's parameter services did not appear or did not answer before the deadline."""


class RemoteParameters:
    """The parameter services of node ``name``, all requests bounded by one deadline."""

    def __init__(self, tool: ToolNode, name: str, timeout: float, deadline: float) -> None:
        self.tool = tool
        self.name = name
        self.timeout = timeout
        self.deadline = deadline  # time.monotonic() value
        self.client = AsyncParameterClient(tool.node, name)

    def remaining(self) -> float:
        return max(0.0, self.deadline - time.monotonic())

    def has_services(self) -> bool:
        """True once every parameter service of the node is available (False at the deadline)."""
        return self.tool.spin_until(self.client.services_are_ready, self.remaining())

    def answer(self, send: Callable[[], Future], *, resend: bool = True) -> Any:
        """The response to the request ``send()`` makes, sent again while unanswered if
        ``resend``."""
        if not self.has_services():
            raise ParameterServiceError(f"node {self.name!r} offers no parameter services "
                                        f"(none after {self.timeout:g} s)")
        sent: list[Future] = []
        while True:
            if resend or not sent:
                sent.append(send())
            if self.tool.spin_until(lambda: any(f.done() for f in sent),
                                    min(RESEND_PERIOD, self.remaining())):
                return next(f for f in sent if f.done()).result()
            if self.remaining() <= 0.0:
                raise ParameterServiceError(f"node {self.name!r} did not answer within "
                                            f"{self.timeout:g} s")

    # -- the requests -------------------------------------------------------------------------
    def names(self, prefixes: list[str] | None = None) -> list[str]:
        """The node's parameter names, sorted."""
        response = self.answer(lambda: self.client.list_parameters(prefixes or []))
        return sorted(response.result.names)

    def values(self, names: list[str]) -> list[ParameterValue]:
        return list(self.answer(lambda: self.client.get_parameters(names)).values)

    def descriptors(self, names: list[str]) -> list[ParameterDescriptor]:
        return list(self.answer(lambda: self.client.describe_parameters(names)).descriptors)

    def set(self, parameters: list[Parameter]) -> list[Any]:
        """The SetParametersResult of each parameter, in order."""
        return list(self.answer(lambda: self.client.set_parameters(parameters)).results)

    def delete(self, names: list[str]) -> list[Any]:
        return list(self.answer(lambda: self.client.delete_parameters(names),
                                resend=False).results)


@contextmanager
def remote_parameters(args: argparse.Namespace, verb: str) -> Iterator[RemoteParameters]:
    """The parameters of ``args.node_name`` once it is in the graph, within ``args.timeout``."""
    deadline = time.monotonic() + args.timeout
    with ToolNode(f"param_{verb}") as tool:
        name = wait_for_node(tool, args.node_name, args.timeout,
                             include_hidden=args.include_hidden_nodes)
        yield RemoteParameters(tool, name, args.timeout, deadline)


def report_results(names: list[str], results: list[Any], done: str, refused: str) -> int:
    """Print each parameter's outcome as ros2param does (``done``/``refused`` and the node's
    reason; the name first when there are several); 0, or 1 if any was refused. A single
    refused request raises PronkError with its line (one line on stderr, exit 1)."""
    import sys

    failed = []
    for name, result in zip(names, results, strict=True):
        message = done if result.successful else refused
        message += f": {result.reason}" if result.reason else ""
        message = f"{name}: {message}" if len(names) > 1 else message
        if result.successful:
            print(message)
        else:
            failed.append(message)
    if len(failed) == 1 and len(names) == 1:
        raise PronkError(failed[0])
    for message in failed:
        print(message, file=sys.stderr)
    return 1 if failed else 0
