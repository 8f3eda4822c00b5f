"""Re-check a recorded run offline: recompute every adapter update and dead-beat solve.

Needs no ROS graph. The map parameters come from the scenario the run was launched with
(recorded in the bag's custom data, or --scenario). Exit 0 when the recording is
self-consistent, 3 when it diverges (the first diverging stride is reported). With --figures,
the run is drawn beside the in-process runner's run of the same scenario in the other mode
(non-adaptive beside an adaptive recording), when the in-process run in the recording's own mode
reproduces it (not so after parameter overrides or real-time deadline misses).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from pronk_ros.cli.arguments import non_negative_float
from pronk_ros.core.errors import PronkError
from pronk_ros.core.scenario import load_scenario

DIVERGED = 3
#: Relative apex difference up to which a recording counts as the scenario's own run.
REFERENCE_TOLERANCE = 1e-6


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="bag directory or .mcap file")
    parser.add_argument("--scenario", help="scenario the run used (default: from the bag)")
    parser.add_argument("--tolerance", type=non_negative_float, default=1e-9,
                        help="relative difference counted as a divergence")
    parser.add_argument("--strides", action="store_true", help="print every stride's row")
    parser.add_argument("--figures", type=Path, metavar="DIR",
                        help="also draw the run's figures (PNG) and its series (CSV) into DIR")


def run(args: argparse.Namespace) -> int:
    from pronk_ros.analysis.recorded_run import SCENARIO_KEY, read_recorded_run, reanalyse

    if args.figures is not None:
        from pronk_ros.bag.protection import refuse_output_in_bag

        refuse_output_in_bag(args.bag, args.figures, directory=True)
    recorded = read_recorded_run(args.bag)
    name = args.scenario or recorded.custom_data.get(SCENARIO_KEY)
    if name is None:
        raise PronkError(f"{args.bag} does not say which scenario it ran; pass --scenario")
    if not recorded.strides:
        raise PronkError(f"{args.bag} holds no pronk_msgs/msg/ApexState messages")
    scenario = load_scenario(name)
    report = reanalyse(recorded, scenario, tolerance=args.tolerance)
    print(f"bag:        {args.bag}")
    print(f"scenario:   {name}")
    print(f"strides:    {len(recorded.strides)} apexes "
          f"({recorded.strides[0].stride}..{recorded.strides[-1].stride})")
    units = {"estimate": "N/m", "used_stiffness": "N/m", "angle": "rad", "r_td": "m",
             "predicted_height": "m", "predicted_speed": "m/s"}
    print("max |recorded - recomputed|:")
    for field, unit in units.items():
        print(f"  {field:<17} {report.max_abs(field):.3e} {unit}")
    if args.strides:
        print("stride " + " ".join(f"{f:>17}" for f in units))
        for check in report.checks:
            cells = (getattr(check, f) for f in units)
            print(f"{check.stride:6d} " + " ".join(
                f"{'-':>17}" if math.isnan(v) else f"{v:17.3e}" for v in cells))
    if args.figures is not None:
        from pronk_ros.analysis.figures import stride_response_figure
        from pronk_ros.analysis.recorded_run import in_process_reference, recorded_series
        from pronk_ros.analysis.series import StrideSeries

        args.figures.mkdir(parents=True, exist_ok=True)
        reference = in_process_reference(recorded, scenario)
        own, mode = ("adaptive", "non-adaptive")[::1 if reference.same.adaptive else -1]
        series = [recorded_series(recorded, scenario, f"{own}, recorded")]
        if reference.difference <= REFERENCE_TOLERANCE:
            series.append(StrideSeries.from_run(reference.other, f"{mode}, in-process runner"))
            print(f"reference:  {mode} in-process run drawn beside the recording (the "
                  f"recording's own mode in process differs by {reference.difference:.1e})")
        else:
            print(f"reference:  none drawn: the in-process run of {name} differs from the "
                  f"recording by {reference.difference:.1e} (overridden parameters or "
                  f"deadline misses?)")
        png = stride_response_figure(series, args.figures / "stride_response.png",
                                     title=f"{scenario.name}: {scenario.description}")
        csv = series[0].write_csv(args.figures / "strides.csv")
        print(f"figures:    {png}\nseries:     {csv}")
    first = report.first_divergence
    if first is None:
        print("consistent: every recorded update and command is reproduced")
        return 0
    print(f"diverges at stride {first}")
    return DIVERGED
