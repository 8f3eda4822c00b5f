"""The model arguments of the stride-level verbs (stride, predict, deadbeat, region).

An apex and a command, the nominal robot of a stiffness reading with overrides, the approximate
map, and --json; with the functions that turn the parsed values into core objects.
"""

from __future__ import annotations

import argparse

from pronk_ros.cli.arguments import finite_float
from pronk_ros.core.approximate_map import VARIANTS, ApproximateMap
from pronk_ros.core.parameters import SlimpodParams, SlipParams, nominal_slimpod, nominal_slip
from pronk_ros.core.states import TORQUE_LAWS, Apex, Command

PLANTS = ("slip", "slimpod")
APEX_FIELDS = '{"height", "speed", "pitch", "pitch_rate", "failure"}'


def add_stride_arguments(parser: argparse.ArgumentParser) -> None:
    """The apex, command and robot arguments shared by the stride-level verbs."""
    parser.add_argument("--plant", choices=PLANTS, default="slip",
                        help="damped SLIP / SLIP-T template, or the Slimpod anchor "
                             "(default slip)")
    state = parser.add_argument_group("apex state and command")
    add_apex_arguments(state)
    state.add_argument("--angle", type=finite_float, required=True, metavar="THETA_RAD",
                       help="touchdown angle theta_td from vertical, toe ahead positive [rad]")
    state.add_argument("--r-td", type=finite_float, required=True, metavar="M",
                       help="leg length at touchdown [m]")
    state.add_argument("--r-lo", type=finite_float, required=True, metavar="M",
                       help="leg length at lift-off [m]")
    state.add_argument("--torque", type=finite_float, default=0.0, metavar="NM",
                       help="SLIP-T stance hip torque, forward positive [N m] (default 0)")
    state.add_argument("--torque-law", choices=TORQUE_LAWS, default="constant",
                       help="constant: the torque is held through the stance; proportional: "
                            "it is the torque at a radial leg force of m g (the traction "
                            "input set; default constant)")
    add_robot_arguments(
        parser, "For --plant slip, stiffness and damping are the template (virtual) leg's k and "
        "b; for --plant slimpod they are each planar leg's k_i and b_i.",
        reading="k_i = 4000 N/m per planar leg, template k = 12000 N/m", leg="leg")


def add_apex_arguments(group: argparse._ArgumentGroup, prefix: str = "",
                       apex: str = "apex") -> None:
    """``--{prefix}height`` and ``--{prefix}speed``: an apex state (``apex`` names which)."""
    group.add_argument(f"--{prefix}height", type=finite_float, required=True, metavar="H",
                       help=f"{apex} height z [m], > 0")
    group.add_argument(f"--{prefix}speed", type=finite_float, required=True, metavar="V",
                       help=f"{apex} forward speed y_dot [m/s]")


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


def add_json_argument(parser: argparse.ArgumentParser, fields: str) -> None:
    """``--json``: print one JSON object with ``fields`` instead of text."""
    parser.add_argument("--json", action="store_true", help=f"print one JSON object {fields}")


def stride_inputs(args: argparse.Namespace) -> tuple[Apex, Command, SlipParams | SlimpodParams]:
    """The validated apex, command and plant parameters; raises PronkError on bad values."""
    apex = Apex(height=args.height, speed=args.speed).require_sane()
    command = Command(angle=args.angle, r_td=args.r_td, r_lo=args.r_lo, torque=args.torque,
                      torque_law=args.torque_law).require_sane()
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


def robot_params(args: argparse.Namespace) -> SlipParams:
    """The template of the parsed robot arguments; raises PronkError on bad values."""
    changes = {"stiffness": args.stiffness, "damping": args.damping, "mass": args.mass,
               "rest_length": args.rest_length, "gravity": args.gravity}
    return nominal_slip(args.reading).with_changes(
        **{k: v for k, v in changes.items() if v is not None})


def approximate_map(args: argparse.Namespace, robot: SlipParams) -> ApproximateMap:
    """The map of the parsed arguments for the given robot template; raises PronkError."""
    changes = {"stiffness": getattr(args, "map_stiffness", None),
               "damping": getattr(args, "map_damping", None),
               "mass": getattr(args, "map_mass", None)}
    params = robot.with_changes(**{k: v for k, v in changes.items() if v is not None})
    return ApproximateMap(params, args.variant, args.bias_height, args.bias_speed,
                          getattr(args, "torque_law", "constant"))
