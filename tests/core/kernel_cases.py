"""Cases for checking the compiled map and solver against the same source interpreted.

`evaluate()` runs the object API (approximate map, its stiffness sensitivity and stance passes,
dead-beat solves on the map and on the plant oracle) on fixed cases and returns plain numbers.
Run as a script it prints them as JSON; tests run it with NUMBA_DISABLE_JIT=1, so every numba
kernel runs as the Python it is written in, and compare with the compiled run in-process.
"""

from __future__ import annotations

import json
import math
import random

from pronk_ros.core.approximate_map import ApproximateMap, stiffness_sensitivity
from pronk_ros.core.deadbeat import CommandBounds, deadbeat_command, plant_return_map
from pronk_ros.core.errors import InvalidStateError
from pronk_ros.core.parameters import nominal_slip
from pronk_ros.core.states import Apex, Command

X_STAR = Apex(0.195, 1.6)


def _failure(kind: object) -> str | None:
    return None if kind is None else kind.value  # type: ignore[attr-defined]


def _map_cases(rng: random.Random) -> list[tuple[float, ...]]:
    """Apex and command draws that cover completed strides and every failure branch."""
    return [(rng.uniform(0.12, 0.3), rng.uniform(0.5, 2.5), rng.uniform(0.0, 1.4),
             rng.uniform(0.1, 0.18), rng.uniform(0.1, 0.18),
             rng.choice((0.0, rng.uniform(-15.0, 15.0)))) for _ in range(40)]


def evaluate() -> dict[str, list[list[object]]]:
    rng = random.Random(7)
    out: dict[str, list[list[object]]] = {"map": [], "passes": [], "sensitivity": [],
                                          "solve": []}
    params = nominal_slip("P6")
    maps = [ApproximateMap(params, v) for v in ("v0", "v1", "v3")]
    maps.append(maps[2].with_output_bias(-0.05, X_STAR))
    for x in _map_cases(rng):
        for fmap in maps:
            z, yd, failure = fmap(*x)
            out["map"].append([z, yd, _failure(failure)])
        apex, command = Apex(x[0], x[1]), Command(*x[2:])
        prediction = maps[2].predict(apex, command)
        out["passes"].append([value for p in prediction.passes
                              for phase in (p.compression, p.decompression)
                              for value in vars(phase).values()]
                             + [p.liftoff_momentum for p in prediction.passes])
        try:
            s = stiffness_sensitivity(maps[2], apex, command)
            out["sensitivity"].append([s.height, s.speed])
        except InvalidStateError as exc:
            out["sensitivity"].append([str(exc)])
    fmap = ApproximateMap(params)
    radial, torque = CommandBounds(), CommandBounds.for_leg(params.rest_length,
                                                            input_set="torque")
    warm = deadbeat_command(X_STAR, X_STAR, fmap).command
    problems = []
    for i in range(12):
        target = Apex(rng.uniform(0.17, 0.24), rng.uniform(1.2, 2.0))
        apex = Apex(target.height * rng.uniform(0.9, 1.1), target.speed * rng.uniform(0.9, 1.1))
        problems.append((fmap, apex, target, radial, "pinned", warm if i % 2 else None))
        problems.append((fmap, apex, target, torque, "pinned", None))
        problems.append((fmap, apex, target, radial, "regularised", warm if i % 2 else None))
    problems.append((fmap, Apex(0.08, 1.6), X_STAR, radial, "pinned", None))  # no stride
    problems.append((fmap, X_STAR, Apex(0.35, 3.0), radial, "pinned", None))  # out of reach
    problems.append((plant_return_map(params), Apex(0.2, 1.55), X_STAR, radial, "pinned",
                     warm))
    for return_map, apex, target, bounds, mode, initial in problems:
        sol = deadbeat_command(apex, target, return_map, bounds=bounds, mode=mode,
                               initial=initial, reference=initial)
        c = sol.command
        out["solve"].append([c.angle, c.r_td, c.r_lo, c.torque, sol.residual, sol.feasible,
                             int(sol.iterations), int(sol.evaluations), _failure(sol.failure)])
    return out


def relative_difference(a: object, b: object) -> float:
    """Largest relative difference between two nested lists of numbers (inf if they differ
    in anything else)."""
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return math.inf
        return max((relative_difference(x, y) for x, y in zip(a, b, strict=True)), default=0.0)
    if isinstance(a, float) and isinstance(b, float) and not isinstance(a, bool):
        if math.isnan(a) and math.isnan(b) or a == b:
            return 0.0
        return abs(a - b) / max(abs(a), abs(b))
    return 0.0 if a == b else math.inf


if __name__ == "__main__":
    print(json.dumps(evaluate()))
