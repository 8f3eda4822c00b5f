"""Stride cost of the plants (SLIP, Slimpod) against the strongest standard tool.

The baseline integrates the same damped SLIP / SLIP-T stance with `scipy.integrate.solve_ivp`
(DOP853, rtol 1e-10, absolute tolerances scaled per component as the kernel's, Python event
functions for bottom, lift-off and the failure guards) and solves the flights in closed form,
as `slip.simulate_stride` does. Both are checked against the same baseline at rtol 2.3e-14 before
they are timed, so that the accuracies they are timed at are on the table.

Times are CPU time (`time.process_time`) per stride, the fastest of interleaved rounds (ours,
the bare kernel called from Python, the baseline), so that the other processes of a shared
machine cost wall time, not the figures. The baseline is timed at rtol 1e-10 and at our
accuracy (the loosest DOP853 rtol whose apex error is at most ours): at rtol 1e-10 it is two
orders of magnitude less accurate than the kernel, so the `speedup:` line is the baseline at our
accuracy over simulate_stride.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from pronk_ros.core import slimpod, slip
from pronk_ros.core.parameters import SlipParams, nominal_slimpod, nominal_slip
from pronk_ros.core.states import Apex, Command

L0 = nominal_slip().rest_length
#: Tolerance of the timed baseline and of the reference both are checked against.
BASELINE_RTOL = 1e-10
REFERENCE_RTOL = 2.3e-14  # just above scipy's floor of 100 machine epsilons
#: Tolerances tried, loosest first, for the baseline at our accuracy (the first whose apex error
#: is at most ours): ten a decade from 1e-11 to 1e-13, so that the one chosen is not much more
#: accurate than ours.
MATCHED_RTOLS = tuple(10.0 ** (-11.0 - i / 10.0) for i in range(21))
#: Targets of the report: SLIP stride [s] and speedup over the baseline.
SLIP_TARGET = 15e-6
SPEEDUP_TARGET = 300.0
#: Target of the report: Slimpod stride on the default (honest) contact [s].
SLIMPOD_TARGET = 100e-6


def cases() -> list[tuple[Apex, Command]]:
    """Strides around the seed's operating point X* = (0.195 m, 1.6 m/s) (physics.md E)."""
    out = []
    for height, speed in ((0.195, 1.6), (0.185, 1.35), (0.23, 1.8), (0.27, 1.95)):
        out.append((Apex(height, speed), Command(math.radians(19.82), 0.9219 * L0, L0)))
        out.append((Apex(height, speed), Command(math.radians(26.17), L0, L0, torque=7.0)))
    return out


def baseline_stride(apex: Apex, command: Command, params: SlipParams, *,
                    rtol: float = BASELINE_RTOL) -> Apex | None:
    """The same stride with solve_ivp DOP853 over the stance and the flights in closed form, as
    the kernel does; absolute tolerances rtol times the kernel's per-component scales (l0, 1,
    l0/t, 1/t with t = sqrt(m/k)). None if the stride fails."""
    m, k, b, g, l0 = (params.mass, params.stiffness, params.damping, params.gravity,
                      params.rest_length)
    theta, r_td, r_lo, tau = command.angle, command.r_td, command.r_lo, command.torque
    t_spring = math.sqrt(m / k)
    atol = rtol * np.array([l0, 1.0, l0 / t_spring, 1.0 / t_spring])

    def terminal(fun: Callable[[float, np.ndarray], float], direction: float) -> Callable:
        fun.terminal, fun.direction = True, direction  # type: ignore[attr-defined]
        return fun

    def stance(t: float, s: np.ndarray, rho: float) -> list[float]:
        r, psi, rd, psid = s
        return [rd, psid, r * psid**2 - k / m * (r - rho) - b / m * rd - g * math.cos(psi),
                (g * math.sin(psi) - 2.0 * rd * psid + tau / m / r) / r]

    z_td = r_td * math.cos(theta)
    if apex.height <= z_td:
        return None
    t_td = math.sqrt(2.0 * (apex.height - z_td) / g)
    yd, zd = apex.speed, -g * t_td
    psi = -theta
    state = [r_td, psi, yd * math.sin(psi) + zd * math.cos(psi),
             (yd * math.cos(psi) - zd * math.sin(psi)) / r_td]
    guards = [terminal(lambda t, s: s[0] - 0.2 * l0, -1.0),
              terminal(lambda t, s: math.cos(s[1]) - 0.05, -1.0)]
    phases = ((r_td, terminal(lambda t, s: s[2], 1.0)),
              (r_lo, terminal(lambda t, s: s[0] - r_lo, 1.0)))
    t = t_td
    for rho, event in phases:
        sol = solve_ivp(lambda t, s, rho=rho: stance(t, s, rho), (t, t + 10.0), state,
                        method="DOP853", rtol=rtol, atol=atol, events=[event, *guards])
        if not sol.t_events[0].size:
            return None
        t, state = sol.t_events[0][0], sol.y_events[0][0]
    r, psi, rd, psid = state
    yd_lo = rd * math.sin(psi) + r * psid * math.cos(psi)
    zd_lo = rd * math.cos(psi) - r * psid * math.sin(psi)
    if zd_lo <= 0.0:
        return None
    t_rise = zd_lo / g
    position = yd * t_td + r_td * math.sin(theta) + r * math.sin(psi) + yd_lo * t_rise
    return Apex(height=r * math.cos(psi) + 0.5 * zd_lo * t_rise, speed=yd_lo,
                position=apex.position + position, time=apex.time + t + t_rise)


def _kernel_at(apex: Apex, command: Command, params: SlipParams,
               rtol: float) -> tuple[float, float]:
    """(height, speed) of the stride kernel run at another tolerance than STANCE_RTOL."""
    out = np.empty(slip._N_OUT)
    slip._stride_kernel(apex.height, apex.speed, command.angle, command.r_td, command.r_lo,
                        command.torque, command.torque_law == "proportional", params.mass,
                        params.stiffness, params.damping, params.gravity, params.rest_length,
                        rtol, out, slip._NO_RECORDS, False)
    return out[slip._Z_APEX], out[slip._YD_APEX]


def cpu_per_stride(groups: dict[str, Callable[[Apex, Command], object]],
                   strides: list[tuple[Apex, Command]], min_time: float,
                   rounds: int = 3) -> dict[str, float]:
    """CPU time per stride [s] of each group, the fastest of ``rounds`` interleaved rounds; in
    each round every group cycles through the strides for at least ``min_time`` CPU seconds."""
    best = dict.fromkeys(groups, math.inf)
    for _ in range(rounds):
        for name, stride in groups.items():
            calls, start = 0, time.process_time()
            while True:
                for apex, command in strides:
                    stride(apex, command)
                calls += len(strides)
                elapsed = time.process_time() - start
                if elapsed >= min_time:
                    break
            best[name] = min(best[name], elapsed / calls)
    return best


def _relative_error(a: Apex, b: Apex) -> float:
    return max(abs(a.height - b.height) / abs(b.height), abs(a.speed - b.speed) / abs(b.speed))


def _without_numba(reading: str) -> str:
    """The SLIP stride timed with NUMBA_DISABLE_JIT=1 in a fresh interpreter."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    done = subprocess.run([sys.executable, "-m", "pronk_ros.bench.plants", "--slip-only",
                           "--reading", reading], env=env, capture_output=True, text=True,
                          check=False)
    return done.stdout.strip() or done.stderr.strip().splitlines()[-1]


def main(argv: list[str], figures: dict[str, float] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench plants", description=__doc__)
    parser.add_argument("--reading", choices=("P6", "P3"), default="P6")
    parser.add_argument("--min-time", type=float, default=0.5,
                        help="CPU seconds per timing round of the fast plants (default 0.5)")
    parser.add_argument("--rounds", type=int, default=3,
                        help="interleaved timing rounds (default 3)")
    parser.add_argument("--skip-without-numba", action="store_true",
                        help="do not time the pure-Python (NUMBA_DISABLE_JIT=1) SLIP kernel")
    parser.add_argument("--skip-slimpod", action="store_true", help="do not time the Slimpod")
    parser.add_argument("--slip-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    figures = {} if figures is None else figures
    params = nominal_slip(args.reading)
    strides = cases()
    if args.slip_only:
        per = cpu_per_stride({"slip": lambda a, c: slip.simulate_stride(a, c, params)},
                             strides, min(args.min_time, 0.2), 1)["slip"]
        print(f"{1.0 / per:10.0f} strides/s  ({per * 1e6:9.1f} us/stride)")
        return 0

    print(f"SLIP stride, reading {args.reading} (k = {params.stiffness:g} N/m, "
          f"b = {params.damping:g} N s/m), {len(strides)} strides around X*")
    reference = [baseline_stride(a, c, params, rtol=REFERENCE_RTOL) for a, c in strides]
    ours = [slip.simulate_stride(a, c, params).next_apex for a, c in strides]
    base = [baseline_stride(a, c, params) for a, c in strides]
    if any(x is None for x in (*reference, *ours, *base)):
        print("error: a benchmark stride failed", file=sys.stderr)
        return 1
    err_ours = max(_relative_error(x, r) for x, r in zip(ours, reference, strict=True))
    err_base = max(_relative_error(x, r) for x, r in zip(base, reference, strict=True))
    print(f"  max relative apex error (z, y_dot) vs DOP853 rtol {REFERENCE_RTOL:g}:")
    print(f"    slip.simulate_stride (DOP853, rtol {slip.STANCE_RTOL:g}) {err_ours:.2e}")
    print(f"    baseline DOP853 rtol {BASELINE_RTOL:g}               {err_base:.2e}")
    matched_rtol, err_at_ours = MATCHED_RTOLS[-1], math.inf
    for matched_rtol in MATCHED_RTOLS:
        at_ours = [baseline_stride(a, c, params, rtol=matched_rtol) for a, c in strides]
        if any(x is None for x in at_ours):
            continue
        err_at_ours = max(_relative_error(x, r) for x, r in zip(at_ours, reference, strict=True))
        if err_at_ours <= err_ours:
            break
    tightest = [baseline_stride(a, c, params, rtol=MATCHED_RTOLS[-1]) for a, c in strides]
    err_tightest = max(_relative_error(x, r) if x is not None else math.inf
                       for x, r in zip(tightest, reference, strict=True))
    print(f"    baseline DOP853 rtol {MATCHED_RTOLS[-1]:g} (the tightest tried) "
          f"{err_tightest:.2e}" + ("  (ours is less accurate)" if err_ours > err_tightest
                                  else ""))
    model = slip.model_vector(params)
    matched = [_kernel_at(a, c, params, BASELINE_RTOL) for a, c in strides]
    err_matched = max(max(abs(m[0] / r.height - 1.0), abs(m[1] / r.speed - 1.0))
                      for m, r in zip(matched, reference, strict=True))
    per = cpu_per_stride({
        "slip": lambda a, c: slip.simulate_stride(a, c, params),
        "kernel": lambda a, c: slip.next_apex_kernel(a.height, a.speed, c.angle, c.r_td,
                                                     c.r_lo, c.torque, model),
        "matched": lambda a, c: _kernel_at(a, c, params, BASELINE_RTOL),
        "baseline": lambda a, c: baseline_stride(a, c, params),
        "at_ours": lambda a, c: baseline_stride(a, c, params, rtol=matched_rtol)},
        strides, args.min_time, args.rounds)
    ratio = per["baseline"] / per["slip"]
    ratio_at_ours = per["at_ours"] / per["slip"]
    print("  CPU time per stride, fastest of interleaved rounds:")
    print(f"    slip.simulate_stride:   {per['slip'] * 1e6:9.2f} us  "
          f"({1.0 / per['slip']:8.0f} strides/s)")
    print(f"    its kernel from Python: {per['kernel'] * 1e6:9.2f} us  "
          f"(wrapper / kernel {per['slip'] / per['kernel']:.2f})")
    print(f"    baseline:               {per['baseline'] * 1e6:9.2f} us")
    print(f"    (not the default) the kernel at the baseline's rtol {BASELINE_RTOL:g}: "
          f"{per['matched'] * 1e6:.2f} us, apex error {err_matched:.2e}, "
          f"baseline / it {per['baseline'] / per['matched']:.1f}")
    print(f"  baseline at our accuracy (DOP853 rtol {matched_rtol:g}, apex error "
          f"{err_at_ours:.2e}): {per['at_ours'] * 1e6:.2f} us, it / slip {ratio_at_ours:.1f}")
    print(f"  ratio (baseline at rtol {BASELINE_RTOL:g} / slip): {ratio:.1f}")
    figures.update(slip_stride_us=per["slip"] * 1e6, slip_kernel_us=per["kernel"] * 1e6,
                   slip_baseline_us=per["baseline"] * 1e6, slip_error=err_ours,
                   slip_baseline_error=err_base, slip_speedup=ratio,
                   slip_baseline_tightest_error=err_tightest,
                   slip_kernel_at_baseline_rtol_us=per["matched"] * 1e6,
                   slip_kernel_at_baseline_rtol_error=err_matched,
                   slip_baseline_at_our_accuracy_rtol=matched_rtol,
                   slip_baseline_at_our_accuracy_us=per["at_ours"] * 1e6,
                   slip_baseline_at_our_accuracy_error=err_at_ours,
                   slip_speedup_at_our_accuracy=ratio_at_ours)
    if not args.skip_without_numba:
        print(f"  slip without numba (NUMBA_DISABLE_JIT=1): {_without_numba(args.reading)}")

    slimpod_us = math.nan
    if not args.skip_slimpod:
        anchor = nominal_slimpod(args.reading)
        print(f"Slimpod stride, reading {args.reading}, same strides, per contact model "
              f"(CPU time, fastest of {args.rounds} interleaved rounds):")
        models = dict(slimpod.CONTACT_MODELS)
        models.update({f"{name}+rk4": dataclasses.replace(options, tolerance=None)
                       for name, options in slimpod.CONTACT_MODELS.items()})
        per_model = cpu_per_stride(
            {name: lambda a, c, o=options: slimpod.simulate_stride(a, c, anchor, options=o)
             for name, options in models.items()}, strides, args.min_time, args.rounds)
        for name, options in models.items():
            results = [slimpod.simulate_stride(a, c, anchor, options=options)
                       for a, c in strides]
            failed = sum(not r.ok for r in results)
            rhs = sum(r.diagnostics["rhs_evaluations"] for r in results) / len(results)
            per_anchor = per_model[name]
            print(f"  {name:<14} {1.0 / per_anchor:8.0f} strides/s  ({per_anchor * 1e6:8.1f} "
                  f"us/stride; {rhs:.0f} right-hand sides per stride, {failed} of "
                  f"{len(strides)} fail)")
            figures[f"slimpod_{name.replace('+', '_')}_stride_us"] = per_anchor * 1e6
        print(f"  (default: adaptive Bogacki-Shampine 3(2) at tolerance "
              f"{slimpod.DEFAULT_OPTIONS.tolerance:g}; +rk4: the fixed-step RK4 ablation, "
              f"SlimpodOptions(tolerance=None))")
        default = next(n for n, o in models.items() if o == slimpod.DEFAULT_OPTIONS)
        slimpod_us = per_model[default] * 1e6
        figures["slimpod_stride_us"] = slimpod_us
        figures["slimpod_rk4_over_default"] = per_model[f"{default}+rk4"] / per_model[default]
        print(f"  rk4 / default ({default}): {figures['slimpod_rk4_over_default']:.2f}")
    met = {"SLIP stride <= 15 us": per["slip"] <= SLIP_TARGET,
           "SLIP >= 300x DOP853 at our accuracy": ratio_at_ours >= SPEEDUP_TARGET}
    if not args.skip_slimpod:
        met[f"Slimpod stride ({default}) <= 100 us"] = slimpod_us <= SLIMPOD_TARGET * 1e6
    print("targets: " + "; ".join(f"{name}: {'met' if ok else 'NOT met'}"
                                  for name, ok in met.items()))
    figures["speedup"] = ratio_at_ours
    print(f"speedup: {ratio_at_ours:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
