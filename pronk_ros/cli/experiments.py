"""Reproduce the paper's experiments: figures, JSON results and a Markdown report.

  pronk experiments list
  pronk experiments run NAME... [--plant slimpod|slip] [--input-set radial|torque|traction]
                        [--contact honest|bilateral] [--out DIR]
                        [--quick] [--engine serial|processes|dask] [--workers N]
                        [--scheduler tcp://HOST:PORT] [--dashboard]
  pronk experiments all [same options]

Every experiment runs on both plants unless --plant picks one (repeatable; the Slimpod's
torque_limit and friction studies run on the Slimpod only). Output: DIR/<plant>/<experiment>.png
and .json (the studies: .png and a NetCDF sweep file .nc), and DIR/report.md. Sweeps use all
cores (a process pool; --engine dask for a local Dask cluster, --scheduler for an existing one);
results do not depend on the engine or the number of workers. An interrupted run (Ctrl-C) keeps
its finished chunks in DIR/.sweeps/: the same command resumes from them. Unknown names exit
with code 2. At the end it prints where the time went: each sweep's wall time and the CPU time of
its tasks, and the CPU time of this process and of the workers.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from dataclasses import replace
from pathlib import Path

from pronk_ros.cli.arguments import UsageError, one_line_errors
from pronk_ros.cli.sweep_options import add_engine_arguments, engine_options
from pronk_ros.core.deadbeat import INPUT_SETS
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.scenario import PLANTS
from pronk_ros.core.slimpod import CONTACT_MODELS


def _common(parser: argparse.ArgumentParser) -> None:
    one_line_errors(parser)
    parser.add_argument("--plant", action="append", choices=PLANTS, default=None,
                        help="plant to run on (repeatable; default: slimpod and slip)")
    parser.add_argument("--input-set", choices=INPUT_SETS, default=None,
                        help="gait-level inputs of every plant: the paper's (theta_td, r_td, "
                             "r_lo), SLIP-T's (theta_td, constant hip torque) or the traction "
                             "SLIP-T (theta_td, hip torque following the leg force) (default: "
                             "each plant's, traction on the Slimpod, radial on SLIP)")
    parser.add_argument("--contact", choices=tuple(CONTACT_MODELS), default=None,
                        help="the Slimpod's contact: honest (unilateral legs, friction cones; "
                             "the scenarios' default) or the bilateral ablation")
    parser.add_argument("--out", type=Path, default=Path("results"),
                        help="output directory (default results/)")
    parser.add_argument("--quick", action="store_true",
                        help="reduced grids and strides (about a tenth of the work)")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress (a bar with the ETA on a terminal, else a line at "
                             "every tenth of a sweep)")
    add_engine_arguments(parser)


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
    words += ["--contact", args.contact] if args.contact is not None else []
    words += ["--out", str(args.out)] + (["--quick"] if args.quick else [])
    return shlex.join(words)


def run(args: argparse.Namespace) -> int:
    # The experiments (scipy, numba, matplotlib) load only when this verb runs.
    from pronk_ros.analysis.results import EXPERIMENTS, experiment_names
    from pronk_ros.analysis.suite import CHECKPOINTS, run_suite
    from pronk_ros.core.experiments import ExperimentSettings
    from pronk_ros.sweep.engine import open_engine

    if args.action == "list":
        width = max(len(name) for name in EXPERIMENTS)
        for name, description in EXPERIMENTS.items():
            print(f"{name:<{width}}  {description}")
        return 0
    try:
        names = experiment_names(args.names if args.action == "run" else EXPERIMENTS)
        options = engine_options(args)
    except InvalidParameterError as exc:
        raise UsageError(str(exc)) from None
    plants = tuple(dict.fromkeys(args.plant or PLANTS))
    command = _command_line(args, plants)
    progress = not args.no_progress
    sizes = ExperimentSettings.quick() if args.quick else ExperimentSettings()
    settings = replace(sizes, input_set=args.input_set, contact=args.contact)
    start, cpu_start = time.perf_counter(), os.times()
    try:
        with open_engine(options, progress=progress) as engine:
            suite = run_suite(names, args.out, plants=plants, settings=settings,
                              quick=args.quick, engine=engine, command=command)
    except KeyboardInterrupt:
        print(f"pronk experiments: interrupted; finished chunks are kept in "
              f"{args.out / CHECKPOINTS}: the same command resumes from them", file=sys.stderr)
        raise  # exit code 130, from cli.main
    elapsed, cpu = time.perf_counter() - start, os.times()
    for plant, results in suite.plants.items():
        for name in names:
            if name in results.files:  # the Slimpod's studies do not run on SLIP
                print(f"{plant:<8} {name:<18} {results.figures[name]}  {results.files[name]}")
    print(f"report: {suite.report}")
    for summary in engine.summaries:
        if summary.resumed or summary.rerun_chunks:
            print(summary.line())
    for summary in (s for s in engine.summaries if s.tasks):
        print(f"time: {summary.description}: {summary.seconds:.1f} s wall, "
              f"{summary.cpu_seconds:.1f} s CPU")
    # 0.0 first: a difference of two equal float sums can be -0.0 (max keeps its first of equals)
    own = max(0.0, cpu.user + cpu.system - cpu_start.user - cpu_start.system)
    workers = max(0.0, cpu.children_user + cpu.children_system
                  - cpu_start.children_user - cpu_start.children_system)
    print(f"time: CPU {own:.1f} s in this process, {workers:.1f} s in the local workers, "
          f"{sum(s.cpu_seconds for s in engine.summaries):.1f} s of it the sweeps' tasks")
    tasks = sum(s.tasks for s in engine.summaries)
    chunks = sum(s.chunks for s in engine.summaries)
    rerun = engine.rerun_chunks()
    print(f"sweeps: {tasks} tasks in {chunks} chunks"
          + (f", {rerun} chunks re-run after a worker died" if rerun else ""))
    print(f"{len(names)} experiments on {', '.join(plants)} in {elapsed:.1f} s "
          f"({engine.workers} worker{'s' if engine.workers > 1 else ''}) on {engine.engine}")
    return 0
