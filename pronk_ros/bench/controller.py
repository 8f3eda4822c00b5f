"""Approximate-map evaluation and dead-beat solve latency against a numpy/scipy baseline.

The baseline evaluates the same V3 closed form the obvious way, with numpy functions on numpy
scalars and `scipy.optimize.brentq` for the lift-off root, and solves the dead-beat problem with
`scipy.optimize.minimize` (SLSQP, bounds, finite-difference gradients) on the relative squared
apex error, failed strides scored as a large constant. Both maps are checked against each
other before they are timed. Latencies are per call (median and 99th percentile); the ratio is
baseline / ours. The last line is the dead-beat speedup in the controller's use: warm-started
from the previous stride's command, the measured apex up to 10 % off the target.
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
import time
from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq, minimize

from pronk_ros.core.approximate_map import ApproximateMap
from pronk_ros.core.controllable_region import TABLE2_HEIGHTS, TABLE2_SPEEDS
from pronk_ros.core.deadbeat import CommandBounds, deadbeat_command
from pronk_ros.core.parameters import SlipParams, nominal_slip
from pronk_ros.core.states import Apex, Command

X_STAR = Apex(0.195, 1.6)
FAILED_COST = 1e3


def baseline_next_apex(z_a: float, yd_a: float, theta: float, r_td: float, r_lo: float,
                       params: SlipParams) -> tuple[float, float] | None:
    """The V3 map with numpy scalars and brentq (physics.md C); None for a failed stride."""
    k_m = np.float64(params.stiffness / params.mass)
    sigma = np.float64(0.5 * params.damping / params.mass)
    g = np.float64(params.gravity)
    z_td = r_td * np.cos(theta)
    if z_a <= z_td:
        return None
    v_td = np.array([yd_a, -np.sqrt(2.0 * g * (z_a - z_td))])
    psi0 = -theta
    radial = np.array([np.sin(psi0), np.cos(psi0)])
    tangential = np.array([np.cos(psi0), -np.sin(psi0)])
    rd0 = float(v_td @ radial)
    pi_td = r_td * float(v_td @ tangential)
    if rd0 >= 0.0:
        return None

    def phase(r_s: float, rd_s: float, rho: float, pi_: float, r_c: float, c_g: float):
        w0sq = k_m + 3.0 * pi_**2 / r_c**4
        r_eq = (k_m * rho + 4.0 * pi_**2 / r_c**3 - g * c_g) / w0sq
        wd = np.sqrt(w0sq - sigma**2)
        a = r_s - r_eq
        b = (rd_s + sigma * a) / wd

        def radius(t: float) -> np.ndarray:
            e, c, s = np.exp(-sigma * t), np.cos(wd * t), np.sin(wd * t)
            swept = (a * (e * (wd * s - sigma * c) + sigma)
                     + b * (wd - e * (sigma * s + wd * c))) / w0sq
            return np.array([r_eq + e * (a * c + b * s),
                             e * (rd_s * c - (w0sq * a + sigma * rd_s) / wd * s), swept])

        def angle(t: float, psi_s: float, swept: float) -> float:
            return psi_s + pi_ / r_c**2 * ((3.0 - 2.0 * r_eq / r_c) * t - 2.0 / r_c * swept)

        return r_eq, w0sq, wd, a, radius, angle

    pi_c = pi_d = pi_lo = pi_td
    rc_c, rc_d, cg_c, cg_d = r_td, r_lo, 1.0, 1.0
    for n in range(3):
        r_eq, w0sq, wd, a, radius, angle = phase(r_td, rd0, r_td, pi_c, rc_c, cg_c)
        phi = np.arctan2((w0sq * a + sigma * rd0) / wd, rd0)
        t_b = np.mod(0.5 * np.pi - phi, np.pi) / wd
        r_b, _, swept = radius(t_b)
        psi_b = angle(t_b, psi0, swept)
        mean_c = r_eq + swept / t_b
        if not 0.2 * params.rest_length <= r_b < r_lo:
            return None
        r_eq, w0sq, wd, a, radius, angle = phase(r_b, 0.0, r_lo, pi_d, rc_d, cg_d)
        period = np.pi / wd
        if radius(period)[0] < r_lo:
            return None
        t_l = brentq(lambda t, radius=radius: radius(t)[0] - r_lo, 0.0, period, xtol=1e-15,
                     rtol=1e-15)
        _, rd_lo, swept = radius(t_l)
        psi_lo = angle(t_l, psi_b, swept)
        mean_d = r_eq + swept / t_l
        if n == 2:
            break
        t_s = t_b + t_l
        mean_r = (t_b * mean_c + t_l * mean_d) / t_s
        dpi = g * mean_r * t_s * (np.cos(psi0) - np.cos(psi_lo)) / (psi_lo - psi0)
        dpi_c = t_b / t_s * dpi
        pi_c, pi_d, pi_lo = (pi_td + 0.5 * dpi_c, pi_td + dpi_c + 0.5 * (dpi - dpi_c),
                             pi_td + dpi)
        rc_c, rc_d = mean_c, mean_d
        cg_c = (np.sin(psi_b) - np.sin(psi0)) / (psi_b - psi0)
        cg_d = (np.sin(psi_lo) - np.sin(psi_b)) / (psi_lo - psi_b)
    rotation = np.array([[np.sin(psi_lo), np.cos(psi_lo)], [np.cos(psi_lo), -np.sin(psi_lo)]])
    yd_lo, zd_lo = rotation @ np.array([rd_lo, pi_lo / r_lo])
    if zd_lo <= 0.0:
        return None
    return float(r_lo * np.cos(psi_lo) + zd_lo**2 / (2.0 * g)), float(yd_lo)


def baseline_deadbeat(apex: Apex, target: Apex, params: SlipParams, bounds: CommandBounds,
                      initial: Command | None) -> tuple[Command, float]:
    """SLSQP on the relative squared apex error with r_lo = l0; (command, residual)."""
    goal = np.array([target.height, target.speed])

    def cost(u: np.ndarray) -> float:
        out = baseline_next_apex(apex.height, apex.speed, u[0], u[1], bounds.rest_length,
                                 params)
        if out is None:
            return FAILED_COST
        return float(np.sum((np.array(out) / goal - 1.0) ** 2))

    box = [(bounds.angle_min, bounds.angle_max), (bounds.r_td_min, bounds.r_td_max)]
    x0 = (np.array([initial.angle, initial.r_td]) if initial is not None
          else np.array([np.mean(box[0]), np.mean(box[1])]))
    result = minimize(cost, x0, method="SLSQP", bounds=box,
                      options={"ftol": 1e-20, "maxiter": 200})
    command = Command(float(result.x[0]), float(result.x[1]), bounds.rest_length)
    return command, math.sqrt(min(cost(result.x), FAILED_COST))


def latencies(calls: list[Callable[[], object]], repeats: int = 1) -> list[float]:
    """Wall time of each call [s] (each call timed ``repeats`` times, the fastest kept)."""
    out = []
    for call in calls:
        best = math.inf
        for _ in range(repeats):
            start = time.perf_counter()
            call()
            best = min(best, time.perf_counter() - start)
        out.append(best)
    return out


def summary(times: list[float]) -> tuple[float, float]:
    """(median, 99th percentile) [s]."""
    ordered = sorted(times)
    return statistics.median(ordered), ordered[min(len(ordered) - 1,
                                                   int(0.99 * len(ordered)))]


def _row(name: str, times: list[float], extra: str = "") -> tuple[float, float]:
    median, p99 = summary(times)
    print(f"  {name:<34} median {median * 1e6:9.1f} us   p99 {p99 * 1e6:9.1f} us  {extra}")
    return median, p99


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench controller", description=__doc__)
    parser.add_argument("--reading", choices=("P6", "P3"), default="P6")
    parser.add_argument("--cases", type=int, default=200,
                        help="dead-beat problems per scenario for our solver (default 200)")
    parser.add_argument("--baseline-cases", type=int, default=40,
                        help="dead-beat problems per scenario for the baseline (default 40)")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    params = nominal_slip(args.reading)
    l0 = params.rest_length
    bounds = CommandBounds.for_leg(l0)
    rng = random.Random(args.seed)
    fmap = ApproximateMap(params)
    nominal = deadbeat_command(X_STAR, X_STAR, fmap, bounds=bounds).command

    inputs = [(X_STAR.height * (1.0 + rng.uniform(-0.1, 0.1)),
               X_STAR.speed * (1.0 + rng.uniform(-0.1, 0.1)),
               nominal.angle + math.radians(rng.uniform(-5.0, 5.0)),
               nominal.r_td * (1.0 + rng.uniform(-0.04, 0.04)), l0) for _ in range(400)]
    worst = 0.0
    for x in inputs:
        ours, theirs = fmap(*x), baseline_next_apex(*x, params)
        assert ours[2] is None and theirs is not None, (x, ours, theirs)
        worst = max(worst, abs(ours[0] / theirs[0] - 1.0), abs(ours[1] / theirs[1] - 1.0))
    print(f"approximate map V3, reading {args.reading}: {len(inputs)} strides around X*; "
          f"ours vs baseline max relative difference {worst:.1e}")
    maps = {v: ApproximateMap(params, v) for v in ("v0", "v1", "v3")}
    ours_map = {}
    for v, m in maps.items():
        ours_map[v] = _row(f"ours {v} next_apex (scalar)",
                           latencies([lambda m=m, x=x: m(*x) for x in inputs], repeats=20))
    _row("ours v3 predict (objects)",
         latencies([lambda x=x: fmap.predict(Apex(x[0], x[1]), Command(*x[2:]))
                    for x in inputs], repeats=20))
    base_map = _row("baseline v3 (numpy + brentq)",
                    latencies([lambda x=x: baseline_next_apex(*x, params) for x in inputs],
                              repeats=3))
    print(f"  map ratio (baseline / ours v3, median): {base_map[0] / ours_map['v3'][0]:.1f}")

    def targets(n: int) -> list[tuple[Apex, Apex]]:
        out = []
        for _ in range(n):
            target = Apex(rng.uniform(*TABLE2_HEIGHTS), rng.uniform(*TABLE2_SPEEDS))
            out.append((Apex(target.height * (1.0 + rng.uniform(-0.1, 0.1)),
                             target.speed * (1.0 + rng.uniform(-0.1, 0.1))), target))
        return out

    scenarios = {
        "warm": ("dead-beat solve, warm start (previous command at X*, apex within 10 % of X*)",
                 [(Apex(X_STAR.height * (1.0 + rng.uniform(-0.1, 0.1)),
                        X_STAR.speed * (1.0 + rng.uniform(-0.1, 0.1))), X_STAR)
                  for _ in range(args.cases)], nominal),
        "cold": ("dead-beat solve, cold (no initial command; Table 2 targets, apex within 10 %)",
                 targets(args.cases), None),
    }
    ratios = {}
    for key, (title, problems, initial) in scenarios.items():
        print(title)
        solutions = [deadbeat_command(a, t, fmap, bounds=bounds, initial=initial)
                     for a, t in problems]
        evaluations = statistics.mean(s.evaluations for s in solutions)
        mine = _row("ours (projected LM + Broyden)",
                    latencies([lambda a=a, t=t, u=initial: deadbeat_command(
                        a, t, fmap, bounds=bounds, initial=u) for a, t in problems], repeats=3),
                    f"max residual {max(s.residual for s in solutions):.1e}, "
                    f"{sum(s.feasible for s in solutions)}/{len(solutions)} dead-beat, "
                    f"{evaluations:.1f} map calls")
        sample = problems[:args.baseline_cases]
        residuals = [baseline_deadbeat(a, t, params, bounds, initial)[1] for a, t in sample]
        theirs = _row("baseline (SLSQP on numpy map)",
                      latencies([lambda a=a, t=t, u=initial: baseline_deadbeat(
                          a, t, params, bounds, u) for a, t in sample]),
                      f"max residual {max(residuals):.1e}, "
                      f"{sum(r <= 1e-8 for r in residuals)}/{len(residuals)} below 1e-8")
        ratios[key] = theirs[0] / mine[0]
        print(f"  solve ratio (baseline / ours, median): {ratios[key]:.1f}")
        if key == "warm":
            warm = mine
    map_ok = ours_map["v3"][0] < 20e-6
    solve_ok = warm[0] < 0.5e-3 and warm[1] < 2e-3
    print(f"targets: map evaluation < 20 us: {'met' if map_ok else 'NOT met'}; warm dead-beat "
          f"median < 0.5 ms and p99 < 2 ms: {'met' if solve_ok else 'NOT met'}")
    print(f"speedup: {ratios['warm']:.1f}")
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main(sys.argv[1:]))
