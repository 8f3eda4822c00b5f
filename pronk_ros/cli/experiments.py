"""Reproduce the paper's experiments: figures, JSON results and a Markdown report.

  pronk experiments list
  pronk experiments run NAME... [--plant slimpod|slip] [--input-set radial|torque] [--out DIR]
                        [--quick] [--workers N]
  pronk experiments all [--plant slimpod|slip] [--input-set radial|torque] [--out DIR]
                        [--quick] [--workers N]

Every experiment runs on both plants unless --plant picks one (repeatable). Output:
DIR/<plant>/<experiment>.png and .json, and DIR/report.md. Sweeps use all cores (a process
pool); results do not depend on the number of workers. Unknown names exit with code 2.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

from pronk_ros.cli.arguments import UsageError, one_line_errors
from pronk_ros.core.deadbeat import INPUT_SETS
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.scenario import PLANTS


def _common(parser: argparse.ArgumentParser) -> None:
    one_line_errors(parser)
    parser.add_argument("--plant", action="append", choices=PLANTS, default=None,
                        help="plant to run on (repeatable; default: slimpod and slip)")
    parser.add_argument("--input-set", choices=INPUT_SETS, default=None,
                        help="gait-level inputs of every plant: the paper's (theta_td, r_td, "
                             "r_lo) or SLIP-T's (theta_td, hip torque) (default: each plant's, "
                             "torque on the Slimpod, radial on SLIP)")
    parser.add_argument("--out", type=Path, default=Path("results"),
                        help="output directory (default results/)")
    parser.add_argument("--quick", action="store_true",
                        help="reduced grids and strides (about a tenth of the work)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                        help="worker processes (default: all cores; 1: in process)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    one_line_errors(parser)
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    listing = actions.add_parser("list", help="list the experiments")
    one_line_errors(listing)
    run = actions.add_parser("run", help="run the named experiments")
    run.add_argument("names", nargs="+", metavar="NAME", help="experiment names (see list)")
    _common(run)
    _common(actions.add_parser("all", help="run every experiment"))


def _command_line(args: argparse.Namespace, plants: tuple[str, ...]) -> str:
    """The command as a user would type it (quoted in the report)."""
    words = ["pronk", "experiments", args.action, *(args.names if args.action == "run" else [])]
    words += [f"--plant={plant}" for plant in (args.plant and plants) or ()]
    words += ["--input-set", args.input_set] if args.input_set is not None else []
    words += ["--out", str(args.out)] + (["--quick"] if args.quick else [])
    return shlex.join(words)


def run(args: argparse.Namespace) -> int:
    # The experiments (scipy, numba, matplotlib) load only when this verb runs.
    from pronk_ros.analysis.results import EXPERIMENTS, experiment_names
    from pronk_ros.analysis.suite import run_suite
    from pronk_ros.core.experiments import ExperimentSettings

    if args.action == "list":
        width = max(len(name) for name in EXPERIMENTS)
        for name, description in EXPERIMENTS.items():
            print(f"{name:<{width}}  {description}")
        return 0
    try:
        names = experiment_names(args.names if args.action == "run" else EXPERIMENTS)
        if args.workers < 1:
            raise InvalidParameterError(f"--workers must be >= 1, got {args.workers}")
    except InvalidParameterError as exc:
        raise UsageError(str(exc)) from None
    plants = tuple(dict.fromkeys(args.plant or PLANTS))
    command = _command_line(args, plants)
    progress = not args.no_progress and sys.stderr.isatty()
    sizes = ExperimentSettings.quick() if args.quick else ExperimentSettings()
    settings = replace(sizes, input_set=args.input_set)
    start = time.perf_counter()
    if args.workers > 1:
        with ProcessPoolExecutor(max_workers=args.workers) as executor:
            suite = run_suite(names, args.out, plants=plants, settings=settings,
                              quick=args.quick, executor=executor, progress=progress,
                              command=command)
    else:
        suite = run_suite(names, args.out, plants=plants, settings=settings,
                          quick=args.quick, progress=progress, command=command)
    elapsed = time.perf_counter() - start
    for plant, results in suite.plants.items():
        for name in names:
            print(f"{plant:<8} {name:<17} {results.figures[name]}  {results.files[name]}")
    print(f"report: {suite.report}")
    print(f"{len(names)} experiments on {', '.join(plants)} in {elapsed:.1f} s "
          f"({args.workers} worker{'s' if args.workers > 1 else ''})")
    return 0
