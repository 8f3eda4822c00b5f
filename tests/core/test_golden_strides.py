"""Behaviour pinned: every shipped scenario, on both plants and in both adapter modes, gives the
per-stride records of a golden run recorded before the stride exchange was refactored (issue 11)
and compared exactly (0.0 difference, NaN where there was none).

The golden file holds, per run, the scenario it was recorded with (every field, so that a later
change of a default does not move the pinned run) and one row per stride: the apex, the command,
the map's prediction, k_hat, the adaptation step and the failure. Recorded at commit 78d1818 with
``python tests/core/test_golden_strides.py`` (which rewrites the file: only for a deliberate
behaviour change, said so in the commit). The Slimpod runs were re-recorded from their stored
scenarios when the adaptive integrator became the Slimpod's default (session 8: heights and
speeds moved by at most 5.7e-5 over the 45 strides; the SLIP runs are still 78d1818's).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from pronk_ros.core.closed_loop import ClosedLoopRun, run_closed_loop
from pronk_ros.core.scenario import Scenario, load_scenario, scenario_from_mapping, scenario_names

GOLDEN = Path(__file__).parent / "data" / "golden_strides.npz"
STRIDES = 45  # covers the payload step at stride 40 and the start of the stiffness drift
COLUMNS = ("stride", "height", "speed", "pitch", "pitch_rate", "position", "time",
           "angle", "r_td", "r_lo", "torque", "predicted_height", "predicted_speed", "feasible",
           "residual", "k_hat", "update_stiffness", "update_accepted", "error_height",
           "error_speed", "next_height", "next_speed")


def run_key(scenario: str, plant: str, adaptive: bool) -> str:
    return f"{scenario}/{plant}/{'adaptive' if adaptive else 'fixed'}"


#: Scenarios shipped after the recording (not re-recorded: the file pins the behaviour of then).
ADDED_AFTER_RECORDING = {"stiffness_low_20_radial", "stiffness_low_20_bilateral",
                         "stiffness_low_20_two_legs"}


def golden_scenarios() -> dict[str, Scenario]:
    """The runs of the golden file, by key."""
    runs = {}
    for name in sorted(set(scenario_names()) - ADDED_AFTER_RECORDING):
        base = load_scenario(name).with_changes(strides=STRIDES)
        for plant in ("slip", "slimpod"):
            for adaptive in (False, True):
                runs[run_key(name, plant, adaptive)] = base.with_changes(plant=plant,
                                                                        adaptive=adaptive)
    return runs


def stride_table(run: ClosedLoopRun) -> np.ndarray:
    """One row of COLUMNS per stride (NaN for what a stride does not have)."""
    nan = math.nan
    rows = []
    for r in run.records:
        a, u, p, up = r.apex, r.solution.command, r.solution.predicted_apex, r.update
        nxt = r.result.next_apex
        rows.append([r.stride, a.height, a.speed, a.pitch, a.pitch_rate, a.position, a.time,
                     u.angle, u.r_td, u.r_lo, u.torque,
                     p.height if p else nan, p.speed if p else nan,
                     float(r.solution.feasible), r.solution.residual, r.stiffness,
                     up.stiffness if up else nan, float(up.accepted) if up else nan,
                     up.error_height if up else nan, up.error_speed if up else nan,
                     nxt.height if nxt else nan, nxt.speed if nxt else nan])
    return np.array(rows, dtype=np.float64).reshape(-1, len(COLUMNS))


def failure_of(run: ClosedLoopRun) -> str:
    return run.failure.value if run.failure is not None else ""


def recorded_scenario(stored: dict) -> Scenario:
    """A run's scenario as the golden file stores it (recorded before scenarios chose the
    Slimpod's contact: the bilateral contact of then where it names none)."""
    return scenario_from_mapping({"contact": "bilateral", **stored})


def record() -> None:
    """Re-record every run from the scenario the file stores for it (a later change of a default
    does not move a pinned run); a run the file lacks is recorded with today's scenario."""
    arrays, meta = {}, {}
    for key, scenario in golden_scenarios().items():
        if key in META["runs"]:
            scenario = recorded_scenario(META["runs"][key]["scenario"])
        run = run_closed_loop(scenario)
        arrays[key] = stride_table(run)
        meta[key] = {"scenario": dataclasses.asdict(scenario), "failure": failure_of(run)}
    arrays["meta"] = np.array(json.dumps({"columns": COLUMNS, "runs": meta}))
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(GOLDEN, **arrays)


def load_golden() -> tuple[dict, dict[str, np.ndarray]]:
    with np.load(GOLDEN) as data:
        meta = json.loads(str(data["meta"]))
        return meta, {key: data[key] for key in data.files if key != "meta"}


META, TABLES = load_golden() if GOLDEN.exists() else ({"runs": {}}, {})


def test_golden_file_covers_every_scenario_plant_and_mode() -> None:
    assert tuple(META["columns"]) == COLUMNS
    assert sorted(META["runs"]) == sorted(golden_scenarios())


@pytest.mark.parametrize("key", sorted(META["runs"]))
def test_run_equals_the_golden_run_exactly(key) -> None:
    recorded = META["runs"][key]
    run = run_closed_loop(recorded_scenario(recorded["scenario"]))
    table = stride_table(run)
    golden = TABLES[key]
    assert table.shape == golden.shape
    assert failure_of(run) == recorded["failure"]
    differing = ~((table == golden) | (np.isnan(table) & np.isnan(golden)))
    if differing.any():
        stride, column = np.argwhere(differing)[0]
        pytest.fail(f"{key}: stride {stride} {COLUMNS[column]} is {table[stride, column]!r}, "
                    f"golden {golden[stride, column]!r} ({int(differing.sum())} values differ)")


if __name__ == "__main__":
    record()
