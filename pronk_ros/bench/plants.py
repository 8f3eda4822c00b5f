"""Stride throughput of the plants (SLIP, Slimpod) against a straightforward solve_ivp baseline.

The baseline integrates the same damped SLIP / SLIP-T stride with `scipy.integrate.solve_ivp`
(RK45, rtol 1e-9) over flight and stance with Python event functions. Both are checked against
a DOP853 reference at rtol 1e-13 on the same strides before they are timed.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from pronk_ros.core import slip
from pronk_ros.core.parameters import SlipParams, nominal_slimpod, nominal_slip
from pronk_ros.core.states import Apex, Command

L0 = nominal_slip().rest_length


def cases() -> list[tuple[Apex, Command]]:
    """Strides around the seed's operating point X* = (0.195 m, 1.6 m/s) (physics.md E)."""
    out = []
    for height, speed in ((0.195, 1.6), (0.185, 1.35), (0.23, 1.8), (0.27, 1.95)):
        out.append((Apex(height, speed), Command(math.radians(19.82), 0.9219 * L0, L0)))
        out.append((Apex(height, speed), Command(math.radians(26.17), L0, L0, torque=7.0)))
    return out


def baseline_stride(apex: Apex, command: Command, params: SlipParams, *, method: str = "RK45",
                    rtol: float = 1e-9, atol: float = 1e-12) -> Apex | None:
    """The same stride with solve_ivp everywhere (flight included); None if it fails."""
    m, k, b, g, l0 = (params.mass, params.stiffness, params.damping, params.gravity,
                      params.rest_length)
    theta, r_td, r_lo, tau = command.angle, command.r_td, command.r_lo, command.torque
    opts = {"method": method, "rtol": rtol, "atol": atol}

    def terminal(fun: Callable[[float, np.ndarray], float], direction: float) -> Callable:
        fun.terminal, fun.direction = True, direction  # type: ignore[attr-defined]
        return fun

    def flight(t: float, s: np.ndarray) -> list[float]:
        return [s[2], s[3], 0.0, -g]

    def stance(t: float, s: np.ndarray, rho: float) -> list[float]:
        r, psi, rd, psid = s
        return [rd, psid, r * psid**2 - k / m * (r - rho) - b / m * rd - g * math.cos(psi),
                (g * math.sin(psi) - 2.0 * rd * psid + tau / m / r) / r]

    z_td = r_td * math.cos(theta)
    if apex.height <= z_td:
        return None
    touchdown = terminal(lambda t, s: s[1] - z_td, -1.0)
    sol = solve_ivp(flight, (0.0, 10.0), [0.0, apex.height, apex.speed, 0.0],
                    events=touchdown, **opts)
    if not sol.t_events[0].size:
        return None
    t, (y, _, yd, zd) = sol.t_events[0][0], sol.y_events[0][0]
    toe, psi = y + r_td * math.sin(theta), -theta
    state = [r_td, psi, yd * math.sin(psi) + zd * math.cos(psi),
             (yd * math.cos(psi) - zd * math.sin(psi)) / r_td]
    guards = [terminal(lambda t, s: s[0] - 0.2 * l0, -1.0),
              terminal(lambda t, s: math.cos(s[1]) - 0.05, -1.0)]
    phases = ((r_td, terminal(lambda t, s: s[2], 1.0)),
              (r_lo, terminal(lambda t, s: s[0] - r_lo, 1.0)))
    for rho, event in phases:
        sol = solve_ivp(lambda t, s, rho=rho: stance(t, s, rho), (t, t + 10.0), state,
                        events=[event, *guards], **opts)
        if not sol.t_events[0].size:
            return None
        t, state = sol.t_events[0][0], sol.y_events[0][0]
    r, psi, rd, psid = state
    velocity = [rd * math.sin(psi) + r * psid * math.cos(psi),
                rd * math.cos(psi) - r * psid * math.sin(psi)]
    if velocity[1] <= 0.0:
        return None
    apex_event = terminal(lambda t, s: s[3], -1.0)
    sol = solve_ivp(flight, (t, t + 10.0), [toe + r * math.sin(psi), r * math.cos(psi),
                                           *velocity], events=apex_event, **opts)
    t, (y, z, yd, _) = sol.t_events[0][0], sol.y_events[0][0]
    return Apex(height=z, speed=yd, position=apex.position + y, time=apex.time + t)


def per_stride(strides: list[tuple[Apex, Command]],
               stride: Callable[[Apex, Command], object], min_time: float) -> float:
    """Best of three rounds of the wall time per stride [s]; each round cycles through the
    strides for at least min_time seconds."""
    best = math.inf
    for _ in range(3):
        calls, start = 0, time.perf_counter()
        while True:
            for apex, command in strides:
                stride(apex, command)
            calls += len(strides)
            elapsed = time.perf_counter() - start
            if elapsed >= min_time:
                break
        best = min(best, elapsed / calls)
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


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench plants", description=__doc__)
    parser.add_argument("--reading", choices=("P6", "P3"), default="P6")
    parser.add_argument("--min-time", type=float, default=0.5,
                        help="seconds per timing round of the fast plants (default 0.5)")
    parser.add_argument("--skip-without-numba", action="store_true",
                        help="do not time the pure-Python (NUMBA_DISABLE_JIT=1) SLIP kernel")
    parser.add_argument("--slip-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    params = nominal_slip(args.reading)
    strides = cases()
    if args.slip_only:
        per = per_stride(strides, lambda a, c: slip.simulate_stride(a, c, params),
                         min(args.min_time, 0.2))
        print(f"{1.0 / per:10.0f} strides/s  ({per * 1e6:9.1f} us/stride)")
        return 0

    print(f"SLIP stride, reading {args.reading} (k = {params.stiffness:g} N/m, "
          f"b = {params.damping:g} N s/m), {len(strides)} strides around X*")
    reference = [baseline_stride(a, c, params, method="DOP853", rtol=1e-13, atol=1e-15)
                 for a, c in strides]
    ours = [slip.simulate_stride(a, c, params).next_apex for a, c in strides]
    base = [baseline_stride(a, c, params) for a, c in strides]
    if any(x is None for x in (*reference, *ours, *base)):
        print("error: a benchmark stride failed", file=sys.stderr)
        return 1
    err_ours = max(_relative_error(x, r) for x, r in zip(ours, reference, strict=True))
    err_base = max(_relative_error(x, r) for x, r in zip(base, reference, strict=True))
    agree = max(_relative_error(x, r) for x, r in zip(ours, base, strict=True))
    print("  max relative apex error (z, y_dot) vs DOP853 rtol 1e-13:")
    print(f"    slip.simulate_stride    {err_ours:.2e}")
    print(f"    baseline RK45 rtol 1e-9 {err_base:.2e}")
    print(f"  apex agreement slip vs baseline: {agree:.2e}")

    per_ours = per_stride(strides, lambda a, c: slip.simulate_stride(a, c, params),
                          args.min_time)
    per_base = per_stride(strides, lambda a, c: baseline_stride(a, c, params), args.min_time)
    ratio = per_base / per_ours
    print(f"  slip (numba):  {1.0 / per_ours:10.0f} strides/s  ({per_ours * 1e6:9.1f} us/stride)")
    print(f"  baseline:      {1.0 / per_base:10.0f} strides/s  ({per_base * 1e6:9.1f} us/stride)")
    print(f"  ratio: {ratio:.1f}x")
    if not args.skip_without_numba:
        print(f"  slip without numba (NUMBA_DISABLE_JIT=1): {_without_numba(args.reading)}")

    if importlib.util.find_spec("pronk_ros.core.slimpod") is None:
        print("Slimpod stride: pronk_ros.core.slimpod not available yet, skipped")
    else:
        slimpod = importlib.import_module("pronk_ros.core.slimpod")
        anchor = nominal_slimpod(args.reading)
        results = [slimpod.simulate_stride(a, c, anchor) for a, c in strides]
        failed = sum(not r.ok for r in results)
        per = per_stride(strides, lambda a, c: slimpod.simulate_stride(a, c, anchor),
                         args.min_time)
        print(f"Slimpod stride, reading {args.reading}, same strides ({failed} of "
              f"{len(strides)} fail on the anchor):")
        print(f"  slimpod:       {1.0 / per:10.0f} strides/s  ({per * 1e6:9.1f} us/stride)")
    print(f"speedup: {ratio:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
