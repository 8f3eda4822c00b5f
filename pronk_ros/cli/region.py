"""Controllable region: the targets a bounded dead-beat command reaches, plotted to a PNG.

For every target X* of a height x speed grid (default 0.12-0.45 m x 0.5-4.5 m/s, the seed's
Table 2 region and well beyond), solve the dead-beat command from X_n = X* with the approximate
map (or, with --oracle, the numerical SLIP plant) of the nominal robot, and plot the touchdown
angle and r_td over the controllable targets. Prints how many targets, and how many of Table
2's, are controllable. Bad arguments give a one-line error and exit code 2.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pronk_ros.cli.arguments import UsageError, one_line_errors
from pronk_ros.cli.model_arguments import (
    add_json_argument,
    add_map_arguments,
    add_robot_arguments,
    approximate_map,
    robot_params,
)
from pronk_ros.core.approximate_map import ReturnMap
from pronk_ros.core.controllable_region import (
    TABLE2_HEIGHTS,
    TABLE2_SPEEDS,
    controllable_region,
)
from pronk_ros.core.deadbeat import CommandBounds, plant_return_map
from pronk_ros.core.errors import PronkError


def _grid(text: list[str]) -> np.ndarray:
    """LO HI N -> N evenly spaced values; raises PronkError or ValueError on bad text."""
    lo, hi, count = float(text[0]), float(text[1]), int(text[2])
    if count < 2 or not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise PronkError(f"a grid needs finite LO < HI and N >= 2, got {' '.join(text)}")
    return np.linspace(lo, hi, count)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    one_line_errors(parser)
    parser.add_argument("--heights", nargs=3, default=["0.12", "0.45", "34"],
                        metavar=("LO", "HI", "N"),
                        help="target heights [m] (default 0.12 0.45 34)")
    parser.add_argument("--speeds", nargs=3, default=["0.5", "4.5", "41"],
                        metavar=("LO", "HI", "N"),
                        help="target speeds [m/s] (default 0.5 4.5 41)")
    parser.add_argument("--output", "-o", type=Path, default=Path("controllable_region.png"),
                        help="PNG to write (default controllable_region.png)")
    parser.add_argument("--oracle", action="store_true",
                        help="invert the numerical SLIP plant instead of the approximate map")
    add_robot_arguments(parser)
    add_map_arguments(parser, overrides=False)
    add_json_argument(parser, '{"controllable", "targets", "table2_controllable", '
                              '"table2_targets", "output"}')


def run(args: argparse.Namespace) -> int:
    try:
        heights, speeds = _grid(args.heights), _grid(args.speeds)
        robot = robot_params(args)
        predictor: ReturnMap = (plant_return_map(robot) if args.oracle
                                else approximate_map(args, robot))
    except (PronkError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    region = controllable_region(predictor, heights, speeds,
                                 bounds=CommandBounds.for_leg(robot.rest_length))
    name = "plant (oracle)" if args.oracle else f"map {args.variant}"
    from pronk_ros.analysis.figures import controllable_region_figure

    out = controllable_region_figure(region, args.output, rest_length=robot.rest_length,
                                     title=f"{args.reading} {name}:")
    inside, total = region.count_within(TABLE2_HEIGHTS, TABLE2_SPEEDS)
    if args.json:
        print(json.dumps({"controllable": int(region.feasible.sum()),
                          "targets": int(region.feasible.size), "table2_controllable": inside,
                          "table2_targets": total, "output": str(out)}))
    else:
        print(f"controllable ({name}): {int(region.feasible.sum())}/{region.feasible.size} "
              f"targets; Table 2 region: {inside}/{total}; wrote {out}")
    return 0
