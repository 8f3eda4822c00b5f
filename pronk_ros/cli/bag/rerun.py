"""Re-run a controller/adapter pair against a recorded run and record what it would command.

The bag's ApexStates are played in lockstep into a fresh pronk_controller and pronk_adapter
(with --param overrides, e.g. pronk_adapter:gain:=0.9); their commands and estimates go to a
new bag, and the commands are compared with the recorded ones stride by stride.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pronk_ros.cli.arguments import positive_float
from pronk_ros.core.errors import PronkError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="the recorded run (bag directory)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="new bag directory")
    parser.add_argument("--scenario", help="scenario of the run (default: from the bag)")
    parser.add_argument("--param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                        help="parameter override for the controller or adapter (repeatable)")
    parser.add_argument("--no-adapter", action="store_true", help="re-run without adaptation")
    parser.add_argument("--answer-timeout", type=positive_float, default=5.0,
                        help="longest wait for each command [s]")


def run(args: argparse.Namespace) -> int:
    from pronk_ros.analysis.recorded_run import SCENARIO_KEY, read_recorded_run
    from pronk_ros.core.scenario import load_scenario
    from pronk_ros.ros.launch import parse_overrides
    from pronk_ros.ros.rerun import rerun

    name = args.scenario or read_recorded_run(args.bag).custom_data.get(SCENARIO_KEY)
    if name is None:
        raise PronkError(f"{args.bag} does not say which scenario it ran; pass --scenario")
    load_scenario(name)
    try:
        overrides = parse_overrides(args.param)
    except ValueError as exc:
        raise PronkError(str(exc)) from None
    result = rerun(args.bag, args.output, name, overrides, adapter=not args.no_adapter,
                   answer_timeout=args.answer_timeout)
    d = result.difference
    print(f"re-run bag: {result.output} ({result.answered} commands)")
    print(f"compared:   {d.strides} strides")
    print(f"max |original - re-run|: angle {d.angle:.3e} rad, r_td {d.r_td:.3e} m, "
          f"k_hat {d.map_stiffness:.3e} N/m")
    print("identical commands" if d.identical else f"commands differ from stride "
          f"{d.first_differing}")
    for report in result.reports:
        print(f"process:    {report.describe()}")
    return 0 if all(r.clean for r in result.reports) else 1
