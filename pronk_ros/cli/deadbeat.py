"""Dead-beat command: the bounded u = (theta_td, r_td, r_lo) that the map says lands on a target.

Solves f_hat(X_n, u) = X* for the measured apex X_n = (--height, --speed) and the target
X* = (--target-height, --target-speed) with the approximate map of the nominal robot (seed
Table 1, stiffness reading P6 unless --reading P3; --stiffness etc. override the model). Default
mode pins r_lo = l0; --mode regularised frees it. An unreachable target is a result: the best
bounded command, "feasible": false (exit 0). Bad arguments give a one-line error, exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math

from pronk_ros.cli.arguments import UsageError, one_line_errors
from pronk_ros.cli.model_arguments import (
    add_apex_arguments,
    add_json_argument,
    add_map_arguments,
    add_robot_arguments,
    approximate_map,
    robot_params,
)
from pronk_ros.core.deadbeat import MODES, CommandBounds, deadbeat_command
from pronk_ros.core.errors import PronkError
from pronk_ros.core.states import Apex


def add_arguments(parser: argparse.ArgumentParser) -> None:
    one_line_errors(parser)
    state = parser.add_argument_group("measured apex and target apex")
    add_apex_arguments(state, apex="measured apex")
    add_apex_arguments(state, "target-", apex="target apex")
    add_robot_arguments(parser)
    add_map_arguments(parser, overrides=False)
    parser.add_argument("--mode", choices=MODES, default="pinned",
                        help="pin r_lo = l0 (default) or solve all three inputs, regularised")
    add_json_argument(parser, '{"angle", "r_td", "r_lo", "feasible", "residual", '
                              '"predicted_height", "predicted_speed", "failure"}')


def run(args: argparse.Namespace) -> int:
    try:
        robot = robot_params(args)
        fmap = approximate_map(args, robot)
        apex = Apex(height=args.height, speed=args.speed).require_sane()
        target = Apex(height=args.target_height, speed=args.target_speed).require_sane()
        solution = deadbeat_command(apex, target, fmap, mode=args.mode,
                                    bounds=CommandBounds.for_leg(robot.rest_length))
    except PronkError as exc:
        raise UsageError(str(exc)) from None
    c, nxt = solution.command, solution.predicted_apex
    if args.json:
        print(json.dumps({
            "angle": c.angle, "r_td": c.r_td, "r_lo": c.r_lo, "feasible": solution.feasible,
            "residual": solution.residual if math.isfinite(solution.residual) else None,
            "predicted_height": None if nxt is None else nxt.height,
            "predicted_speed": None if nxt is None else nxt.speed,
            "failure": None if solution.failure is None else solution.failure.value}))
        return 0
    l0 = robot.rest_length
    print(f"command: angle {c.angle:.6f} rad ({math.degrees(c.angle):.3f} deg), "
          f"r_td {c.r_td:.6f} m ({c.r_td / l0:.4f} l0), "
          f"r_lo {c.r_lo:.6f} m ({c.r_lo / l0:.4f} l0)")
    if nxt is None:
        assert solution.failure is not None
        print(f"no bounded command completes a stride ({solution.failure.value})")
        return 0
    verdict = "dead-beat" if solution.feasible else "NOT dead-beat: target unreachable in bounds"
    print(f"predicted next apex ({args.variant}): height {nxt.height:.6f} m, speed "
          f"{nxt.speed:.6f} m/s; residual {solution.residual:.3g} ({verdict})")
    return 0
