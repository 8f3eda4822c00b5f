"""Where the two-parameter law helps and where it does not (ours, beyond the paper).

Compares, in process, the non-adaptive loop, the paper's one-parameter law (``"mit"``) and our
two-parameter law (``"mit2"``: k_hat and the map's output bias) on the paper's scenarios, and
counts the Table 2 targets whose adaptive loop is locally stable for each law. The tables of
docs/two_parameter_adaptation.md are its output::

    python -m pronk_ros.analysis.two_parameter [--input-set traction|torque|radial]
        [--contact honest|bilateral] [--grid 7] [--bindings]

(default: the scenarios' traction inputs, then the radial ablation, on the scenarios' honest
contact). ``--bindings`` also runs the Table 2 grid analysis of ``pronk experiments run eigval``
(`core.experiments.fixed_point_grid`, seeded from an adaptive run) with each law and counts the
constraint whose lifting stabilises each target it does not hold.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from pronk_ros.core.closed_loop import run_closed_loop, weighted_error
from pronk_ros.core.controllable_region import TABLE2_HEIGHTS, TABLE2_SPEEDS
from pronk_ros.core.deadbeat import INPUT_SETS
from pronk_ros.core.errors import PronkError
from pronk_ros.core.experiments import PAPER_SCENARIOS, ExperimentSettings, fixed_point_grid
from pronk_ros.core.scenario import Scenario, load_scenario
from pronk_ros.core.slimpod import CONTACT_MODELS
from pronk_ros.core.stability import ClosedLoopMap, closed_loop_stability

#: The loops compared: no adaptation, then the adapter laws.
LOOPS = ("none", "mit", "mit2")


@dataclass(frozen=True)
class LoopOutcome:
    """One run: its final weighted error [-] (NaN if it fell), k_hat / k, beta_hat, failure."""

    error: float
    stiffness_ratio: float
    output_bias: float
    failure: str


def with_loop(scenario: Scenario, loop: str) -> Scenario:
    """The scenario run without adaptation (``"none"``) or with the adapter law ``loop``."""
    if loop == "none":
        return scenario.with_changes(adaptive=False)
    return scenario.with_changes(adaptive=True, adapter=replace(scenario.adapter, law=loop))


def outcome(scenario: Scenario, strides: int) -> LoopOutcome:
    """Run ``strides`` strides and summarise the last apex and estimate."""
    run = run_closed_loop(scenario, strides=strides)
    last = run.records[-1]
    k, beta = last.stiffness, last.output_bias
    if last.update is not None:
        k, beta = last.update.stiffness, last.update.output_bias
    error = math.nan if run.failure else weighted_error(run.apexes[-1], scenario.target)
    true = scenario.slimpod_params(last.stride).template().stiffness
    return LoopOutcome(error, k / true, beta, run.failure.value if run.failure else "")


def scenario_table(input_set: str, strides: Sequence[int], contact: str | None = None
                   ) -> list[str]:
    """Markdown rows: per paper scenario, each loop's error after each stride count (on the
    scenarios' contact unless ``contact`` is given)."""
    header = "| scenario | " + " | ".join(f"{loop} @ {n}" for n in strides for loop in LOOPS)
    rows = [header + " | k_hat/k, beta_hat (mit2) |",
            "|---" * (1 + len(strides) * len(LOOPS)) + "|---|"]
    for label, name in PAPER_SCENARIOS.items():
        base = load_scenario(name).with_changes(input_set=input_set)
        if contact is not None:
            base = base.with_changes(contact=contact)
        cells, last = [], None
        for n in strides:
            for loop in LOOPS:
                last = outcome(with_loop(base, loop), n)
                cells.append(f"{100 * last.error:.2f} %" if not last.failure
                             else f"falls ({last.failure})")
        assert last is not None
        rows.append(f"| {label} | " + " | ".join(cells)
                    + f" | {last.stiffness_ratio:.3f}, {last.output_bias:+.4f} |")
    return rows


def stability_count(input_set: str, law: str, grid: int = 7, gain: float = 0.5,
                    contact: str | None = None) -> tuple[int, int, list[float]]:
    """(targets with |lambda|_max < 1, targets with a fixed point, every |lambda|_max or NaN)
    of the adaptive loop with ``law`` at ``gain`` over the grid x grid Table 2 targets."""
    base = with_loop(load_scenario("nominal").with_changes(input_set=input_set), law)
    base = base.with_changes(adapter=replace(base.adapter, gain=gain))
    if contact is not None:
        base = base.with_changes(contact=contact)
    radii = []
    for z in np.linspace(*TABLE2_HEIGHTS, grid):
        for v in np.linspace(*TABLE2_SPEEDS, grid):
            scenario = base.with_changes(target_height=float(z), target_speed=float(v))
            try:
                radii.append(closed_loop_stability(ClosedLoopMap(scenario)).spectral_radius)
            except PronkError:
                radii.append(math.nan)
    found = [r for r in radii if not math.isnan(r)]
    return sum(r < 1.0 for r in found), len(found), radii


def binding_counts(input_set: str, law: str, grid: int = 7, contact: str | None = None
                   ) -> tuple[int, int, Counter[str]]:
    """(targets with |lambda|_max < 1, targets with a fixed point, how often each constraint
    binds at the others) of the adaptive loop with ``law`` over the Table 2 grid, as
    `fixed_point_grid` finds them (its default gain, 0.5)."""
    base = with_loop(load_scenario("nominal").with_changes(input_set=input_set), law)
    if contact is not None:
        base = base.with_changes(contact=contact)
    settings = ExperimentSettings(grid=(grid, grid), grid_gains=(ExperimentSettings.gain,))
    found = fixed_point_grid(base, settings=settings)
    stable = found.radius < 1.0
    bindings = Counter(found.binding(i, j) for (i, j), held in np.ndenumerate(stable)
                       if not held)
    return int(stable.sum()), int(np.isfinite(found.radius).sum()), bindings


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pronk_ros.analysis.two_parameter",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--input-set", choices=INPUT_SETS, action="append")
    parser.add_argument("--contact", choices=tuple(CONTACT_MODELS), default=None,
                        help="contact model of every run (default: the scenarios')")
    parser.add_argument("--strides", type=int, nargs="+", default=[60, 300])
    parser.add_argument("--grid", type=int, default=7, help="Table 2 targets per axis")
    parser.add_argument("--no-scenarios", action="store_true")
    parser.add_argument("--no-stability", action="store_true")
    parser.add_argument("--bindings", action="store_true",
                        help="also count the binding constraints over the grid")
    args = parser.parse_args(argv)
    for input_set in args.input_set or [Scenario.input_set, "radial"]:  # default, ablation
        if not args.no_scenarios:
            print(f"\nScenarios, {input_set} inputs (final weighted error):")
            for row in scenario_table(input_set, args.strides, args.contact):
                print(row, flush=True)
        if not args.no_stability:
            for law in LOOPS[1:]:
                stable, found, radii = stability_count(input_set, law, args.grid,
                                                       contact=args.contact)
                finite = [r for r in radii if not math.isnan(r)]
                print(f"{input_set} {law}: {stable} of {len(radii)} targets stable at gamma 0.5 "
                      f"({found} with a fixed point; |lambda|max {min(finite):.3f}-"
                      f"{max(finite):.3f})", flush=True)
                if args.bindings:
                    held, found, bindings = binding_counts(input_set, law, args.grid,
                                                           args.contact)
                    counts = ", ".join(f"{name} at {n}" for name, n in sorted(bindings.items()))
                    print(f"{input_set} {law}, seeded from a run: {held} stable, {found} with "
                          f"a fixed point; binding elsewhere: {counts or 'none'}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
