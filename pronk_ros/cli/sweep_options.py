"""The sweep-engine options every sweep verb shares (`sweep.engine`).

  --engine serial|processes|dask   where the sweep's tasks run (default: processes, or serial
                                   with --workers 1, or dask when a scheduler is given)
  --workers N                      local workers (default: all cores)
  --scheduler tcp://HOST:PORT      an existing Dask cluster (default: $DASK_SCHEDULER_ADDRESS)
  --dashboard                      the local Dask cluster's dashboard on 127.0.0.1
"""

from __future__ import annotations

import argparse

from pronk_ros.sweep.engine import ENGINES, SCHEDULER_VARIABLE, EngineOptions


def add_engine_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("sweep engine")
    group.add_argument("--engine", choices=ENGINES, default=None,
                       help="where sweep tasks run: in process, a local process pool, or Dask "
                            "(default: processes; serial with --workers 1; dask with a "
                            "scheduler)")
    group.add_argument("--workers", type=int, default=None,
                       help="local worker processes (default: all cores)")
    group.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                       help=f"run on this Dask cluster (default: ${SCHEDULER_VARIABLE})")
    group.add_argument("--dashboard", action="store_true",
                       help="start the local Dask cluster's dashboard on 127.0.0.1")


def engine_options(args: argparse.Namespace) -> EngineOptions:
    """The engine of the parsed options (InvalidParameterError on a bad combination)."""
    return EngineOptions.from_arguments(args.engine, args.workers, args.scheduler,
                                        args.dashboard)
