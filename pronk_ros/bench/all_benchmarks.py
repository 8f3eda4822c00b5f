"""Every quick benchmark in one run, and their figures as JSON for comparing commits.

Runs `pronk bench plants`, `controller`, `ros` and `sweep` (the ones this checkout has) with
options that keep the whole run under three minutes on the project's 2-core machine, prints
each as it runs, and writes one JSON file: the commit, the time, the machine's load, and per
benchmark its figures (those it reports, at least its `speedup:`). Compare two such files to see
what a commit changed; ratios are from the same run, absolute figures depend on the load.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import inspect
import io
import json
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

#: Benchmark -> options of its quick run, in the order they run.
QUICK: dict[str, list[str]] = {
    "plants": ["--min-time", "0.2", "--skip-without-numba"],
    "controller": ["--cases", "100", "--baseline-cases", "30"],
    "ros": ["--strides", "300"],
    "sweep": [],
}
SPEEDUP = re.compile(r"^speedup:\s*([-+0-9.eE]+|nan|inf)", re.MULTILINE)


class _Tee(io.TextIOBase):
    """Writes to the terminal and keeps a copy."""

    def __init__(self, terminal: io.TextIOBase) -> None:
        self.terminal = terminal
        self.copy = io.StringIO()

    def write(self, text: str) -> int:
        self.terminal.write(text)
        return self.copy.write(text)

    def flush(self) -> None:
        self.terminal.flush()


def _commit() -> str:
    done = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, check=False, cwd=Path(__file__).resolve().parent)
    return done.stdout.strip() or "unknown"


def run_benchmark(name: str, argv: list[str]) -> tuple[int, dict[str, float], float]:
    """(exit status, figures, wall seconds) of one benchmark; its output goes to stdout."""
    module = importlib.import_module(f"pronk_ros.bench.{name}")
    figures: dict[str, float] = {}
    tee = _Tee(sys.stdout)  # type: ignore[arg-type]
    start = time.perf_counter()
    with contextlib.redirect_stdout(tee):
        if "figures" in inspect.signature(module.main).parameters:
            status = int(module.main(argv, figures))
        else:
            status = int(module.main(argv))
    if "speedup" not in figures:
        found = SPEEDUP.findall(tee.copy.getvalue())
        if found:
            figures["speedup"] = float(found[-1])
    return status, figures, time.perf_counter() - start


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench all", description=__doc__)
    parser.add_argument("--json", default="bench.json", metavar="PATH",
                        help="where to write the figures (default bench.json)")
    parser.add_argument("--only", nargs="+", choices=sorted(QUICK), metavar="NAME",
                        help="run only these benchmarks")
    args = parser.parse_args(argv)
    names = [n for n in QUICK if args.only is None or n in args.only]
    report: dict[str, object] = {
        "commit": _commit(), "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "cpus": os.cpu_count(), "load_average_before": list(os.getloadavg()),
        "python": platform.python_version(), "benchmarks": {}}
    results: dict[str, object] = {}
    status = 0
    start = time.perf_counter()
    for name in names:
        if importlib.util.find_spec(f"pronk_ros.bench.{name}") is None:
            print(f"== {name}: not in this checkout, skipped")
            continue
        print(f"== pronk bench {name} {' '.join(QUICK[name])}", flush=True)
        code, figures, seconds = run_benchmark(name, QUICK[name])
        results[name] = {"status": code, "seconds": round(seconds, 2), "figures": figures}
        status = status or code
    report["benchmarks"] = results
    report["load_average_after"] = list(os.getloadavg())
    report["seconds"] = round(time.perf_counter() - start, 2)
    path = Path(args.json)
    path.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(f"== {len(results)} benchmarks in {report['seconds']:.0f} s; figures written to "
          f"{path}")
    for name, result in results.items():
        speedup = result["figures"].get("speedup")  # type: ignore[index]
        print(f"  {name:<12} speedup {speedup if speedup is not None else 'n/a'}")
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
