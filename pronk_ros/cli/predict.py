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

from pronk_ros.cli.arguments import UsageError, one_line_errors
from pronk_ros.cli.model_arguments import (
    APEX_FIELDS,
    add_json_argument,
    add_map_arguments,
    add_stride_arguments,
    approximate_map,
    stride_inputs,
)
from pronk_ros.core.errors import PronkError
from pronk_ros.core.parameters import SlimpodParams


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
        raise UsageError(str(exc)) from None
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
