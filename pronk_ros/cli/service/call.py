"""Call a service with a request built from YAML values (like ros2 service call).

VALUES is a YAML mapping of the request's fields, e.g. '{data: true}'. The request is sent once
the service is ready; -r repeats it at a rate until Ctrl-C.
"""

from __future__ import annotations

import argparse

from pronk_ros.cli.arguments import positive_float

TIMEOUT = 10.0  # s: default longest wait for the service and for each response


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("service_name", help="name of the service, e.g. /pronk_player/pause")
    parser.add_argument("service_type", help="type of the service, e.g. std_srvs/srv/SetBool")
    parser.add_argument("values", nargs="?", default="{}",
                        help="YAML mapping of the request's fields (default '{}')")
    parser.add_argument("-r", "--rate", type=positive_float, metavar="N",
                        help="repeat the call at N Hz until Ctrl-C (default: call once)")
    parser.add_argument("--timeout", type=positive_float, default=TIMEOUT, metavar="S",
                        help="longest wait for the service and for each response [s] "
                             f"(default {TIMEOUT:g})")


def run(args: argparse.Namespace) -> int:
    import time

    from pronk_ros.cli.service.graph import service_class, wait_for_service
    from pronk_ros.cli.topic.graph import SETTLE_TIME, GraphTimeoutError, ToolNode
    from pronk_ros.messages.introspection import message_from_data, parse_yaml_values

    # Everything the user typed is checked before any DDS traffic.
    service_type = service_class(args.service_type)
    request = message_from_data(service_type.Request, parse_yaml_values(args.values), now_ns=0)
    with ToolNode("service_call") as tool:
        name = tool.resolve(args.service_name)
        types = wait_for_service(tool, name, args.timeout)  # before our client shows as one
        client = tool.node.create_client(service_type, name)
        if args.service_type not in types:
            raise GraphTimeoutError(f"service {name} has type {', '.join(types)}, not "
                                    f"{args.service_type}")
        if not tool.spin_until(client.service_is_ready, args.timeout):
            raise GraphTimeoutError(f"service {name} not ready after {args.timeout:g} s")
        # The server must also have discovered our response reader, or it drops the response.
        tool.spin_for(SETTLE_TIME)
        start = time.monotonic()
        calls = 0
        try:
            while True:
                print(f"requester: making request: {request!r}\n", flush=True)
                future = client.call_async(request)
                if not tool.spin_until(future.done, args.timeout):
                    raise GraphTimeoutError(f"service {name} did not answer within "
                                            f"{args.timeout:g} s")
                print(f"response:\n{future.result()!r}\n", flush=True)
                calls += 1
                if args.rate is None:
                    return 0
                tool.spin_for(max(start + calls / args.rate - time.monotonic(), 0.0))
        except KeyboardInterrupt:
            return 0
