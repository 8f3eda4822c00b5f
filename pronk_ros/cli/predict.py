"""Predict the next apex with the approximate analytic map (same arguments as `pronk stride`).

The map's model parameters are the robot's (the SLIP template; for --plant slimpod its virtual
leg) unless --map-stiffness, --map-damping or --map-mass override them (a miscalibrated map);
--bias-height and --bias-speed add a constant to the prediction. --variant picks the closed
form (v3 default, v1 source-faithful, v0 without gravity correction). A predicted fall is a
result (exit 0). Bad arguments give a one-line error and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import sys

from pronk_ros.cli.arguments import finite_float
from pronk_ros.cli.stride import (
    APEX_FIELDS,
    add_json_argument,
    add_stride_arguments,
    one_line_errors,
    stride_inputs,
)
from pronk_ros.core.approximate_map import VARIANTS, ApproximateMap
from pronk_ros.core.errors import PronkError
from pronk_ros.core.parameters import SlimpodParams, SlipParams


def add_map_arguments(parser: argparse.ArgumentParser, *, overrides: bool = True) -> None:
    """--variant, the output bias and (with ``overrides``) the map-parameter overrides."""
    group = parser.add_argument_group("approximate map")
    group.add_argument("--variant", choices=sorted(VARIANTS), default="v3",
                       help="closed-form variant (default v3)")
    if overrides:
        group.add_argument("--map-stiffness", type=finite_float, metavar="K",
                           help="the map's leg stiffness k_hat [N/m] (default: the robot's)")
        group.add_argument("--map-damping", type=finite_float, metavar="B",
                           help="the map's leg damping b_hat [N s/m] (default: the robot's)")
        group.add_argument("--map-mass", type=finite_float, metavar="M",
                           help="the map's body mass m_hat [kg] (default: the robot's)")
    group.add_argument("--bias-height", type=finite_float, default=0.0, metavar="M",
                       help="constant added to the predicted apex height [m] (default 0)")
    group.add_argument("--bias-speed", type=finite_float, default=0.0, metavar="V",
                       help="constant added to the predicted apex speed [m/s] (default 0)")


def approximate_map(args: argparse.Namespace, robot: SlipParams) -> ApproximateMap:
    """The map of the parsed arguments for the given robot template; raises PronkError."""
    changes = {"stiffness": getattr(args, "map_stiffness", None),
               "damping": getattr(args, "map_damping", None),
               "mass": getattr(args, "map_mass", None)}
    params = robot.with_changes(**{k: v for k, v in changes.items() if v is not None})
    return ApproximateMap(params, args.variant, args.bias_height, args.bias_speed)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    one_line_errors(parser)
    add_stride_arguments(parser)
    add_map_arguments(parser)
    add_json_argument(parser, APEX_FIELDS)


def run(args: argparse.Namespace) -> int:
    try:
        apex, command, params = stride_inputs(args)
        if command.torque != 0.0:
            raise PronkError("the approximate map models the passive SLIP: --torque must be 0")
        robot = params.template() if isinstance(params, SlimpodParams) else params
        prediction = approximate_map(args, robot).predict(apex, command)
    except PronkError as exc:
        print(f"pronk predict: error: {exc}", file=sys.stderr)
        return 2
    nxt = prediction.next_apex
    if args.json:
        fields = ("height", "speed", "pitch", "pitch_rate")
        record: dict[str, object] = {name: None if nxt is None else getattr(nxt, name)
                                     for name in fields}
        record["failure"] = None if prediction.failure is None else prediction.failure.value
        print(json.dumps(record))
    elif nxt is None:
        assert prediction.failure is not None
        print(f"predicted failure ({args.variant}): {prediction.failure.value}")
    else:
        print(f"predicted next apex ({args.variant}): height {nxt.height:.6f} m, "
              f"speed {nxt.speed:.6f} m/s")
    return 0
