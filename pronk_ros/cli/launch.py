"""Launch the node suite (simulator, controller, adapter) on a scenario and summarise the run.

Every node runs as its own process with loopback-only discovery, in ROS_DOMAIN_ID when it is
set (or --domain-id), else in a free domain; the launch prints how to reach the run from another
shell (`ROS_DOMAIN_ID=N pronk topic list`).
Parameter overrides: --params-file FILE (ros2's parameters YAML: node names holding
``ros__parameters``) and --param NODE:NAME:=VALUE (e.g. pronk_adapter:gain:=0.8), which wins.
Every topic is recorded by pronk_recorder into bags/<scenario>_<UTC time>/ unless --no-record;
--foxglove [PORT] also serves it live to Foxglove (ws://127.0.0.1:PORT, default 8765).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from pronk_ros.cli.arguments import (
    INTERRUPTED,
    UsageError,
    non_negative_float,
    non_negative_int,
    port_number,
    positive_float,
    positive_int,
)
from pronk_ros.core.errors import PronkError
from pronk_ros.core.scenario import load_scenario, scenario_names
from pronk_ros.ros.foxglove_live import DEFAULT_PORT

#: ROS_DOMAIN_IDs whose RTPS ports fit in 16 bits (7400 + 250 * 232 + 249 < 65536).
DOMAIN_IDS = range(0, 233)


def domain_id(text: str) -> int:
    """argparse type: a ROS_DOMAIN_ID."""
    value = non_negative_int(text)
    if value not in DOMAIN_IDS:
        raise argparse.ArgumentTypeError(f"must lie in 0..{DOMAIN_IDS.stop - 1}, got {text}")
    return value


def environment_domain() -> int | None:
    """ROS_DOMAIN_ID of the environment, None if unset or empty; UsageError if invalid."""
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return None
    try:
        return domain_id(text)
    except (argparse.ArgumentTypeError, ValueError) as exc:
        reason = exc if isinstance(exc, argparse.ArgumentTypeError) else "not an integer"
        raise UsageError(f"ROS_DOMAIN_ID={text!r}: {reason} (unset it for a free "
                         "domain)") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="stiffness_low_20",
                        help=f"scenario name ({', '.join(scenario_names())}) or YAML path")
    parser.add_argument("--no-adapter", action="store_true",
                        help="run without the stiffness adapter (non-adaptive)")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                        help="lockstep: each apex waits for its command (default); realtime: "
                             "simulated time follows the wall clock")
    parser.add_argument("--status-every", type=non_negative_float, metavar="S",
                        help="print a status line (stride, apex error, k_hat, misses) every S "
                             "wall seconds; 0 = none (default 5 in realtime mode, else 0)")
    parser.add_argument("--strides", type=positive_int,
                        help="override the scenario's stride count")
    parser.add_argument("--rate-factor", type=positive_float, default=1.0,
                        help="realtime mode: simulated seconds per wall second")
    parser.add_argument("--body-state-rate", type=non_negative_float, default=100.0,
                        help="BodyState rate in simulated time [Hz], 0 = off")
    parser.add_argument("--no-robot-view", action="store_true",
                        help="no robot markers and TF with the BodyState stream")
    parser.add_argument("--param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                        help="parameter override for one node (repeatable; wins over "
                             "--params-file)")
    parser.add_argument("--params-file", action="append", default=[], type=Path,
                        metavar="FILE", help="ros2 parameters YAML: {node: {ros__parameters: "
                        "{name: value}}}, node names or /** wildcards (repeatable, later "
                        "files win)")
    parser.add_argument("--respawn", action="append", default=[], metavar="NODE",
                        help="respawn NODE too if it dies (repeatable; the controller and the "
                             "adapter are respawned by default)")
    parser.add_argument("--no-respawn", action="store_true",
                        help="respawn no node by default: a dead node ends the run")
    parser.add_argument("--respawn-delay", type=non_negative_float, default=1.0, metavar="S",
                        help="wait S seconds before a respawn (default 1)")
    parser.add_argument("--respawn-limit", type=non_negative_int, default=3, metavar="N",
                        help="respawn a node at most N times (default 3)")
    parser.add_argument("--miss-budget", type=non_negative_float, default=0.05,
                        metavar="FRACTION", help="exit 1 when more than this fraction of the "
                        "strides ran on a fallback command (default 0.05); a bag that lost "
                        "messages always exits 1")
    parser.add_argument("--domain-id", type=domain_id,
                        help="ROS_DOMAIN_ID, 0..232 (default: $ROS_DOMAIN_ID if set, else a free "
                             "one in 1..100)")
    parser.add_argument("--no-colour", "--no-color", action="store_true",
                        help="plain prefixed output (also when NO_COLOR is set)")
    parser.add_argument("--bag", metavar="NAME",
                        help="bag directory (default bags/<scenario>_<UTC timestamp>)")
    parser.add_argument("--no-record", action="store_true", help="do not record the run")
    parser.add_argument("--compression", choices=("none", "zstd", "lz4"), default="none",
                        help="MCAP chunk compression of the bag")
    parser.add_argument("--foxglove", nargs="?", type=port_number, const=DEFAULT_PORT,
                        metavar="PORT", help="serve the recorded topics live to Foxglove on "
                        f"ws://127.0.0.1:PORT (default {DEFAULT_PORT})")


def run(args: argparse.Namespace) -> int:
    from pronk_ros.ros.launch import LaunchOptions, launch, parse_overrides

    scenario = load_scenario(args.scenario)
    domain = args.domain_id if args.domain_id is not None else environment_domain()
    try:
        overrides = parse_overrides(args.param)
    except ValueError as exc:
        raise PronkError(str(exc)) from None
    if args.foxglove and args.no_record:
        raise PronkError("--foxglove serves what the recorder records: drop --no-record")
    bag, extra_nodes = None, ()
    if not args.no_record:
        from pronk_ros.ros.recorder_node import recorder_spec, timestamped_name

        bag = Path(args.bag or Path("bags") / timestamped_name(scenario.name)).absolute()
        robot_view = not args.no_robot_view and args.body_state_rate > 0.0
        extra_nodes = (recorder_spec(bag, adapter=not args.no_adapter, robot_view=robot_view,
                                     compression=args.compression, scenario=args.scenario,
                                     foxglove_port=args.foxglove or 0),)
    options = LaunchOptions(scenario=args.scenario, adapter=not args.no_adapter,
                            mode=args.mode, strides=args.strides, rate_factor=args.rate_factor,
                            body_state_rate=args.body_state_rate,
                            robot_view=not args.no_robot_view, overrides=overrides,
                            respawn=respawned(args), respawn_delay=args.respawn_delay,
                            respawn_limit=args.respawn_limit, domain_id=domain,
                            colour=not args.no_colour and not os.environ.get("NO_COLOR"),
                            extra_nodes=extra_nodes, status_every=status_every(args),
                            miss_budget=args.miss_budget)
    if args.params_file:
        from pronk_ros.cli.params_file import load_params_file, merged
        from pronk_ros.ros.launch import node_specs

        nodes = [spec.name for spec in node_specs(options, scenario)]
        options.overrides = merged(*(load_params_file(path, nodes) for path in args.params_file),
                                   overrides)
    if bag is not None:
        from pronk_ros.bag.writer import create_bag_directory

        create_bag_directory(bag)  # a bag that cannot be written stops the launch here
    used: list[int] = []

    def reachable(chosen: int) -> None:
        used.append(chosen)
        print(f"reach the run from another shell: {reach(chosen)}", flush=True)

    summary = launch(options, scenario, on_ready=reachable)
    print(f"\n=== pronk launch: {scenario.name} ({scenario.description}) ===")
    print(summary.text(scenario.target))
    if used:
        print(f"domain:           {used[0]} ({reach(used[0])})")
    if bag is not None:
        print(f"bag:              {bag}")
    if summary.interrupted:
        return INTERRUPTED  # Ctrl-C or SIGTERM: like any interrupted command
    return 0 if summary.ok else 1


def status_every(args: argparse.Namespace) -> float:
    """--status-every, or its default: 5 s in realtime mode, none in lockstep."""
    if args.status_every is not None:
        return args.status_every
    return 5.0 if args.mode == "realtime" else 0.0


def respawned(args: argparse.Namespace) -> tuple[str, ...]:
    from pronk_ros.ros.launch import DEFAULT_RESPAWN

    return (() if args.no_respawn else DEFAULT_RESPAWN) + tuple(args.respawn)


def reach(domain: int) -> str:
    return f"ROS_DOMAIN_ID={domain} pronk topic list"
