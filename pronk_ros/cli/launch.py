"""Launch the node suite (simulator, controller, adapter) on a scenario and summarise the run.

Every node runs as its own process in a fresh ROS_DOMAIN_ID with loopback-only discovery.
Parameter overrides: --param NODE:NAME:=VALUE (e.g. pronk_adapter:gain:=0.8).
"""

from __future__ import annotations

import argparse

from pronk_ros.core.errors import PronkError
from pronk_ros.core.scenario import load_scenario, scenario_names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="stiffness_low_20",
                        help=f"scenario name ({', '.join(scenario_names())}) or YAML path")
    parser.add_argument("--no-adapter", action="store_true",
                        help="run without the stiffness adapter (non-adaptive)")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument("--strides", type=int, help="override the scenario's stride count")
    parser.add_argument("--rate-factor", type=float, default=1.0,
                        help="realtime mode: simulated seconds per wall second")
    parser.add_argument("--body-state-rate", type=float, default=100.0,
                        help="BodyState rate in simulated time [Hz], 0 = off")
    parser.add_argument("--param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                        help="parameter override for one node (repeatable)")
    parser.add_argument("--respawn", action="append", default=[], metavar="NODE",
                        help="respawn NODE if it dies (repeatable)")
    parser.add_argument("--respawn-delay", type=float, default=1.0)
    parser.add_argument("--respawn-limit", type=int, default=3)
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: a free one)")
    parser.add_argument("--no-colour", action="store_true", help="plain prefixed output")


def run(args: argparse.Namespace) -> int:
    from pronk_ros.ros.launch import LaunchOptions, launch, parse_overrides

    scenario = load_scenario(args.scenario)
    try:
        overrides = parse_overrides(args.param)
    except ValueError as exc:
        raise PronkError(str(exc)) from None
    options = LaunchOptions(scenario=args.scenario, adapter=not args.no_adapter,
                            mode=args.mode, strides=args.strides, rate_factor=args.rate_factor,
                            body_state_rate=args.body_state_rate, overrides=overrides,
                            respawn=tuple(args.respawn), respawn_delay=args.respawn_delay,
                            respawn_limit=args.respawn_limit, domain_id=args.domain_id,
                            colour=not args.no_colour)
    summary = launch(options, scenario)
    print(f"\n=== pronk launch: {scenario.name} ({scenario.description}) ===")
    print(summary.text(scenario.target))
    return 0 if summary.ok else 1
