"""The Markdown report of an experiment suite: tables, the paper's claims checked, figures.

Every verdict is computed from the results (no hand-written numbers): a claim is
"reproduced", "partly" or "not reproduced", with the numbers that decide it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from pronk_ros.analysis.results import EXPERIMENTS, PlantResults, SuiteResults
from pronk_ros.analysis.series import StrideSeries
from pronk_ros.core.experiments import (
    LIFTED_FRICTION,
    LIFTS,
    DeviationSweep,
    ExperimentSettings,
    FixedPointGrid,
    RunSummary,
    ScenarioComparison,
)
from pronk_ros.core.scenario import Scenario
from pronk_ros.sweep.datasets import read_dataset
from pronk_ros.sweep.studies import study_summary

REPRODUCED, PARTLY, NOT_REPRODUCED = "reproduced", "partly", "not reproduced"
#: Deviation from which the seed's "large deviations fail to reach a fixed point" is judged.
LARGE_DEVIATION = 0.3
#: A swing of k_hat counts as an oscillation only beyond this fraction of the true k.
OSCILLATION_AMPLITUDE = 1e-3
#: A dev-sweep error curve "vanishes at zero deviation" if it crosses zero this close to 0.
ZERO_CROSSING_TOLERANCE = 0.05
#: How the report names each gait-level input set.
INPUT_SET_LINES = {
    "radial": "Inputs: the paper's literal (theta_td, r_td, r_lo) with r_lo = l0.",
    "torque": "Inputs: SLIP-T's (theta_td, constant stance hip torque) with r_td = r_lo = l0 "
              "(an ablation: it asks for tangential force at touchdown).",
    "traction": "Inputs: SLIP-T's (theta_td, hip torque proportional to the leg force, tau(t) = "
                "tau_cmd F_r(t)/(m g)) with r_td = r_lo = l0: the SLIP -> SLIP-T -> Slimpod "
                "chain, friction-feasible by design (the experiments of the paper state the "
                "radial (theta_td, r_td, r_lo)).",
}
#: How the report names the Slimpod's contact model.
CONTACT_LINES = {
    "honest": "Slimpod contact: honest (unilateral legs, Coulomb cones mu = 0.8, 30 N m hip "
              "torque limit per planar leg).",
    "bilateral": "Slimpod contact: bilateral (an ablation: legs may pull on the ground, no "
                 "friction cone).",
}


#: How a claim names each lifted constraint (`core.experiments.LIFTS`).
LIFT_NAMES = {
    "torque": "hip-torque limit doubled",
    "friction": f"cones opened to mu = {LIFTED_FRICTION:g} (legs unilateral)",
    "friction+unilateral": "bilateral (legs may pull, no cones)",
}
#: Every unmet Slimpod claim says what binds: the evidence of those measured contains the mark,
#: the others end with the note.
BINDING_MARK = "bind"
NOT_MEASURED = "; the binding constraint is not measured for this experiment"
#: A lift binds when it lowers a steady-state norm by more than this [-] (or avoids a fall).
BINDING_CHANGE = 1e-4


def input_set_lines(settings: ExperimentSettings, plants: tuple[str, ...]) -> str:
    """Which gait-level inputs each plant's runs used, and the Slimpod's contact."""
    lines = " ".join(f"{plant}: {INPUT_SET_LINES[settings.inputs_of(plant)]}"
                     for plant in plants)
    if "slimpod" in plants:
        lines += " " + CONTACT_LINES[settings.contact or Scenario().contact]
    return lines


@dataclass(frozen=True)
class Claim:
    """A claim of the paper (or one of ours) checked on one plant."""

    experiment: str
    plant: str
    statement: str
    verdict: str
    evidence: str


def _pct(value: float, digits: int = 1) -> str:
    return "n/a" if not math.isfinite(value) else f"{100.0 * value:+.{digits}f} %"


def _norm(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{100.0 * value:.2f} %"


def _radius(value: float) -> str:
    return "none" if not math.isfinite(value) else f"{value:.3f}"


def _fixed_point(summary: RunSummary, radius: float) -> str:
    """Whether the run reached a fixed point (the spread test), and if not, whether one exists
    (the fixed-point search behind ``radius``)."""
    if summary.fixed_point:
        return "yes"
    if summary.fell:
        return "fell"
    if math.isfinite(radius):
        return f"not settled in {summary.strides} strides (one exists)"
    return "none found"


def _no_fixed_point(summary: RunSummary, radius: float) -> bool:
    """Neither reached by the run nor found by the search (a slow loop is not counted)."""
    return not summary.fixed_point and not math.isfinite(radius)


def _errors(summary: RunSummary) -> str:
    if summary.fell:
        return f"fell ({summary.failure}, stride {summary.strides})"
    return (f"({_pct(summary.error_height)}, {_pct(summary.error_speed)}) -> "
            f"{_norm(summary.weighted_error)}")


def _verdict(ok: bool, partly: bool = False) -> str:
    return REPRODUCED if ok else (PARTLY if partly else NOT_REPRODUCED)


def _reversals(values: np.ndarray, scale: float,
               amplitude: float = OSCILLATION_AMPLITUDE) -> int:
    """Direction changes of a sequence whose swings exceed ``amplitude * scale`` (hysteresis:
    a reversal counts once the values come back that far from their last extreme)."""
    values = values[np.isfinite(values)]
    if not values.size:
        return 0
    threshold = amplitude * abs(scale)
    start = extreme = float(values[0])
    direction = count = 0
    for value in map(float, values[1:]):
        if direction == 0:
            if abs(value - start) > threshold:
                direction, extreme = (1 if value > start else -1), value
        elif direction * (value - extreme) > 0.0:
            extreme = value
        elif direction * (extreme - value) > threshold:
            count, direction, extreme = count + 1, -direction, value
    return count


def zero_crossings(deviations: np.ndarray, values: np.ndarray) -> list[float]:
    """Deviations where an error curve crosses zero (linear interpolation; NaN points out)."""
    keep = np.isfinite(values)
    x, y = deviations[keep], values[keep]
    out = []
    for i in range(len(x) - 1):
        if y[i] == 0.0:
            out.append(float(x[i]))
        elif y[i] * y[i + 1] < 0.0:
            out.append(float(x[i] - y[i] * (x[i + 1] - x[i]) / (y[i + 1] - y[i])))
    if len(y) and y[-1] == 0.0:
        out.append(float(x[-1]))
    return out


def _crossings_text(deviations: np.ndarray, values: np.ndarray) -> str:
    found = zero_crossings(deviations, values)
    if not found:
        return (f"none within {100 * deviations.min():+.0f}...{100 * deviations.max():+.0f} %")
    return ", ".join(f"{100 * x:+.0f} %" for x in found)


def _prediction_error(comparison: ScenarioComparison, adaptive: bool, window: int) -> float:
    """Weighted |X_{n+1} - X_hat_{n+1}| / X* over the last ``window`` strides."""
    run = comparison.adaptive_run if adaptive else comparison.non_adaptive_run
    series = StrideSeries.from_run(run)
    e_z, e_v = series.prediction_error
    target = series.target
    values = np.hypot(e_z / target.height, e_v / target.speed)[-window:]
    values = values[np.isfinite(values)]
    return float(values.mean()) if values.size else math.nan


def _scenario_claims(label: str, c: ScenarioComparison, window: int) -> list[Claim]:
    plant, non, ad = c.scenario.plant, c.non_adaptive, c.adaptive
    better = (not ad.fell) and (non.fell or ad.weighted_error <= non.weighted_error)
    compare = f"non-adaptive {_errors(non)}; adaptive {_errors(ad)}"
    claims: list[Claim] = []
    if label == "0":
        claims.append(Claim(label, plant, "adaptation lowers the error with a calibrated map",
                            _verdict(better), f"{compare} (threshold: adaptive norm <= "
                            f"non-adaptive norm)"))
        reversals = _reversals(np.array([r.stiffness for r in c.adaptive_run.records]),
                               ad.true_stiffness)
        claims.append(Claim(label, plant, "k_hat oscillates (fading oscillation in y_dot)",
                            _verdict(reversals >= 2),
                            f"k_hat changes direction {reversals} times by more than "
                            f"{OSCILLATION_AMPLITUDE:g} k (threshold: >= 2 such reversals); "
                            f"settles at k_hat/k = "
                            f"{ad.final_stiffness / ad.true_stiffness:.3f}"))
    elif label == "s-2":
        claims.append(Claim(label, plant, "non-adaptive: large steady-state error (e_z > 10 %)",
                            _verdict(non.fell or non.error_height > 0.10),
                            f"{compare} (threshold: non-adaptive e_z > +10.0 % or a fall)"))
        claims.append(Claim(label, plant, "adaptive: much smaller error (|e_z| < 2 %)",
                            _verdict(not ad.fell and abs(ad.error_height) < 0.02),
                            f"{compare} (threshold: adaptive |e_z| < 2.0 %)"))
        long = c.non_adaptive_endurance
        unstable = c.radius_non_adaptive > 1.0 or _no_fixed_point(long, c.radius_non_adaptive)
        claims.append(Claim(
            label, plant, "non-adaptive: unstable, the robot eventually turns over",
            _verdict(long.fell, unstable),
            (f"fell: {long.failure} after {long.strides} strides" if long.fell else
             f"no fall in {long.strides} strides; non-adaptive |lambda|_max = "
             f"{_radius(c.radius_non_adaptive)}; reached a fixed point: "
             f"{_fixed_point(long, c.radius_non_adaptive)} (apex spread over the last "
             f"{window} apexes {long.spread:.1e})")
            + " (threshold: a fall; partly: |lambda|_max > 1 or no fixed point)"))
    elif label in ("d-1", "s2d-2"):
        statement = ("stiffness adaptation alone restores tracking" if label == "d-1" else
                     "adapting k lowers the estimation error and improves tracking")
        evidence = compare
        ok = better
        if label == "s2d-2":
            p_non = _prediction_error(c, False, window)
            p_ad = _prediction_error(c, True, window)
            ok = better and p_ad < p_non
            evidence += (f"; prediction error {_norm(p_non)} -> {_norm(p_ad)}")
        evidence += (" (threshold: adaptive norm <= non-adaptive norm"
                     + (", and a smaller prediction error)" if label == "s2d-2" else ")"))
        claims.append(Claim(label, plant, statement, _verdict(ok), evidence))
    elif label in ("bc", "bc+"):
        unstable = (non.fell or c.radius_non_adaptive > 1.0
                    or _no_fixed_point(non, c.radius_non_adaptive))
        claims.append(Claim(label, plant,
                            "non-adaptive: states drastically affected, unstable",
                            _verdict(unstable and (non.fell or non.weighted_error > 0.05),
                                     unstable),
                            f"{compare}; non-adaptive |lambda|_max = "
                            f"{_radius(c.radius_non_adaptive)}, fixed point reached: "
                            f"{_fixed_point(non, c.radius_non_adaptive)} (threshold: fell, or "
                            f"|lambda|_max > 1 or no fixed point with norm > 5 %)"))
        stable = not ad.fell and c.radius_adaptive < 1.0
        claims.append(Claim(label, plant, "adaptive: compensates and stabilises to some extent",
                            _verdict(better and stable, better),
                            f"{compare}; adaptive |lambda|_max = "
                            f"{_radius(c.radius_adaptive)} (threshold: adaptive norm <= "
                            f"non-adaptive norm and |lambda|_max < 1)"))
    return claims


def _monotone(values: np.ndarray) -> int:
    """+1 increasing, -1 decreasing, 0 neither (NaN entries ignored)."""
    steps = np.diff(values[np.isfinite(values)])
    if steps.size and np.all(steps > 0):
        return 1
    if steps.size and np.all(steps < 0):
        return -1
    return 0


def _at(sweep: DeviationSweep, values: np.ndarray, deviation: float) -> float:
    index = int(np.argmin(np.abs(sweep.deviations - deviation)))
    return float(values[index])


def _deviation_claims(results: PlantResults) -> list[Claim]:
    sweeps = {s.parameter: s for s in results.deviation}
    plant = results.plant
    claims: list[Claim] = []
    if "stiffness" in sweeps and "mass" in sweeps:
        k, m = sweeps["stiffness"], sweeps["mass"]
        signs = [_monotone(s.error_height) for s in (k, m)]
        speed_signs = [_monotone(s.error_speed) for s in (k, m)]
        ok = (0 not in signs and signs[0] == -signs[1] and 0 not in speed_signs
              and speed_signs[0] == -speed_signs[1])
        d = float(np.max(np.abs(k.deviations))) / 2.0
        claims.append(Claim(
            "dev", plant, "k and m deviations: monotone errors with opposite signs",
            _verdict(ok),
            f"e_z at k -{100 * d:.0f} %/+{100 * d:.0f} %: "
            f"{_pct(_at(k, k.error_height, -d))}/{_pct(_at(k, k.error_height, d))}; "
            f"at m -{100 * d:.0f} %/+{100 * d:.0f} %: {_pct(_at(m, m.error_height, -d))}/"
            f"{_pct(_at(m, m.error_height, d))}; monotone in z (k, m): {signs}, "
            f"in y_dot: {speed_signs} (threshold: every step of e_z and e_y_dot strictly "
            f"monotone, +1/-1, with opposite signs for k and m)"))
    if sweeps:
        parts, near = [], True
        for s in sweeps.values():
            for name, values in (("e_z", s.error_height), ("e_y_dot", s.error_speed)):
                found = zero_crossings(s.deviations, values)
                near &= any(abs(x) <= ZERO_CROSSING_TOLERANCE for x in found)
                parts.append(f"{name}({s.parameter}) at {_crossings_text(s.deviations, values)}")
        claims.append(Claim(
            "dev", plant, "the errors vanish at zero deviation (a calibrated map is exact)",
            _verdict(near),
            f"zero crossings: {'; '.join(parts)} (threshold: every curve crosses zero "
            f"within {100 * ZERO_CROSSING_TOLERANCE:.0f} % of zero deviation)"))
    if "damping" in sweeps:
        b = sweeps["damping"]
        low, high = float(b.deviations.min()), float(b.deviations.max())
        e_low, e_0, e_high = (_at(b, b.error_speed, x) for x in (low, 0.0, high))
        negative = bool(np.all(b.error_speed[np.isfinite(b.error_speed)] < 0.0))
        peaked = e_low < e_0 and e_high < e_0
        claims.append(Claim(
            "dev", plant, "b deviation: quadratic, e_y_dot < 0 for both signs",
            _verdict(peaked and negative, negative),
            f"e_y_dot at b {100 * low:+.0f} % / 0 / {100 * high:+.0f} %: {_pct(e_low)} / "
            f"{_pct(e_0)} / {_pct(e_high)}; negative everywhere: {negative}; largest at 0 "
            f"deviation (quadratic-like): {peaked}; monotone: "
            f"{_monotone(b.error_speed) != 0} (threshold: e_y_dot < 0 at every deviation and "
            f"below its zero-deviation value at both ends; partly: negative only)"))
    if sweeps:
        large = np.concatenate([np.abs(s.deviations) >= LARGE_DEVIATION
                                for s in sweeps.values()])
        fixed = np.concatenate([s.fixed_point for s in sweeps.values()])
        if large.any() and (~large).any():
            share_large, share_small = fixed[large].mean(), fixed[~large].mean()
            claims.append(Claim(
                "dev", plant, "large deviations fail to reach a fixed point",
                _verdict(share_large < share_small),
                f"runs reaching a fixed point: {100 * share_small:.0f} % at |deviation| < "
                f"{100 * LARGE_DEVIATION:.0f} %, {100 * share_large:.0f} % at >= "
                f"{100 * LARGE_DEVIATION:.0f} % (threshold: a smaller share at the large "
                f"deviations)"))
    return claims


def _adaptive_deviation_claims(results: PlantResults) -> list[Claim]:
    without = {s.parameter: s for s in results.deviation}
    parts, wider, closer = [], True, True
    for sweep in results.adaptive_deviation:
        other = without.get(sweep.parameter)
        if other is None:
            continue
        n_ad, n_non = int(sweep.fixed_point.sum()), int(other.fixed_point.sum())
        e_ad = float(np.nanmean(np.hypot(sweep.error_height, sweep.error_speed)))
        e_non = float(np.nanmean(np.hypot(other.error_height, other.error_speed)))
        wider &= n_ad >= n_non
        closer &= e_ad <= e_non
        frozen = sweep.deviations[(sweep.accepted == 0) & (sweep.rejected > 0)]
        note = (f" (the adapter rejected every update at "
                f"{', '.join(f'{d:+.0%}' for d in frozen)}: prediction errors beyond its "
                f"max_relative_error)" if frozen.size else "")
        parts.append(f"{sweep.parameter}: fixed points {n_non} -> {n_ad} of "
                     f"{len(sweep.deviations)}, mean error {_norm(e_non)} -> {_norm(e_ad)}"
                     f"{note}")
    if not parts:
        return []
    return [Claim("Addev", results.plant,
                  "with adaptation: fixed points over a wider range, errors closer to 0",
                  _verdict(wider and closer, wider or closer),
                  "; ".join(parts) + " (threshold: as many fixed points or more and a mean "
                  "error no larger for every parameter; partly: one of the two)")]


def _grid_claims(results: PlantResults, names: tuple[str, ...]) -> list[Claim]:
    grid = results.grid
    if grid is None:
        return []
    claims = []
    total = grid.radius.size
    if "fixed_pts" in names:
        found = int(np.isfinite(grid.height).sum())
        claims.append(Claim("fixed_pts", results.plant,
                            "the closed loop has fixed points throughout the Table 2 region",
                            _verdict(found == total, found > 0),
                            f"adaptive fixed points found at {found} of {total} targets; "
                            f"|alpha*| <= {np.degrees(np.nanmax(np.abs(grid.pitch))):.2f} deg"
                            f"{_binding_counts(grid, only_missing=True)} (threshold: a fixed "
                            f"point at every target; partly: at some)"))
    if "eigval" in names:
        stable = int((grid.radius < 1.0).sum())
        finite = grid.radius[np.isfinite(grid.radius)]
        span = (f"{finite.min():.3f}-{finite.max():.3f}" if finite.size else "none")
        by_gain = ", ".join(f"{int((r < 1.0).sum())} at gamma = {g:g}"
                            for g, r in zip(grid.gains, grid.radius_by_gain, strict=True))
        missing = ~np.isfinite(grid.radius)
        saturation = (f"; where none was found the hip torques are saturated for "
                      f"{100 * grid.saturation[missing].min():.0f}-"
                      f"{100 * grid.saturation[missing].max():.0f} % of the stance (elsewhere "
                      f"{100 * grid.saturation[~missing].min():.0f}-"
                      f"{100 * grid.saturation[~missing].max():.0f} %)"
                      if missing.any() and (~missing).any() else "")
        claims.append(Claim("eigval", results.plant,
                            f"|lambda|_max < 1 at every fixed point (gamma = {grid.gain:g})",
                            _verdict(stable == total, stable > 0),
                            f"stable at {stable} of {total} targets; |lambda|_max {span}; "
                            f"no fixed point at {total - finite.size}; stable targets by gain: "
                            f"{by_gain}; non-adaptive stable at "
                            f"{int((grid.radius_non_adaptive < 1.0).sum())} of {total}"
                            f"{saturation}{_binding_counts(grid)} (threshold: |lambda|_max < "
                            f"1 at every target; partly: at some)"))
    return claims


def _bindings(grid: FixedPointGrid) -> dict[tuple[int, int], str]:
    """The binding constraint of every target the adaptive loop does not hold."""
    if not np.isfinite(grid.lifted_radius).any():
        return {}
    return {(i, j): grid.binding(i, j) for (i, j), r in np.ndenumerate(grid.radius)
            if not r < 1.0}


def _binding_counts(grid: FixedPointGrid, only_missing: bool = False) -> str:
    """How often each constraint binds where the loop is not stable (``only_missing``: where
    no adaptive fixed point was found)."""
    names = [name for (i, j), name in _bindings(grid).items()
             if not only_missing or not np.isfinite(grid.height[i, j])]
    if not names:
        return ""
    counts = ", ".join(f"{name} at {names.count(name)}" for name in sorted(set(names)))
    where = "none was found" if only_missing else "it is not stable"
    return (f"; binding constraint where {where} (the one whose lifting makes it "
            f"stable): {counts}")


def binding_table(grid: FixedPointGrid, window: int) -> list[str]:
    """Markdown table: every target the adaptive loop does not hold, its binding constraint
    and the numbers behind it (empty when every target is stable or none was tested)."""
    bindings = _bindings(grid)
    if not bindings:
        return []
    lifts = " | ".join(f"{name} lifted" for name in LIFTS)
    lines = [f"The targets whose adaptive loop (gamma = {grid.gain:g}) is not stable, each "
             f"with |lambda|_max when a constraint is lifted: the hip-torque limit doubled "
             f"(torque), the friction cones opened to mu = {LIFTED_FRICTION:g} with the legs "
             f"still unilateral (friction), and the legs also allowed to pull "
             f"(friction+unilateral: the bilateral contact). Binding: the lift that makes "
             f"|lambda|_max < 1 (torque or friction alone first; none: no lift does). Stance "
             f"fractions: a hip torque at its limit / on a cone bound, last {window} strides "
             f"of an adaptive run from the target.", "",
             f"| z* [m] | y_dot* [m/s] | \\|lambda\\|_max | {lifts} | binding | at torque "
             f"limit | on a cone bound |",
             "|---|---|---|" + "---|" * len(LIFTS) + "---|---|---|"]
    for (i, j), name in bindings.items():
        lifted = " | ".join(_radius(r) for r in grid.lifted_radius[:, i, j])
        lines.append(f"| {grid.heights[i]:.3f} | {grid.speeds[j]:.3f} | "
                     f"{_radius(grid.radius[i, j])} | {lifted} | {name} | "
                     f"{100 * grid.saturation[i, j]:.0f} % | "
                     f"{100 * grid.friction_bound[i, j]:.0f} % |")
    return lines


def _gain_claims(results: PlantResults) -> list[Claim]:
    gains = results.gains
    if gains is None:
        return []
    critical = gains.critical_gain[np.isfinite(gains.critical_gain)]
    stable = np.isfinite(gains.radius) & (gains.radius < 1.0)
    span = (f"critical gain {critical.min():.2f}-{critical.max():.2f} over k = "
            f"{gains.stiffnesses.min():.0f}-{gains.stiffnesses.max():.0f} N/m"
            if critical.size else "no critical gain within the scanned gains")
    return [Claim("eigval_stiffness", results.plant,
                  "stable over a wide range of stiffness and gain",
                  _verdict(bool(stable.mean() >= 0.5), bool(stable.any())),
                  f"stable at {int(stable.sum())} of {stable.size} (k, gamma) pairs; {span} "
                  f"(threshold: |lambda|_max < 1 at half the pairs or more; partly: at some)")]


def _our_claims(results: PlantResults) -> list[Claim]:
    claims = []
    drift = results.drift
    if drift is not None:
        c = drift.comparison
        claims.append(Claim(
            "drift", results.plant, "(ours) k_hat tracks a drifting stiffness with bounded lag",
            _verdict(math.isfinite(drift.max_lag) and drift.final_gap < 0.01
                     and not c.adaptive.fell),
            f"lag {drift.mean_lag:.2f} strides mean, {drift.max_lag:.2f} max over the ramp; "
            f"|k_hat - equilibrium| = {100 * drift.final_gap:.3f} % at the end; error at the "
            f"end: non-adaptive {_errors(c.non_adaptive)}, adaptive {_errors(c.adaptive)} "
            f"(threshold: a finite lag, |k_hat - equilibrium| < 1 % at the end, no fall)"))
    payload = results.payload
    if payload is not None:
        c = payload.comparison
        ok = (not c.adaptive.fell) and c.adaptive.weighted_error <= c.non_adaptive.weighted_error
        claims.append(Claim(
            "payload", results.plant, "(ours) adaptation absorbs a +20 % payload step",
            _verdict(ok),
            f"before the step {_norm(payload.before_non_adaptive)} / "
            f"{_norm(payload.before_adaptive)}, after: non-adaptive {_errors(c.non_adaptive)}"
            f", adaptive {_errors(c.adaptive)}; recovery {payload.recovery_non_adaptive} / "
            f"{payload.recovery_adaptive} strides (non-adaptive / adaptive); k_hat "
            f"{payload.stiffness_before:.0f} -> {payload.stiffness_after:.0f} N/m (threshold: "
            f"adaptive norm <= non-adaptive norm at the end, no fall)"))
    return claims


def _lifted_norms(pair: tuple[RunSummary, RunSummary]) -> str:
    return " -> ".join("falls" if s.fell else _norm(s.weighted_error) for s in pair)


def _lowering(lifted: RunSummary, default: RunSummary) -> float:
    """How much a lift lowers a run's norm [-] (a fall that the lift avoids: infinitely)."""
    if lifted.fell:
        return -math.inf if not default.fell else 0.0
    return math.inf if default.fell else default.weighted_error - lifted.weighted_error


def _binding_note(claim: Claim, c: ScenarioComparison,
                  lifts: dict[str, tuple[RunSummary, RunSummary]], window: int) -> str:
    """What binds in the claim's run (non-adaptive for a claim about it, else adaptive): the
    lift that lowers its norm most, by more than `BINDING_CHANGE`; with every lift's norms and
    the adaptive stance fractions on the torque limit and on a cone bound."""
    index = 0 if claim.statement.startswith("non-adaptive") else 1
    default = (c.non_adaptive, c.adaptive)
    gains = {lift: _lowering(pair[index], default[index]) for lift, pair in lifts.items()}
    single = [lift for lift in LIFTS[:2] if gains.get(lift, 0.0) > BINDING_CHANGE]
    both = [lift for lift in LIFTS[2:] if gains.get(lift, 0.0) > BINDING_CHANGE]
    run = ("non-adaptive", "adaptive")[index]
    found = max(single, key=lambda lift: gains[lift]) if single else (both or [""])[0]
    binding = (f"{found} (the lift that lowers the {run} norm most, torque or friction alone "
               f"first)" if found else f"no single constraint (no lift lowers the {run} norm)")
    numbers = "; ".join(f"{LIFT_NAMES[lift]} {_lifted_norms(pair)}"
                        for lift, pair in lifts.items())
    tail = c.adaptive_run.records[-window:]
    saturation, cone = (100.0 * float(np.mean([r.result.diagnostics.get(name, 0.0)
                                               for r in tail]))
                        for name in ("torque_saturation", "friction_bound"))
    limit = c.scenario.slimpod_params().torque_limit
    return (f"; binds: {binding}; norm non-adaptive -> adaptive over {c.scenario.strides} "
            f"strides as run {_lifted_norms(default)}, with one constraint lifted: {numbers}; "
            f"adaptive stance, last {window} strides: a hip torque at its {limit:g} N m limit "
            f"{saturation:.0f} %, on a cone bound {cone:.0f} %")


def _with_binding(claim: Claim, c: ScenarioComparison,
                  lifts: dict[str, tuple[RunSummary, RunSummary]], window: int) -> Claim:
    if claim.verdict == REPRODUCED or not lifts:
        return claim
    return replace(claim, evidence=claim.evidence + _binding_note(claim, c, lifts, window))


def plant_claims(results: PlantResults, names: tuple[str, ...], window: int = 10) -> list[Claim]:
    """Every checkable claim of the experiments computed for one plant, in report order; on
    the Slimpod an unmet scenario claim names the constraint that binds (`_binding_note`)."""
    claims: list[Claim] = []
    for label, comparison in results.comparisons.items():
        lifts = results.lifts.get(label, {})
        claims += [_with_binding(claim, comparison, lifts, window)
                   for claim in _scenario_claims(label, comparison, window)]
    if results.deviation:
        claims += _deviation_claims(results)
    if results.adaptive_deviation:
        claims += _adaptive_deviation_claims(results)
    claims += _grid_claims(results, names)
    claims += _gain_claims(results)
    claims += _our_claims(results)
    if results.plant == "slimpod":
        claims = [claim if claim.verdict == REPRODUCED or BINDING_MARK in claim.evidence
                  else replace(claim, evidence=claim.evidence + NOT_MEASURED)
                  for claim in claims]
    order = list(EXPERIMENTS)
    return sorted(claims, key=lambda claim: order.index(claim.experiment))


def _scenario_table(suite: SuiteResults) -> list[str]:
    lines = ["| experiment | plant | non-adaptive (e_z, e_y_dot) -> norm | adaptive | "
             "settled at stride (non / ad) | fixed point reached (non / ad) | "
             f"fell within {suite.settings.endurance_strides} strides (non / ad) | "
             "\\|lambda\\|_max (non / ad) | k_hat / k at the end |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name in suite.names:
        for plant, results in suite.plants.items():
            c = results.comparisons.get(name)
            if c is None:
                continue
            non, ad = c.non_adaptive, c.adaptive
            lines.append(
                f"| {name} | {plant} | {_errors(non)} | {_errors(ad)} | "
                f"{_settled(non)} / {_settled(ad)} | "
                f"{_fixed_point(non, c.radius_non_adaptive)} / "
                f"{_fixed_point(ad, c.radius_adaptive)} | {_fell(c.non_adaptive_endurance)} / "
                f"{_fell(c.adaptive_endurance)} | "
                f"{_radius(c.radius_non_adaptive)} / {_radius(c.radius_adaptive)} | "
                f"{ad.final_stiffness / ad.true_stiffness:.3f} |")
    return lines


def _settled(summary: RunSummary) -> str:
    return "never" if summary.settling_stride is None else str(summary.settling_stride)


def _fell(summary: RunSummary) -> str:
    return f"{summary.failure} at stride {summary.strides}" if summary.fell else "no"


def _claims_table(claims: list[Claim]) -> list[str]:
    lines = ["| experiment | plant | claim | verdict | numbers |", "|---|---|---|---|---|"]
    for claim in claims:
        verdict = claim.verdict if claim.verdict == REPRODUCED else f"**{claim.verdict}**"
        lines.append(f"| {claim.experiment} | {claim.plant} | {_cell(claim.statement)} | "
                     f"{verdict} | {_cell(claim.evidence)} |")
    return lines


def _cell(text: str) -> str:
    """Escape the pipes of a Markdown table cell."""
    return text.replace("|", "\\|")


def _stability_lines(suite: SuiteResults) -> list[str]:
    lines: list[str] = []
    for plant, results in suite.plants.items():
        gains = results.gains
        if gains is not None:
            parts = [f"k = {k:.0f} N/m: gamma < {g:.2f}" if math.isfinite(g)
                     else f"k = {k:.0f} N/m: stable up to the largest scanned gain "
                          f"{gains.gains.max():g}"
                     for k, g in zip(gains.stiffnesses, gains.critical_gain, strict=True)]
            lines.append(f"- **{plant}**: the adaptive loop is stable (|lambda|_max < 1 at "
                         f"X*) for " + "; ".join(parts) + ".")
            low = gains.radius[:, 0]
            lines.append(f"  At the smallest gain {gains.gains[0]:g}, |lambda|_max = "
                         f"{np.nanmin(low):.3f}-{np.nanmax(low):.3f} (slow adaptation).")
        grid = results.grid
        if grid is not None:
            unstable = [(float(z), float(v), float(r)) for (i, j), r in
                        np.ndenumerate(grid.radius) if not r < 1.0
                        for z, v in [(grid.heights[i], grid.speeds[j])]]
            if unstable:
                worst = ", ".join(f"({z:.3f} m, {v:.3f} m/s): {_radius(r)}"
                                  for z, v, r in unstable[:8])
                more = f" and {len(unstable) - 8} more" if len(unstable) > 8 else ""
                lines.append(f"- **{plant}**, Table 2 grid at gamma = {grid.gain:g}: unstable or "
                             f"no fixed point at {len(unstable)} of {grid.radius.size} targets "
                             f"(target: |lambda|_max) {worst}{more}.")
            else:
                lines.append(f"- **{plant}**, Table 2 grid at gamma = {grid.gain:g}: stable at "
                             f"all {grid.radius.size} targets, |lambda|_max "
                             f"{np.nanmin(grid.radius):.3f}-{np.nanmax(grid.radius):.3f}.")
    return lines


def _study_lines(suite: SuiteResults) -> list[str]:
    return [f"- **{name}, {plant}** (`{path.relative_to(suite.out).as_posix()}`): "
            f"{study_summary(read_dataset(path))}."
            for name in suite.names for plant, results in suite.plants.items()
            if (path := results.studies.get(name)) is not None]


def _figure_lines(suite: SuiteResults) -> list[str]:
    lines: list[str] = []
    for name in suite.names:
        lines += [f"### {EXPERIMENTS[name]}", ""]
        for plant, results in suite.plants.items():
            path = results.figures.get(name)
            if path is not None:
                relative = path.relative_to(suite.out).as_posix()
                data = results.files[name].relative_to(suite.out).as_posix()
                lines += [f"**{plant}** ([data]({data}))", "",
                          f"![{name} on {plant}]({relative})", ""]
    return lines


def report_markdown(suite: SuiteResults, *, command: str = "") -> str:
    """The report as Markdown (figure links relative to ``suite.out``)."""
    s = suite.settings
    claims = [c for results in suite.plants.values()
              for c in plant_claims(results, suite.names, s.window)]
    gaps = [c for c in claims if c.verdict != REPRODUCED]
    lines = [
        "# Adaptive dead-beat control of the Slimpod: the paper's experiments reproduced",
        "",
        f"Er & Ankarali, *Adaptive control of underactuated planar pronking hexapod*. Plants: "
        f"{', '.join(suite.plants)}; experiments: {', '.join(suite.names)}. "
        f"{'Quick (reduced) sizes. ' if suite.quick else ''}"
        f"{input_set_lines(s, tuple(suite.plants))} "
        f"Computed in {suite.seconds:.1f} s" + (f" by `{command}`." if command else "."),
        "",
        "## What does not reproduce",
        "",
    ]
    if gaps:
        lines += [f"- **{c.experiment}, {c.plant}** -- {c.statement}: {c.verdict}. "
                  f"{c.evidence}." for c in gaps]
    else:
        lines.append("Every checked claim reproduces.")
    lines += ["", "## Scenarios", "",
              f"Steady state = mean of the last {s.window} apexes; errors relative to the "
              f"target X*; norm = hypot(e_z, e_y_dot). A run reaches a fixed point when the "
              f"peak-to-peak spread of z/z*, y_dot/y_dot* and pitch [rad] over its last "
              f"{s.window} apexes is below {s.tolerance:g} ('not settled in N strides (one "
              f"exists)': the spread is larger but the fixed-point search behind "
              f"|lambda|_max finds one: a slowly converging or an unstable loop; 'none "
              f"found': no fixed point); it has settled from the first "
              f"stride after which every apex stays within {100 * s.band:g} % of the steady "
              f"state. |lambda|_max: the numerically linearised closed-loop return map "
              f"(state z, y_dot, k_hat, plus pitch and pitch rate on the Slimpod) at its fixed "
              f"point, found by Newton even when the loop does not converge to it "
              f"(none: no fixed point found). k: the plant's template stiffness (sum of the "
              f"legs).", ""]
    lines += _scenario_table(suite)
    lines += ["", "## The paper's claims, checked", ""]
    lines += _claims_table(claims)
    stability = _stability_lines(suite)
    if stability:
        lines += ["", "## Stability band of the adaptive gain", ""] + stability
    for plant, results in suite.plants.items():
        table = [] if results.grid is None else binding_table(results.grid, s.window)
        if table:
            lines += ["", f"## Binding constraints over the Table 2 grid ({plant})", ""] + table
    studies = _study_lines(suite)
    if studies:
        lines += ["", "## Studies (ours, from their sweep files)", ""] + studies
    lines += ["", "## Figures", ""] + _figure_lines(suite)
    lines += ["## Sizes", "",
              f"Scenario strides: {s.strides or 'each scenario its own'}; sweep runs "
              f"{s.sweep_strides} strides, deviations "
              f"{', '.join(f'{d:+.0%}' for d in s.deviations)}"
              f"; Table 2 grid {s.grid[0]} x {s.grid[1]}; stiffnesses "
              f"{', '.join(f'{k:.0f}' for k in s.stiffnesses)} N/m; gains "
              f"{', '.join(f'{g:g}' for g in s.gains)}; gamma = {s.gain:g} elsewhere.", ""]
    return "\n".join(lines)


def write_report(suite: SuiteResults, *, command: str = "") -> Path:
    """Write ``report.md`` into ``suite.out`` and return its path."""
    path = suite.out / "report.md"
    path.write_text(report_markdown(suite, command=command) + "\n")
    return path
