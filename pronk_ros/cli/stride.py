"""Integrate one apex-to-apex stride of a plant (SLIP or Slimpod) and print the next apex.

All values are SI (m, m/s, rad, N m, N/m, N s/m, kg, m/s^2) on the nominal robot of the chosen
stiffness reading, with optional overrides. A fall is a result, not an error: it is printed
(exit code 0). Bad arguments give a one-line error and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Callable
from dataclasses import replace
from typing import NoReturn

from pronk_ros.cli.arguments import finite_float
from pronk_ros.core.errors import PronkError
from pronk_ros.core.parameters import SlimpodParams, SlipParams, nominal_slimpod, nominal_slip
from pronk_ros.core.slimpod import CONTACT_MODELS, SlimpodOptions
from pronk_ros.core.slimpod import simulate_stride as simulate_slimpod_stride
from pronk_ros.core.states import Apex, Command, StrideResult

PLANTS = ("slip", "slimpod")
APEX_FIELDS = '{"height", "speed", "pitch", "pitch_rate", "failure"}'
STRIDE_FIELDS = ('{"height", "speed", "pitch", "pitch_rate", "failure"} and, for the Slimpod, '
                 '"contact" (per leg, front to rear: min_normal_force [N], max_friction_ratio, '
                 'peak_hip_torque [N m]) with its "friction" and "torque_limit"')


def one_line_errors(parser: argparse.ArgumentParser) -> None:
    """Report usage errors in one line (no usage block), exit code 2."""
    def error(message: str) -> NoReturn:
        parser.exit(2, f"{parser.prog}: error: {message}\n")
    parser.error = error  # type: ignore[method-assign]


def add_stride_arguments(parser: argparse.ArgumentParser) -> None:
    """The apex, command and robot arguments shared by the stride-level verbs."""
    parser.add_argument("--plant", choices=PLANTS, default="slip",
                        help="damped SLIP / SLIP-T template, or the Slimpod anchor "
                             "(default slip)")
    state = parser.add_argument_group("apex state and command")
    state.add_argument("--height", type=finite_float, required=True, metavar="H",
                       help="apex height z [m], > 0")
    state.add_argument("--speed", type=finite_float, required=True, metavar="V",
                       help="apex forward speed y_dot [m/s]")
    state.add_argument("--angle", type=finite_float, required=True, metavar="THETA_RAD",
                       help="touchdown angle theta_td from vertical, toe ahead positive [rad]")
    state.add_argument("--r-td", type=finite_float, required=True, metavar="M",
                       help="leg length at touchdown [m]")
    state.add_argument("--r-lo", type=finite_float, required=True, metavar="M",
                       help="leg length at lift-off [m]")
    state.add_argument("--torque", type=finite_float, default=0.0, metavar="NM",
                       help="constant SLIP-T stance hip torque, forward positive [N m] "
                            "(default 0)")
    add_robot_arguments(
        parser, "For --plant slip, stiffness and damping are the template (virtual) leg's k and "
        "b; for --plant slimpod they are each planar leg's k_i and b_i.",
        reading="k_i = 4000 N/m per planar leg, template k = 12000 N/m", leg="leg")


def add_robot_arguments(parser: argparse.ArgumentParser, description: str | None = None, *,
                        reading: str = "template k = 12000 N/m, b = 72 N s/m",
                        leg: str = "template leg") -> None:
    """The model robot: a stiffness reading of the nominal robot and overrides of it."""
    robot = parser.add_argument_group("robot (nominal seed Table 1 robot unless overridden)",
                                      description)
    robot.add_argument("--reading", choices=("P6", "P3"), default="P6",
                       help=f"stiffness reading of the nominal robot (default P6: {reading})")
    robot.add_argument("--stiffness", type=finite_float, metavar="K",
                       help=f"{leg} stiffness [N/m]")
    robot.add_argument("--damping", type=finite_float, metavar="B",
                       help=f"{leg} damping [N s/m]")
    robot.add_argument("--mass", type=finite_float, metavar="M", help="body mass [kg]")
    robot.add_argument("--rest-length", type=finite_float, metavar="L",
                       help="rest leg length l0 [m]")
    robot.add_argument("--gravity", type=finite_float, metavar="G",
                       help="gravitational acceleration [m/s^2]")


def add_json_argument(parser: argparse.ArgumentParser, fields: str) -> None:
    """``--json``: print one JSON object with ``fields`` instead of text."""
    parser.add_argument("--json", action="store_true", help=f"print one JSON object {fields}")


def stride_inputs(args: argparse.Namespace) -> tuple[Apex, Command, SlipParams | SlimpodParams]:
    """The validated apex, command and plant parameters; raises PronkError on bad values."""
    apex = Apex(height=args.height, speed=args.speed)
    command = Command(angle=args.angle, r_td=args.r_td, r_lo=args.r_lo, torque=args.torque)
    common = {"mass": args.mass, "rest_length": args.rest_length, "gravity": args.gravity}
    params: SlipParams | SlimpodParams
    if args.plant == "slip":
        changes = {**common, "stiffness": args.stiffness, "damping": args.damping}
        params = nominal_slip(args.reading)
    else:
        changes = {**common, "leg_stiffness": args.stiffness, "leg_damping": args.damping}
        params = nominal_slimpod(args.reading)
    params = params.with_changes(**{k: v for k, v in changes.items() if v is not None})
    return apex, command, params


def plant_stride(plant: str) -> Callable[[Apex, Command, SlipParams | SlimpodParams],
                                         StrideResult]:
    """The `simulate_stride(apex, command, params)` of the named plant."""
    name = f"pronk_ros.core.{plant}"
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name:
            raise
        raise PronkError(f"the {plant} plant is not available ({name} is missing)") from None
    return module.simulate_stride  # type: ignore[no-any-return]


def add_contact_arguments(parser: argparse.ArgumentParser) -> None:
    """The Slimpod's contact model and hip motor limit."""
    contact = parser.add_argument_group("Slimpod contact (--plant slimpod)")
    contact.add_argument("--contact", choices=tuple(CONTACT_MODELS), default="honest",
                         help="honest: unilateral legs and Coulomb friction cones (default); "
                              "bilateral: the ablation whose legs may pull and never slip")
    contact.add_argument("--friction", type=finite_float, metavar="MU",
                         help="friction coefficient of the honest contact (default "
                              f"{CONTACT_MODELS['honest'].friction})")
    contact.add_argument("--torque-limit", type=finite_float, metavar="NM",
                         help="hip motor torque limit per planar leg [N m] (default "
                              f"{SlimpodParams().torque_limit:g})")


def slimpod_options(args: argparse.Namespace) -> SlimpodOptions:
    """The contact model the arguments select; raises PronkError on a bad coefficient."""
    options = CONTACT_MODELS[args.contact]
    if args.friction is None:
        return options
    if args.contact != "honest":
        raise PronkError("--friction needs the honest contact")
    return replace(options, friction=args.friction)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    one_line_errors(parser)
    add_stride_arguments(parser)
    add_contact_arguments(parser)
    add_json_argument(parser, STRIDE_FIELDS)


def contact_record(result: StrideResult, params: SlimpodParams,
                   options: SlimpodOptions) -> dict[str, object]:
    """The JSON fields of the Slimpod's contact: per-leg extremes and the limits they obey."""
    legs = [{"touched": leg.touched, "min_normal_force": leg.min_normal_force,
             "max_friction_ratio": leg.max_friction_ratio,
             "peak_hip_torque": leg.peak_hip_torque} for leg in result.contact]
    return {"contact": legs, "friction": options.friction, "torque_limit": params.torque_limit}


def run(args: argparse.Namespace) -> int:
    try:
        apex, command, params = stride_inputs(args)
        if args.torque_limit is not None:
            if not isinstance(params, SlimpodParams):
                raise PronkError("--torque-limit needs --plant slimpod")
            params = params.with_changes(torque_limit=args.torque_limit)
        options = slimpod_options(args)
    except PronkError as exc:
        print(f"pronk stride: error: {exc}", file=sys.stderr)
        return 2
    if isinstance(params, SlimpodParams):
        result = simulate_slimpod_stride(apex, command, params, options=options)
    else:
        result = plant_stride(args.plant)(apex, command, params)
    nxt = result.next_apex
    if args.json:
        fields = ("height", "speed", "pitch", "pitch_rate")
        record: dict[str, object] = {name: None if nxt is None else getattr(nxt, name)
                                     for name in fields}
        record["failure"] = None if result.failure is None else result.failure.value
        if isinstance(params, SlimpodParams):
            record.update(contact_record(result, params, options))
        print(json.dumps(record))
        return 0
    events = ", ".join(f"{event.kind} {event.time:.6f} s" for event in result.events)
    if nxt is None:
        assert result.failure is not None
        print(f"failure: {result.failure.value}")
    else:
        print(f"next apex: height {nxt.height:.6f} m, speed {nxt.speed:.6f} m/s, "
              f"pitch {nxt.pitch:.6f} rad, pitch rate {nxt.pitch_rate:.6f} rad/s, "
              f"position {nxt.position:.6f} m")
    print(f"events: {events}")
    return 0

