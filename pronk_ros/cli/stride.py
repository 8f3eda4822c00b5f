"""Integrate one apex-to-apex stride of a plant (SLIP or Slimpod) and print the next apex.

All values are SI (m, m/s, rad, N m, N/m, N s/m, kg, m/s^2) on the nominal robot of the chosen
stiffness reading, with optional overrides. A fall is a result, not an error: it is printed
(exit code 0). Bad arguments give a one-line error and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import json
from collections.abc import Callable
from dataclasses import replace

from pronk_ros.cli.arguments import UsageError, finite_float, one_line_errors
from pronk_ros.cli.model_arguments import add_json_argument, add_stride_arguments, stride_inputs
from pronk_ros.core.errors import PronkError
from pronk_ros.core.parameters import SlimpodParams, SlipParams
from pronk_ros.core.slimpod import CONTACT_MODELS, SlimpodOptions
from pronk_ros.core.slimpod import simulate_stride as simulate_slimpod_stride
from pronk_ros.core.states import Apex, Command, StrideResult

STRIDE_FIELDS = ('{"height", "speed", "pitch", "pitch_rate", "failure"} and, for the Slimpod, '
                 '"contact" (per leg, front to rear: min_normal_force [N], max_friction_ratio, '
                 'peak_hip_torque [N m]) with its "friction" and "torque_limit"')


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
        raise UsageError(str(exc)) from None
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

