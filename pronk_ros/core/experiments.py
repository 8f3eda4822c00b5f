"""The seed's experiments and ours as computations on the closed-loop runner (physics.md G).

* Scenario comparisons (seed Figs. "0", "s-2", "d-1", "s2d-2", "bc", "bc+"; ours: stiffness
  drift, payload step): the same scenario run adaptive and non-adaptive, summarised by its
  steady state, whether it reached a fixed point, when it settled, whether it fell, and the
  |lambda|_max of both closed loops.
* Deviation sweeps (Figs. "dev", "Addev"): steady-state errors against the % deviation of the
  map's k, m or b.
* The fixed-point grid over the seed's Table 2 targets (Figs. "fixed_pts", "eigval") and the
  stiffness x gain grid of |lambda|_max (Fig. "eigval_stiffness").

Definitions used throughout:

* steady state: the mean of the last ``window`` apexes of a run that did not fall; errors are
  relative to the target, e_z = (z_ss - z*)/z*, e_ydot = (ydot_ss - ydot*)/ydot*;
* a run *reaches a fixed point* when it did not fall and over its last ``window`` apexes the
  peak-to-peak spread of z/z* and ydot/ydot* and of the pitch [rad] are all below
  ``tolerance`` (default 10 apexes, 1e-4);
* the *settling stride* is the first stride from which every apex stays within ``band``
  (default 1 %, relative to the target) of the steady state.

Sweeps take a ``mapper`` (``map``-like, order preserving) so that a caller can spread their
independent runs over processes; every task is a module-level function of picklable data.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from pronk_ros.core.closed_loop import ClosedLoopRun, run_closed_loop
from pronk_ros.core.controllable_region import TABLE2_HEIGHTS, TABLE2_SPEEDS
from pronk_ros.core.deadbeat import INPUT_SETS, InputSet
from pronk_ros.core.errors import InvalidParameterError, PronkError
from pronk_ros.core.scenario import LimitedScenario, PlantChange, Scenario, load_scenario
from pronk_ros.core.slimpod import CONTACT_MODELS
from pronk_ros.core.stability import (
    ClosedLoopMap,
    FixedPoint,
    closed_loop_fixed_point,
    closed_loop_stability,
)
from pronk_ros.core.stiffness_adapter import AdapterSettings

#: An order-preserving map of a function over items (`map`, or a pool's map).
Mapper = Callable[[Callable[[Any], Any], Sequence[Any]], Iterable[Any]]
Array = npt.NDArray[np.float64]

#: Seed figure label -> shipped scenario.
PAPER_SCENARIOS: dict[str, str] = {"0": "nominal", "s-2": "stiffness_low_20",
                                   "d-1": "damping_low_10",
                                   "s2d-2": "stiffness_high_20_damping_low_20",
                                   "bc": "bias_minus_5", "bc+": "bias_plus_5"}
#: Our additions: label -> shipped scenario.
OUR_SCENARIOS: dict[str, str] = {"drift": "stiffness_drift", "payload": "payload_step"}
#: Map parameters of the deviation sweeps -> Scenario field.
DEVIATION_FIELDS: dict[str, str] = {"stiffness": "map_stiffness_error",
                                    "mass": "map_mass_error",
                                    "damping": "map_damping_error"}
#: Each plant's inputs in the experiments: the SLIP -> SLIP-T -> Slimpod chain on the anchor
#: (the traction SLIP-T, the scenarios' default), the seed's radial inputs on the SLIP template
#: (which realises them exactly).
PLANT_INPUT_SETS: dict[str, InputSet] = {"slimpod": "traction", "slip": "radial"}


@dataclass(frozen=True)
class ExperimentSettings:
    """Sizes of the experiments (SI; deviations as fractions).

    Attributes
    ----------
    strides : int or None
        Strides of the seed's scenario comparisons (None: each scenario's own; ours keep
        theirs, which their plant changes are timed for).
    endurance_strides : int
        Every comparison also continues both runs to this many strides, to see whether a
        run falls eventually (seed Fig. "s-2": "after some time ... turn upside down").
    sweep_strides : int
        Strides of every deviation-sweep run.
    deviations : tuple of float
        Map deviations of the sweeps, e.g. -0.2 for -20 %.
    grid : tuple of int
        Targets per side of the Table 2 grid (heights, speeds).
    stiffnesses : tuple of float
        True template stiffnesses of Fig. "eigval_stiffness" [N/m] (plant and map matched).
    gains : tuple of float
        Adaptive gains gamma of Fig. "eigval_stiffness" [-].
    grid_gains : tuple of float
        Gains at which the Table 2 grid's |lambda|_max is also computed [-].
    grid_lifts : bool
        Whether the grid tests each target it does not hold with one constraint lifted at a
        time (`LIFTS`; three more stability analyses per such target).
    gain : float
        The gain of everything else (the adapter's default).
    input_set : {"radial", "torque", "traction"} or None
        Gait-level inputs of every run: the seed's (theta_td, r_td, r_lo), or SLIP-T's
        (theta_td, hip torque; constant or following the leg force) with r_td = r_lo = l0;
        None (the default) takes each plant's own, `PLANT_INPUT_SETS`: the traction SLIP-T
        on the Slimpod, the seed's on the SLIP plant.
    contact : {"honest", "bilateral"} or None
        The Slimpod's contact model in every run; None (the default) keeps the scenarios'
        (honest: unilateral legs, friction cones).
    window, tolerance, band
        Steady-state window [apexes], fixed-point tolerance [-], settling band [-].
    """

    strides: int | None = None
    endurance_strides: int = 600
    sweep_strides: int = 120
    deviations: tuple[float, ...] = tuple(round(0.05 * i, 2) for i in range(-10, 11))
    grid: tuple[int, int] = (7, 7)
    stiffnesses: tuple[float, ...] = (8000.0, 10000.0, 12000.0, 14000.0, 16000.0, 18000.0,
                                      20000.0)
    gains: tuple[float, ...] = (0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
    grid_gains: tuple[float, ...] = (0.5, 1.5, 2.5)
    grid_lifts: bool = True
    gain: float = 0.5
    input_set: InputSet | None = None
    contact: str | None = None
    window: int = 10
    tolerance: float = 1e-4
    band: float = 0.01

    def __post_init__(self) -> None:
        if self.window < 2 or not (self.tolerance > 0.0 and self.band > 0.0):
            raise InvalidParameterError(f"ExperimentSettings needs window >= 2, tolerance > 0 "
                                        f"and band > 0, got {self.window!r}, "
                                        f"{self.tolerance!r}, {self.band!r}")
        if (min(self.sweep_strides, self.endurance_strides) <= self.window
                or min(self.grid) < 1 or not self.gains):
            raise InvalidParameterError(f"ExperimentSettings needs sweep and endurance strides "
                                        f"> window, a grid of >= 1 x 1 and some gains, got "
                                        f"{self.sweep_strides!r}, {self.endurance_strides!r}, "
                                        f"{self.grid!r}, {self.gains!r}")
        if self.input_set is not None and self.input_set not in INPUT_SETS:
            raise InvalidParameterError(f"ExperimentSettings.input_set must be one of "
                                        f"{INPUT_SETS}, got {self.input_set!r}")
        if self.contact is not None and self.contact not in CONTACT_MODELS:
            raise InvalidParameterError(f"ExperimentSettings.contact must be one of "
                                        f"{tuple(CONTACT_MODELS)}, got {self.contact!r}")
        if any(g <= 0.0 for g in (*self.gains, *self.grid_gains)) or self.gain <= 0.0:
            raise InvalidParameterError(f"adaptive gains must be > 0, got {self.gains!r}, "
                                        f"{self.gain!r}")

    def inputs_of(self, plant: str) -> InputSet:
        """The input set of the plant's runs."""
        return PLANT_INPUT_SETS[plant] if self.input_set is None else self.input_set

    def on_plant(self, scenario: Scenario, plant: str) -> Scenario:
        """The scenario on ``plant`` with the plant's inputs and the settings' contact."""
        changes: dict[str, Any] = {"plant": plant, "input_set": self.inputs_of(plant)}
        if self.contact is not None:
            changes["contact"] = self.contact
        return scenario.with_changes(**changes)

    @classmethod
    def quick(cls) -> ExperimentSettings:
        """Reduced sizes for tests and a fast look (about a tenth of the work)."""
        return cls(strides=40, endurance_strides=200, sweep_strides=60,
                   deviations=(-0.3, -0.15, 0.0, 0.15, 0.3), grid=(3, 3),
                   stiffnesses=(8000.0, 12000.0, 20000.0), gains=(0.5, 1.5, 2.5, 3.5),
                   grid_gains=(0.5, 2.5))

    def table2_targets(self) -> tuple[Array, Array]:
        """Target heights [m] and speeds [m/s] of the Table 2 grid."""
        return (np.linspace(*TABLE2_HEIGHTS, self.grid[0]),
                np.linspace(*TABLE2_SPEEDS, self.grid[1]))


@dataclass(frozen=True)
class RunSummary:
    """What a closed-loop run came to (module docstring for the definitions).

    Attributes
    ----------
    adaptive : bool
        Whether k_hat was adapted.
    strides : int
        Strides completed.
    failure : str or None
        The `FailureKind` value of the stride that fell, None when the run completed.
    steady_height, steady_speed, steady_pitch : float
        Steady-state apex [m, m/s, rad]; NaN when the run fell.
    error_height, error_speed : float
        Steady-state relative errors e_z, e_ydot [-]; NaN when the run fell.
    weighted_error : float
        hypot(e_z, e_ydot) [-].
    spread : float
        Largest peak-to-peak variation over the window (z/z*, ydot/ydot*, pitch [rad]).
    fixed_point : bool
        The run reached a fixed point.
    settling_stride : int or None
        First stride within ``band`` of the steady state for good; None when the run fell or
        still leaves the band within the window.
    final_stiffness : float
        k_hat of the last stride [N/m].
    true_stiffness : float
        The plant's template stiffness in the last stride [N/m].
    accepted_updates, rejected_updates : int
        Adaptation steps the adapter took, and those it refused (a prediction error it did
        not trust); both 0 without adaptation.
    """

    adaptive: bool
    strides: int
    failure: str | None
    steady_height: float
    steady_speed: float
    steady_pitch: float
    error_height: float
    error_speed: float
    weighted_error: float
    spread: float
    fixed_point: bool
    settling_stride: int | None
    final_stiffness: float
    true_stiffness: float
    accepted_updates: int
    rejected_updates: int

    @property
    def fell(self) -> bool:
        return self.failure is not None


def run_summary(run: ClosedLoopRun, *, window: int = 10, tolerance: float = 1e-4,
                band: float = 0.01) -> RunSummary:
    """Steady state, fixed-point test and settling stride of a run.

    Parameters
    ----------
    run : ClosedLoopRun
        A finished run.
    window : int
        Apexes averaged for the steady state and tested for the fixed point.
    tolerance : float
        Peak-to-peak bound of z/z*, ydot/ydot* and pitch [rad] over the window.
    band : float
        Settling band around the steady state, relative to the target [-].

    Returns
    -------
    RunSummary
        NaN steady state and no fixed point for a run that fell (or is shorter than the window).

    References
    ----------
    Er & Ankarali, Fig. "dev" (red markers: runs that reach a fixed point); physics.md G.
    """
    scenario = run.scenario
    target = scenario.target
    last = run.records[-1]
    true_stiffness = scenario.slimpod_params(last.stride).template().stiffness
    updates = [r.update.accepted for r in run.records if r.update is not None]
    accepted, rejected = sum(updates), len(updates) - sum(updates)
    failure = None if run.failure is None else run.failure.value
    apexes = run.apexes
    z = np.array([a.height for a in apexes]) / target.height
    v = np.array([a.speed for a in apexes]) / target.speed
    pitch = np.array([a.pitch for a in apexes])
    if failure is not None or len(apexes) < window:
        nan = math.nan
        return RunSummary(run.adaptive, len(run.records) - (failure is not None), failure,
                          nan, nan, nan, nan, nan, nan, nan, False, None, last.stiffness,
                          true_stiffness, accepted, rejected)
    tail = slice(len(apexes) - window, None)
    z_ss, v_ss, p_ss = float(z[tail].mean()), float(v[tail].mean()), float(pitch[tail].mean())
    spread = max(float(np.ptp(z[tail])), float(np.ptp(v[tail])), float(np.ptp(pitch[tail])))
    outside = np.flatnonzero(np.maximum(np.abs(z - z_ss), np.abs(v - v_ss)) > band)
    last_out = int(outside[-1]) + 1 if outside.size else 0
    # Still leaving the band within the window: it never settled.
    settling = None if last_out > len(apexes) - window else last_out
    e_z, e_v = z_ss - 1.0, v_ss - 1.0
    return RunSummary(run.adaptive, len(run.records), None, z_ss * target.height,
                      v_ss * target.speed, p_ss, e_z, e_v, math.hypot(e_z, e_v), spread,
                      spread < tolerance, settling, last.stiffness, true_stiffness, accepted,
                      rejected)


def spectral_radius(scenario: Scenario, *, adaptive: bool, stride: int = 0) -> float:
    """|lambda|_max of the scenario's closed loop at its fixed point; NaN when none is found."""
    try:
        return closed_loop_stability(ClosedLoopMap(scenario, adaptive, stride)).spectral_radius
    except PronkError:
        return math.nan


@dataclass(frozen=True)
class ScenarioComparison:
    """A scenario run without and with adaptation, with the stability of both loops.

    The summaries and runs cover the scenario's strides; ``*_endurance`` summarise the same
    runs continued to the endurance length (the first strides are identical: the runner is
    deterministic). ``radius_*`` is |lambda|_max of the loop at its fixed point for the plant
    of the last stride (NaN: no fixed point found).
    """

    label: str
    scenario: Scenario
    non_adaptive: RunSummary
    adaptive: RunSummary
    non_adaptive_endurance: RunSummary
    adaptive_endurance: RunSummary
    radius_non_adaptive: float
    radius_adaptive: float
    non_adaptive_run: ClosedLoopRun
    adaptive_run: ClosedLoopRun


def compare_scenario(scenario: Scenario, label: str | None = None, *,
                     strides: int | None = None,
                     settings: ExperimentSettings = ExperimentSettings()) -> ScenarioComparison:
    """Run a scenario non-adaptive and adaptive and summarise both (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The scenario (its plant, miscalibration and adapter settings).
    label : str, optional
        Name in reports (default: the scenario's name).
    strides : int, optional
        Override the scenario's strides.
    settings : ExperimentSettings
        Endurance length, window, tolerance and settling band.

    Returns
    -------
    ScenarioComparison
        Both runs, their summaries (scenario length and endurance) and both loops'
        |lambda|_max.

    References
    ----------
    Er & Ankarali, "Performance Analysis", Figs. "0", "s-2", "d-1", "s2d-2", "bc", "bc+";
    physics.md G rows 4-9.
    """
    if strides is not None:
        scenario = scenario.with_changes(strides=strides)
    long = max(settings.endurance_strides, scenario.strides)
    runs = [run_closed_loop(scenario, adaptive=mode, strides=long) for mode in (False, True)]
    short = [ClosedLoopRun(scenario, run.adaptive, run.records[:scenario.strides])
             for run in runs]

    def summary(run: ClosedLoopRun) -> RunSummary:
        return run_summary(run, window=settings.window, tolerance=settings.tolerance,
                           band=settings.band)

    last = scenario.strides - 1
    radii = [spectral_radius(scenario, adaptive=mode, stride=last) for mode in (False, True)]
    return ScenarioComparison(label or scenario.name, scenario, summary(short[0]),
                              summary(short[1]), summary(runs[0]), summary(runs[1]),
                              radii[0], radii[1], short[0], short[1])


def paper_scenario(label: str, plant: str = "slimpod", input_set: InputSet | None = None,
                   contact: str | None = None) -> Scenario:
    """The shipped scenario of a seed figure or of ours, on the given plant, inputs (None: the
    plant's, `PLANT_INPUT_SETS`) and contact (None: the scenario's)."""
    names = {**PAPER_SCENARIOS, **OUR_SCENARIOS}
    if label not in names:
        raise InvalidParameterError(f"no scenario experiment {label!r}; known: {sorted(names)}")
    settings = ExperimentSettings(input_set=input_set, contact=contact)
    return settings.on_plant(load_scenario(names[label]), plant)


def _comparison_task(task: tuple[str, str, ExperimentSettings]) -> ScenarioComparison:
    label, plant, settings = task
    strides = settings.strides if label in PAPER_SCENARIOS else None
    return compare_scenario(paper_scenario(label, plant, settings.inputs_of(plant),
                                           settings.contact),
                            label, strides=strides, settings=settings)


def scenario_comparisons(labels: Sequence[str], plant: str = "slimpod", *,
                         settings: ExperimentSettings = ExperimentSettings(),
                         mapper: Mapper = map) -> tuple[ScenarioComparison, ...]:
    """`compare_scenario` for several seed/our scenario labels, in the given order
    (``settings.strides`` applies to the seed's scenarios only)."""
    return tuple(mapper(_comparison_task, [(label, plant, settings) for label in labels]))


@dataclass(frozen=True)
class DeviationSweep:
    """Steady-state errors against a map parameter's deviation (Figs. "dev", "Addev").

    Arrays have one entry per deviation; errors are NaN where the run fell; ``accepted`` and
    ``rejected`` count the adaptation steps the adapter took and refused.
    """

    parameter: str
    adaptive: bool
    plant: str
    deviations: Array
    error_height: Array
    error_speed: Array
    spread: Array
    fixed_point: npt.NDArray[np.bool_]
    fell: npt.NDArray[np.bool_]
    final_stiffness: Array
    accepted: npt.NDArray[np.int64]
    rejected: npt.NDArray[np.int64]


def _deviation_task(task: tuple[Scenario, str, float, bool, ExperimentSettings]) -> RunSummary:
    base, parameter, deviation, adaptive, settings = task
    scenario = base.with_changes(**{DEVIATION_FIELDS[parameter]: deviation},
                                 strides=settings.sweep_strides)
    return run_summary(run_closed_loop(scenario, adaptive=adaptive), window=settings.window,
                       tolerance=settings.tolerance, band=settings.band)


def deviation_sweeps(base: Scenario, *, adaptive: bool,
                     parameters: Sequence[str] = tuple(DEVIATION_FIELDS),
                     settings: ExperimentSettings = ExperimentSettings(),
                     mapper: Mapper = map) -> tuple[DeviationSweep, ...]:
    """Steady-state errors with the map's k, m or b deviated, one sweep per parameter.

    Parameters
    ----------
    base : Scenario
        The scenario every run starts from (normally the nominal one on some plant); its own
        miscalibration of the swept parameter is replaced.
    adaptive : bool
        Fig. "dev" (False) or Fig. "Addev" (True).
    parameters : sequence of {"stiffness", "mass", "damping"}
        Which map parameters to sweep.
    settings : ExperimentSettings
        Deviations, strides per run, steady-state window, fixed-point tolerance.
    mapper : callable
        ``map``-like and order preserving (e.g. a process pool's ``map``).

    Returns
    -------
    tuple of DeviationSweep
        One per parameter, in the given order.

    References
    ----------
    Er & Ankarali, Figs. "dev" and "Addev"; physics.md G rows 2 and 10.
    """
    unknown = sorted(set(parameters) - set(DEVIATION_FIELDS))
    if unknown:
        raise InvalidParameterError(f"unknown swept parameters {unknown}; known: "
                                    f"{sorted(DEVIATION_FIELDS)}")
    tasks = [(base, p, d, adaptive, settings) for p in parameters for d in settings.deviations]
    summaries = list(mapper(_deviation_task, tasks))
    count = len(settings.deviations)
    sweeps = []
    for i, parameter in enumerate(parameters):
        rows = summaries[i * count:(i + 1) * count]
        sweeps.append(DeviationSweep(
            parameter, adaptive, base.plant, np.array(settings.deviations),
            np.array([r.error_height for r in rows]), np.array([r.error_speed for r in rows]),
            np.array([r.spread for r in rows]), np.array([r.fixed_point for r in rows]),
            np.array([r.fell for r in rows]), np.array([r.final_stiffness for r in rows]),
            np.array([r.accepted_updates for r in rows], dtype=np.int64),
            np.array([r.rejected_updates for r in rows], dtype=np.int64)))
    return tuple(sweeps)


@dataclass(frozen=True)
class FixedPointGrid:
    """Fixed points and |lambda|_max over a grid of targets (Figs. "fixed_pts", "eigval").

    Arrays have shape (heights, speeds) and hold the adaptive loop's fixed point (SI; pitch in
    rad) and |lambda|_max at ``gain``, NaN where no fixed point was found;
    ``radius_by_gain[i]`` is |lambda|_max at ``gains[i]`` (the same fixed point: the MIT
    rule's rest point does not depend on gamma); ``radius_non_adaptive`` is the loop without
    adaptation; ``saturation`` and ``friction_bound`` are the fractions of stance with a hip
    torque at its limit and at a friction-cone bound over the last ``window`` strides of an
    adaptive run from the target (0 on SLIP). ``lifted_radius[l]`` is the adaptive
    |lambda|_max with the constraint(s) ``LIFTS[l]`` lifted, computed only where the loop
    is not stable (NaN elsewhere, where the lift does not apply, and where no fixed point
    exists even then); `binding` names the constraint that holds the target back.
    """

    plant: str
    gain: float
    heights: Array
    speeds: Array
    height: Array
    speed: Array
    pitch: Array
    stiffness: Array
    radius: Array
    attracting: npt.NDArray[np.bool_]
    radius_non_adaptive: Array
    attracting_non_adaptive: npt.NDArray[np.bool_]
    gains: Array
    radius_by_gain: Array
    saturation: Array
    friction_bound: Array
    lifted_radius: Array

    def binding(self, i: int, j: int) -> str:
        """The binding constraint at target (i, j): the single `LIFTS` whose lifting makes the
        adaptive loop stable ("torque or friction" when either does), else
        "friction+unilateral" when only the bilateral contact does; "none" if no lift does;
        "" where the loop is stable."""
        if self.radius[i, j] < 1.0:
            return ""
        lifted = dict(zip(LIFTS, self.lifted_radius[:, i, j], strict=True))
        single = [lift for lift in LIFTS[:2] if lifted[lift] < 1.0]
        if single:
            return " or ".join(single)
        return LIFTS[2] if lifted[LIFTS[2]] < 1.0 else "none"


#: The constraints a target's stability is tested against, lifted in turn: the hip-torque limit
#: (doubled), the friction cones (mu = LIFTED_FRICTION, legs still unilateral), and both the
#: cones and the unilateral legs (the bilateral contact: legs may pull, no cones).
LIFTS: tuple[str, ...] = ("torque", "friction", "friction+unilateral")
LIFTED_FRICTION = 100.0


def lifted(scenario: Scenario, lift: str) -> Scenario | None:
    """The scenario with the constraint ``lift`` lifted; None where the plant has no such
    constraint (SLIP, or cones and unilateral legs on the bilateral contact)."""
    if scenario.plant != "slimpod":
        return None
    fields = {name: getattr(scenario, name) for name in scenario.__dataclass_fields__}
    if lift == "torque":
        fields["torque_limit"] = 2.0 * scenario.slimpod_params().torque_limit
        return LimitedScenario(**fields)
    if CONTACT_MODELS[scenario.contact].friction is None:
        return None
    if lift == "friction":
        fields["friction"] = LIFTED_FRICTION
        return LimitedScenario(**fields)
    if lift == "friction+unilateral":
        return scenario.with_changes(contact="bilateral")
    raise InvalidParameterError(f"unknown constraint {lift!r}; known: {LIFTS}")


def _lift_task(task: tuple[Scenario, ExperimentSettings]) -> tuple[RunSummary, RunSummary]:
    scenario, settings = task
    non, ad = (run_summary(run_closed_loop(scenario, adaptive=mode), window=settings.window,
                           tolerance=settings.tolerance, band=settings.band)
               for mode in (False, True))
    return non, ad


def constraint_lifts(comparisons: Sequence[ScenarioComparison], *,
                     settings: ExperimentSettings = ExperimentSettings(),
                     mapper: Mapper = map) -> dict[str, dict[str, tuple[RunSummary, RunSummary]]]:
    """Per comparison label, the (non-adaptive, adaptive) summaries of its scenario's runs (the
    scenario's strides) with each constraint of `LIFTS` lifted in turn; a lift the plant does
    not have is left out (SLIP: every one, and nothing runs)."""
    tasks = [(c.label, lift, changed) for c in comparisons for lift in LIFTS
             if (changed := lifted(c.scenario, lift)) is not None]
    pairs = list(mapper(_lift_task, [(changed, settings) for _, _, changed in tasks]))
    out: dict[str, dict[str, tuple[RunSummary, RunSummary]]] = {}
    for (label, lift, _), pair in zip(tasks, pairs, strict=True):
        out.setdefault(label, {})[lift] = pair
    return out


def _adaptive_radius(scenario: Scenario | None) -> float:
    return math.nan if scenario is None else spectral_radius(scenario, adaptive=True)


def _target_task(task: tuple[Scenario, float, float, ExperimentSettings]
                 ) -> tuple[float, ...]:
    base, height, speed, settings = task
    scenario = base.with_changes(target_height=height, target_speed=speed)
    out: list[float] = []
    point = None
    run = run_closed_loop(scenario.with_changes(strides=settings.sweep_strides))
    loop = ClosedLoopMap(scenario)
    for adaptive in (True, False):
        try:
            stability = closed_loop_stability(loop if adaptive else ClosedLoopMap(scenario, False),
                                              run=run if run.adaptive == adaptive else None)
        except PronkError:
            out += [math.nan] * (6 if adaptive else 2)
            continue
        if adaptive:
            point = stability.fixed_point
            out += [point.value("height"), point.value("speed"), _pitch(point),
                    point.value("stiffness")]
        out += [stability.spectral_radius, float(stability.fixed_point.attracting)]
    out += [math.nan if point is None else _gain_radius(loop, point, gain)
            for gain in settings.grid_gains]
    tail = run.records[-settings.window:]
    out += [float(np.mean([r.result.diagnostics.get(name, 0.0) for r in tail]))
            for name in ("torque_saturation", "friction_bound")]
    stable = out[4] < 1.0
    out += [math.nan if stable or not settings.grid_lifts
            else _adaptive_radius(lifted(scenario, lift)) for lift in LIFTS]
    return tuple(out)


def _pitch(point: FixedPoint) -> float:
    return point.value("pitch") if "pitch" in point.coordinates else 0.0


def fixed_point_grid(base: Scenario, *, settings: ExperimentSettings = ExperimentSettings(),
                     mapper: Mapper = map) -> FixedPointGrid:
    """The closed loop's fixed point and |lambda|_max for every target of the Table 2 grid.

    Parameters
    ----------
    base : Scenario
        Plant, map and adapter (its gain is replaced by ``settings.gain``); the target and
        the initial apex are each grid point.
    settings : ExperimentSettings
        Grid size, gains, and the strides and window of the saturation runs.
    mapper : callable
        ``map``-like and order preserving.

    Returns
    -------
    FixedPointGrid
        Adaptive fixed points (z, ydot, alpha, k_hat), both loops' |lambda|_max (the adaptive
        one also at ``settings.grid_gains``), whether plain iteration converged to them, and
        the hip-torque saturation and friction-cone binding of an adaptive run from each
        target, and where the loop is not stable, its |lambda|_max with each `LIFTS`
        constraint lifted.

    References
    ----------
    Er & Ankarali, Table 2, Figs. "fixed_pts" and "eigval"; physics.md G rows 11-12.
    """
    base = base.with_changes(adapter=_with_gain(base.adapter, settings.gain),
                             initial_height=None, initial_speed=None)
    heights, speeds = settings.table2_targets()
    tasks = [(base, float(z), float(v), settings) for z in heights for v in speeds]
    rows = np.array(list(mapper(_target_task, tasks))).reshape(len(heights), len(speeds), -1)
    after = 8 + len(settings.grid_gains)
    by_gain = np.moveaxis(rows[..., 8:after], -1, 0)
    return FixedPointGrid(base.plant, settings.gain, heights, speeds, rows[..., 0],
                          rows[..., 1], rows[..., 2], rows[..., 3], rows[..., 4],
                          rows[..., 5] == 1.0, rows[..., 6], rows[..., 7] == 1.0,
                          np.array(settings.grid_gains), by_gain, rows[..., after],
                          rows[..., after + 1], np.moveaxis(rows[..., after + 2:], -1, 0))


def _with_gain(adapter: AdapterSettings, gain: float) -> AdapterSettings:
    return replace(adapter, gain=gain)


@dataclass(frozen=True)
class GainStiffnessGrid:
    """|lambda|_max of the adaptive loop over (true stiffness, gain) (Fig. "eigval_stiffness").

    ``radius`` has shape (stiffnesses, gains), NaN where no fixed point was found.
    ``critical_gain`` is, per stiffness, the gain above the scanned stable ones where |lambda|
    first reaches 1 (bisection between grid gains); NaN when the scan stays stable.
    """

    plant: str
    stiffnesses: Array
    gains: Array
    radius: Array
    critical_gain: Array


def matched_stiffness_scenario(base: Scenario, stiffness: float) -> Scenario:
    """The base scenario with plant and map template stiffness set to ``stiffness`` [N/m]."""
    fraction = stiffness / base.slimpod_params().template().stiffness - 1.0
    changes = tuple(c for c in base.plant_changes if c.parameter != "stiffness")
    return base.with_changes(map_stiffness_error=fraction,
                             plant_changes=(*changes, PlantChange("stiffness", fraction, 0, 0)))


def _gain_radius(loop: ClosedLoopMap, point: FixedPoint, gain: float) -> float:
    try:
        return closed_loop_stability(loop.with_gain(gain), point).spectral_radius
    except PronkError:
        return math.nan


def _stiffness_task(task: tuple[Scenario, float, tuple[float, ...], float]
                    ) -> tuple[list[float], float]:
    base, stiffness, gains, reference_gain = task
    scenario = matched_stiffness_scenario(base, stiffness)
    loop = ClosedLoopMap(scenario.with_changes(
        adapter=_with_gain(scenario.adapter, reference_gain)))
    try:
        point = closed_loop_fixed_point(loop)
    except PronkError:
        return [math.nan] * len(gains), math.nan
    radii = [_gain_radius(loop, point, g) for g in gains]
    critical = math.nan
    stable = [i for i, r in enumerate(radii) if r < 1.0]
    if stable:
        above = [i for i in range(stable[0], len(gains)) if not radii[i] < 1.0]
        if above:
            low, high = gains[above[0] - 1], gains[above[0]]
            for _ in range(12):
                middle = 0.5 * (low + high)
                if _gain_radius(loop, point, middle) < 1.0:
                    low = middle
                else:
                    high = middle
            critical = 0.5 * (low + high)
    return radii, critical


def gain_stiffness_grid(base: Scenario, *, settings: ExperimentSettings = ExperimentSettings(),
                        mapper: Mapper = map) -> GainStiffnessGrid:
    """|lambda|_max of the adaptive loop for every (true stiffness, adaptive gain) pair.

    Parameters
    ----------
    base : Scenario
        Plant, target and adapter; the plant's template stiffness and the map's are both set
        to each stiffness (a calibrated map), with a constant plant.
    settings : ExperimentSettings
        Stiffnesses [N/m] and gains; the fixed point is found at ``settings.gain`` (the MIT
        rule's rest point is the same for every gain).
    mapper : callable
        ``map``-like and order preserving.

    Returns
    -------
    GainStiffnessGrid
        |lambda|_max per pair and the critical gain per stiffness.

    References
    ----------
    Er & Ankarali, Fig. "eigval_stiffness"; physics.md F ("|lambda|max ~ |1 - gamma|") and G
    row 13.
    """
    tasks = [(base, float(k), tuple(settings.gains), settings.gain)
             for k in settings.stiffnesses]
    rows = list(mapper(_stiffness_task, tasks))
    return GainStiffnessGrid(base.plant, np.array(settings.stiffnesses),
                             np.array(settings.gains), np.array([r[0] for r in rows]),
                             np.array([r[1] for r in rows]))


@dataclass(frozen=True)
class DriftTracking:
    """How k_hat follows a drifting plant stiffness (our "drift" experiment).

    Per-stride arrays (one entry per stride of the adaptive run):

    * ``true_stiffness``: the plant's template stiffness [N/m];
    * ``equilibrium_stiffness``: the k_hat the adaptive loop would settle to if the plant
      stayed as it is in that stride (its fixed point, interpolated between knots) [N/m];
    * ``lag``: during the ramp, how many strides old the plant is whose equilibrium k_hat
      equals the current k_hat [strides] (NaN outside the ramp).

    ``mean_lag``/``max_lag`` summarise ``lag`` over the ramp after its first ``window``
    strides; ``final_gap`` is |k_hat - equilibrium| / equilibrium at the end of the run.
    """

    comparison: ScenarioComparison
    true_stiffness: Array
    equilibrium_stiffness: Array
    lag: Array
    mean_lag: float
    max_lag: float
    final_gap: float
    ramp: tuple[int, int]


def drift_tracking(comparison: ScenarioComparison, *, knots: int = 13,
                   window: int = 10) -> DriftTracking:
    """The tracking lag of k_hat behind the drifting true stiffness.

    Parameters
    ----------
    comparison : ScenarioComparison
        The drift scenario's comparison; its scenario has one stiffness ramp.
    knots : int
        Plant stiffnesses along the ramp at which the equilibrium k_hat is computed.
    window : int
        Strides at the start of the ramp left out of the lag statistics (the lag builds up).

    Returns
    -------
    DriftTracking
        Per-stride true and equilibrium stiffness, the lag and its statistics.

    References
    ----------
    Ours (physics.md G lists no drift experiment); the equilibrium is the fixed point of the
    closed-loop return map of stability.py.
    """
    scenario = comparison.scenario
    ramps = [c for c in scenario.plant_changes if c.parameter == "stiffness"]
    if len(ramps) != 1 or ramps[0].start == ramps[0].end:
        raise InvalidParameterError("the drift experiment needs exactly one stiffness ramp")
    ramp = ramps[0]
    run = comparison.adaptive_run
    strides = np.array([r.stride for r in run.records])
    k_hat = np.array([r.stiffness for r in run.records])
    base_k = scenario.slimpod_params().template().stiffness
    true_k = np.array([base_k * ramp.factor(int(n)) for n in strides])
    knot_strides = np.linspace(ramp.start, ramp.end, knots).round().astype(int)
    knot_k: list[float] = []
    for n in knot_strides:
        # Newton from the run at that stride (near the equilibrium, which lags a few strides),
        # without plain iteration first: late in the ramp the equilibrium is unstable on the
        # honest contact (|lambda|_max 1.08, 1.13, 1.18 at strides 187, 203, 220), and
        # iterating from the run's state leaves it (residual 5e-2 after 400 strides at 203).
        loop = ClosedLoopMap(scenario, True, int(n))
        record = run.records[min(int(n), len(run.records) - 1)]
        point = closed_loop_fixed_point(loop, loop.state(record.apex, record.stiffness,
                                                         record.output_bias),
                                        iterations=1, newton_steps=12,
                                        warm=record.solution.command)
        knot_k.append(point.value("stiffness"))
    knot_true = np.array([base_k * ramp.factor(int(n)) for n in knot_strides])
    # np.interp needs increasing abscissae: the ramp is monotone in the true stiffness.
    order = np.argsort(knot_true)
    equilibrium = np.interp(true_k, knot_true[order], np.array(knot_k)[order])
    lag = np.full(len(strides), math.nan)
    inside = (strides >= ramp.start) & (strides <= ramp.end)
    ramp_strides = np.arange(ramp.start, ramp.end + 1, dtype=float)
    ramp_equilibrium = np.interp(base_k * np.array([ramp.factor(int(n)) for n in ramp_strides]),
                                 knot_true[order], np.array(knot_k)[order])
    sign = 1.0 if ramp_equilibrium[-1] >= ramp_equilibrium[0] else -1.0
    source = np.interp(sign * k_hat[inside], sign * ramp_equilibrium, ramp_strides)
    lag[inside] = strides[inside] - source
    settled = inside & (strides >= ramp.start + window)
    gap = abs(k_hat[-1] - equilibrium[-1]) / equilibrium[-1]
    return DriftTracking(comparison, true_k, equilibrium, lag, float(np.nanmean(lag[settled])),
                         float(np.nanmax(lag[settled])), float(gap), (ramp.start, ramp.end))


@dataclass(frozen=True)
class StepResponse:
    """Recovery from a step change of the plant (our "payload" experiment).

    ``before_*`` are the steady-state weighted errors over the ``window`` apexes before the
    step, ``after_*`` those of the run's end; ``recovery_*`` the strides from the step until
    the run stays within ``band`` of its final steady state (None: it fell).
    """

    comparison: ScenarioComparison
    step: int
    before_non_adaptive: float
    before_adaptive: float
    recovery_non_adaptive: int | None
    recovery_adaptive: int | None
    stiffness_before: float
    stiffness_after: float


def step_response(comparison: ScenarioComparison, *, window: int = 10) -> StepResponse:
    """Errors before and after a plant step and the strides to recover (our payload step).

    Parameters
    ----------
    comparison : ScenarioComparison
        The comparison of a scenario with one step change (start == end).
    window : int
        Apexes averaged before the step.

    Returns
    -------
    StepResponse
        Pre-step errors, recovery strides and k_hat before and after.

    References
    ----------
    Ours; settling as defined in this module's docstring.
    """
    steps = [c for c in comparison.scenario.plant_changes if c.start == c.end]
    if len(steps) != 1:
        raise InvalidParameterError("the step experiment needs exactly one step change")
    step = steps[0].start
    if step <= window:
        raise InvalidParameterError(f"the step at stride {step} leaves no {window}-apex window "
                                    f"before it")
    target = comparison.scenario.target
    before: list[float] = []
    recovery: list[int | None] = []
    for run, summary in ((comparison.non_adaptive_run, comparison.non_adaptive),
                         (comparison.adaptive_run, comparison.adaptive)):
        apexes = run.apexes
        z = np.array([a.height for a in apexes[step - window:step]]).mean() / target.height
        v = np.array([a.speed for a in apexes[step - window:step]]).mean() / target.speed
        before.append(math.hypot(z - 1.0, v - 1.0))
        settled = summary.settling_stride
        recovery.append(None if settled is None else max(settled - step, 0))
    k_before = comparison.adaptive_run.records[step - 1].stiffness
    return StepResponse(comparison, step, before[0], before[1], recovery[0], recovery[1],
                        k_before, comparison.adaptive.final_stiffness)
