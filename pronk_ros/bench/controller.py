"""Approximate-map evaluation and dead-beat solve cost against scipy on the same map.

The baseline solves each dead-beat problem with `scipy.optimize.least_squares` (trust-region
reflective, box bounds, forward-difference Jacobian) on the same compiled V3 map, in the same
scaled unknowns (theta_td [rad], r_td [l0]) from the same start, with tolerances (1e-12) at
which its residuals match ours; a failed stride scores a large constant residual. An independent
numpy/brentq transcription of the V3 closed form checks the map's values first (not timed).

Times are the CPU time of the calling thread (`time.thread_time`), so that other processes
and threads cost wall time, not the figures. The dead-beat solves are timed call by call in
interleaved rounds (ours on every problem, then the baseline on the same problems, the order
swapped every other round), and each call keeps its fastest round: many rounds, since a
baseline call is ~100 times longer and meets more interruptions. The `speedup:` line is the
baseline's median over ours on the same problems for the controller's use: warm-started from the
previous stride's command with the measured apex up to 10 % off the target; the spread of the
ratio over the rounds (each round's medians alone) is printed beside it.
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
import time
from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq, least_squares

from pronk_ros.core.approximate_map import ApproximateMap
from pronk_ros.core.controllable_region import TABLE2_HEIGHTS, TABLE2_SPEEDS
from pronk_ros.core.deadbeat import CommandBounds, deadbeat_command
from pronk_ros.core.parameters import SlipParams, nominal_slip
from pronk_ros.core.states import Apex, Command

X_STAR = Apex(0.195, 1.6)
FAILED_RESIDUAL = 1e3
#: least_squares' ftol, xtol and gtol: its residuals then match ours (a few 1e-12).
BASELINE_TOL = 1e-12
#: Targets of the report: V3 map call, warm solve median and p99 [s], solve speedup.
MAP_TARGET = 5e-6
WARM_MEDIAN_TARGET = 100e-6
WARM_P99_TARGET = 200e-6
SPEEDUP_TARGET = 100.0


def independent_next_apex(z_a: float, yd_a: float, theta: float, r_td: float, r_lo: float,
                          params: SlipParams) -> tuple[float, float] | None:
    """The V3 map transcribed with numpy and brentq (physics.md C); None for a failed stride."""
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


def least_squares_deadbeat(apex: Apex, target: Apex, fmap: ApproximateMap,
                           bounds: CommandBounds,
                           initial: Command | None) -> tuple[Command, float]:
    """TRF least squares on the relative apex errors with r_lo = l0; (command, residual)."""
    l0 = bounds.rest_length

    def residuals(x: np.ndarray) -> list[float]:
        z, yd, failure = fmap.next_apex(apex.height, apex.speed, float(x[0]),
                                        float(x[1]) * l0, l0)
        if failure is not None:
            return [FAILED_RESIDUAL, FAILED_RESIDUAL]
        return [(z - target.height) / target.height, (yd - target.speed) / target.speed]

    lo = [bounds.angle_min, bounds.r_td_min / l0]
    hi = [bounds.angle_max, bounds.r_td_max / l0]
    x0 = ([min(max(v, a), b) for v, a, b in zip((initial.angle, initial.r_td / l0), lo, hi,
                                               strict=True)]
          if initial is not None else [0.5 * (a + b) for a, b in zip(lo, hi, strict=True)])
    result = least_squares(residuals, x0, bounds=(lo, hi), method="trf", ftol=BASELINE_TOL,
                           xtol=BASELINE_TOL, gtol=BASELINE_TOL, max_nfev=200)
    command = Command(float(result.x[0]), float(result.x[1]) * l0, l0)
    return command, math.hypot(*residuals(result.x))


def interleaved_cpu_times(ours: list[Callable[[], object]],
                          theirs: list[Callable[[], object]],
                          rounds: int) -> tuple[list[float], list[float], list[float]]:
    """Thread CPU time of every call [s], the fastest of ``rounds`` rounds, of ours and of the
    baseline (on the first ``len(theirs)`` of the same problems), and each round's ratio of the
    baseline's median over ours (on those problems). Each round runs all of ours and then all of
    the baseline's calls, or the other way round in every other round (each side's caches warm
    from its own calls: ours right after a baseline call costs ~10 us more)."""
    best = [[math.inf] * len(ours), [math.inf] * len(theirs)]
    ratios = []
    clock = time.thread_time
    for n in range(rounds):
        times: list[list[float]] = [[], []]
        for side in (0, 1) if n % 2 == 0 else (1, 0):
            for call in (ours, theirs)[side]:
                start = clock()
                call()
                times[side].append(clock() - start)
            best[side] = [min(a, b) for a, b in zip(best[side], times[side], strict=True)]
        ratios.append(statistics.median(times[1]) / statistics.median(times[0][:len(theirs)]))
    return best[0], best[1], ratios


def cpu_time_per_call(calls: list[Callable[[], object]], rounds: int, cycles: int) -> float:
    """Thread CPU time per call [s] of ``calls`` cycled ``cycles`` times, the fastest of
    ``rounds``."""
    best = math.inf
    for _ in range(rounds):
        start = time.thread_time()
        for _ in range(cycles):
            for call in calls:
                call()
        best = min(best, (time.thread_time() - start) / (cycles * len(calls)))
    return best


def summary(times: list[float]) -> tuple[float, float]:
    """(median, 99th percentile) [s]."""
    ordered = sorted(times)
    return statistics.median(ordered), ordered[min(len(ordered) - 1,
                                                   int(0.99 * len(ordered)))]


def _row(name: str, times: list[float], extra: str = "") -> tuple[float, float]:
    median, p99 = summary(times)
    print(f"  {name:<34} median {median * 1e6:9.1f} us   p99 {p99 * 1e6:9.1f} us  {extra}")
    return median, p99


def main(argv: list[str], figures: dict[str, float] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench controller", description=__doc__)
    parser.add_argument("--reading", choices=("P6", "P3"), default="P6")
    parser.add_argument("--cases", type=int, default=200,
                        help="dead-beat problems per scenario for our solver (default 200)")
    parser.add_argument("--baseline-cases", type=int, default=40,
                        help="of those, problems the baseline also solves (default 40)")
    parser.add_argument("--rounds", type=int, default=12,
                        help="interleaved timing rounds (default 12)")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    figures = {} if figures is None else figures
    params = nominal_slip(args.reading)
    l0 = params.rest_length
    bounds = CommandBounds.for_leg(l0)
    rng = random.Random(args.seed)
    fmap = ApproximateMap(params)
    nominal = deadbeat_command(X_STAR, X_STAR, fmap, bounds=bounds).command

    inputs = [(X_STAR.height * (1.0 + rng.uniform(-0.1, 0.1)),
               X_STAR.speed * (1.0 + rng.uniform(-0.1, 0.1)),
               nominal.angle + math.radians(rng.uniform(-5.0, 5.0)),
               nominal.r_td * (1.0 + rng.uniform(-0.04, 0.04)), l0) for _ in range(100)]
    worst = 0.0
    for x in inputs:
        ours, theirs = fmap(*x), independent_next_apex(*x, params)
        assert ours[2] is None and theirs is not None, (x, ours, theirs)
        worst = max(worst, abs(ours[0] / theirs[0] - 1.0), abs(ours[1] / theirs[1] - 1.0))
    print(f"approximate map, reading {args.reading}: {len(inputs)} strides around X*; "
          f"V3 vs an independent numpy/brentq transcription: max relative difference "
          f"{worst:.1e}")
    for variant in ("v0", "v1", "v3"):
        m = ApproximateMap(params, variant)
        per_call = cpu_time_per_call([lambda m=m, x=x: m(*x) for x in inputs], args.rounds,
                                     20)
        figures[f"map_{variant}_us"] = per_call * 1e6
        print(f"  {variant} next_apex from Python: {per_call * 1e6:7.2f} us per call (CPU)")
    per_predict = cpu_time_per_call(
        [lambda x=x: fmap.predict(Apex(x[0], x[1]), Command(*x[2:])) for x in inputs],
        args.rounds, 5)
    figures["map_v3_predict_us"] = per_predict * 1e6
    print(f"  v3 predict (objects, passes):  {per_predict * 1e6:7.2f} us per call (CPU)")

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
    for key, (title, problems, initial) in scenarios.items():
        print(title)
        solutions = [deadbeat_command(a, t, fmap, bounds=bounds, initial=initial)
                     for a, t in problems]
        sample = problems[:args.baseline_cases]
        baseline = [least_squares_deadbeat(a, t, fmap, bounds, initial) for a, t in sample]
        times, baseline_times, round_ratios = interleaved_cpu_times(
            [lambda a=a, t=t, u=initial: deadbeat_command(a, t, fmap, bounds=bounds, initial=u)
             for a, t in problems],
            [lambda a=a, t=t, u=initial: least_squares_deadbeat(a, t, fmap, bounds, u)
             for a, t in sample], args.rounds)
        evaluations = statistics.mean(s.evaluations for s in solutions)
        mine = _row("ours (compiled projected LM)", times,
                    f"max residual {max(s.residual for s in solutions):.1e}, "
                    f"{sum(s.feasible for s in solutions)}/{len(solutions)} dead-beat, "
                    f"{evaluations:.1f} map calls")
        residuals = [r for _, r in baseline]
        theirs = _row("least_squares TRF, same map", baseline_times,
                      f"max residual {max(residuals):.1e}, "
                      f"{sum(r <= 1e-8 for r in residuals)}/{len(residuals)} below 1e-8")
        ours_sample = summary(times[:len(sample)])[0]
        ratio = theirs[0] / ours_sample
        print(f"  ratio (least_squares / ours, median over the same {len(sample)} problems, "
              f"fastest of {args.rounds} rounds per call): {ratio:.1f}; single rounds "
              f"{min(round_ratios):.1f}-{max(round_ratios):.1f} "
              f"(median {statistics.median(round_ratios):.1f})")
        figures.update({f"{key}_median_us": mine[0] * 1e6, f"{key}_p99_us": mine[1] * 1e6,
                        f"{key}_baseline_median_us": theirs[0] * 1e6, f"{key}_speedup": ratio,
                        f"{key}_speedup_round_min": min(round_ratios),
                        f"{key}_speedup_round_max": max(round_ratios)})
    met = {"map V3 <= 5 us": figures["map_v3_us"] <= MAP_TARGET * 1e6,
           "warm median <= 100 us": figures["warm_median_us"] <= WARM_MEDIAN_TARGET * 1e6,
           "warm p99 <= 200 us": figures["warm_p99_us"] <= WARM_P99_TARGET * 1e6,
           "speedup >= 100": figures["warm_speedup"] >= SPEEDUP_TARGET}
    print("targets: " + "; ".join(f"{name}: {'met' if ok else 'NOT met'}"
                                  for name, ok in met.items()))
    figures["speedup"] = figures["warm_speedup"]
    print(f"speedup: {figures['speedup']:.1f}")
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main(sys.argv[1:]))
