"""Sweep throughput: strides/s on 1 worker, the local process pool and a 2-worker Dask cluster.

The workload is the Monte Carlo study's own task (one miscalibrated closed-loop run on the
Slimpod, `core.studies.miscalibration_task`), ``--tasks`` of them of ``--strides`` strides. All
three engines are started first and warmed up (their workers import and JIT-compile on a few
tasks, not timed); the timed sweep then goes through `SweepEngine.map` with the engines' own
chunking, ``--repeats`` times round-robin (serial, pool, Dask, serial, ...) so that a change of
the machine's load hits all three alike, and the best time of each is kept. The baseline is the
serial engine in this process, in the same run; parallel efficiency = serial time / (workers x
parallel time). Scheduling overhead per task is the wall time per task of a sweep of
no-op tasks submitted one per scheduling unit (one ``submit`` each). The projection of the full
Monte Carlo study (`StudySettings()`: 2 x samples runs of the full sweep length) uses the
measured cost per stride and the Dask overhead per chunk, with the engine's chunking rule:
wall(W) = ceil(chunks / W) x (chunk x run cost + overhead). The load average is printed
beside: the machine may be shared.

``--suite NAME...`` instead runs those experiments (``all``: every one, as `pronk experiments
all`; ``--quick`` sizes unless ``--full``; on both plants unless ``--plant``) through the process
pool and a Dask LocalCluster at the same worker count, each engine started afresh, in
``--order``, ``--repeats`` rounds interleaved (a change of load hits both engines), and once
through the serial engine (in the first round: the reference results). Each round prints its
wall time with and without starting the engine, its CPU time (this process and the engine's
workers: the cost that a busy shared machine does not blur) and the load average; then each
engine's best, its chunks and their mean wall time, Dask's cost over the pool (best of the
rounds, and CPU summed over all rounds), and whether every result file (JSON, NetCDF variables)
equals the serial run's.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pronk_ros.core.experiments import ExperimentSettings
from pronk_ros.core.scenario import PLANTS, load_scenario
from pronk_ros.core.studies import (
    RUN_FIELDS,
    StudySettings,
    miscalibration_task,
    miscalibration_tasks,
)
from pronk_ros.sweep.engine import (
    ENGINES,
    EngineOptions,
    SweepEngine,
    chunk_size,
    identical,
    open_engine,
)

STRIDES = RUN_FIELDS.index("strides")


def noop(task: int) -> int:
    """A task that does nothing (the overhead measurement)."""
    return task


def _timed(engine: SweepEngine, tasks: list[Any]) -> tuple[float, list[Any]]:
    start = time.perf_counter()
    results = engine.map(miscalibration_task, tasks, description="timed")
    return time.perf_counter() - start, results


def _overhead(submit: Callable[[int], Any], collect: Callable[[list[Any]], Any],
              count: int) -> float:
    collect([submit(i) for i in range(min(count, 20))])
    start = time.perf_counter()
    collect([submit(i) for i in range(count)])
    return (time.perf_counter() - start) / count


def _result_files(root: Path) -> dict[str, bytes]:
    """Every result of a suite's output: JSON text and each NetCDF variable's bytes."""
    from pronk_ros.sweep.datasets import read_dataset

    found: dict[str, bytes] = {}
    for path in sorted(root.rglob("*.json")):
        found[str(path.relative_to(root))] = path.read_bytes()
    for path in sorted(root.rglob("*.nc")):
        dataset = read_dataset(path)
        for name in dataset.variables:
            found[f"{path.relative_to(root)}:{name}"] = dataset[name].values.tobytes()
    return found


def _cpu_seconds() -> tuple[float, float]:
    """CPU time of this process (every thread: the local Dask scheduler and nannies too) and of
    its descendants: the finished children (the pool's workers, once stopped) and every live
    descendant with what it reaped (the local cluster's fork server and its workers)."""
    import psutil

    own, children = (resource.getrusage(who) for who in (resource.RUSAGE_SELF,
                                                          resource.RUSAGE_CHILDREN))
    live = 0.0
    for process in psutil.Process().children(recursive=True):
        try:
            times = process.cpu_times()
        except psutil.NoSuchProcess:
            continue
        live += times.user + times.system + times.children_user + times.children_system
    return own.ru_utime + own.ru_stime, children.ru_utime + children.ru_stime + live


def suite_comparison(names: list[str], plants: tuple[str, ...], workers: int,
                     engines: tuple[str, ...] = ("serial", "processes", "dask"),
                     repeats: int = 1, quick: bool = True) -> int:
    """Time the suite on the pool and on Dask at ``workers`` workers, ``repeats`` rounds
    interleaved in the order of ``engines``, and once serially (the first round: the reference
    results); compare every result with the serial run's."""
    from pronk_ros.analysis.results import EXPERIMENTS, experiment_names
    from pronk_ros.analysis.suite import run_suite

    selected = experiment_names(EXPERIMENTS if names == ["all"] else names)
    command = ("all" if set(selected) == set(EXPERIMENTS) else f"run {' '.join(selected)}")
    print(f"suite bench: pronk experiments {command}{' --quick' if quick else ''} "
          f"{' '.join(f'--plant {plant}' for plant in plants)}; {workers} workers, "
          f"{' '.join(engines)} x {repeats} rounds interleaved (serial in the first only), "
          f"load average {os.getloadavg()[0]:.1f} at the start")
    times: dict[str, list[tuple[float, float, float]]] = {engine: [] for engine in engines}
    sweeps: dict[str, tuple[int, float]] = {}
    files: dict[str, dict[str, bytes]] = {}
    with tempfile.TemporaryDirectory(prefix="pronk-bench-suite-") as scratch:
        for repeat in range(repeats):
            for engine in engines:
                if engine == "serial" and repeat > 0:
                    continue
                out = Path(scratch) / f"{engine}-{repeat}"
                load, cpu, start = os.getloadavg()[0], _cpu_seconds(), time.perf_counter()
                with open_engine(EngineOptions(engine, 1 if engine == "serial" else workers)
                                 ) as e:
                    opened = time.perf_counter()
                    run_suite(selected, out, plants=plants, quick=quick, engine=e,
                              report=False)
                    done = time.perf_counter()
                own, workers_cpu = (b - a for a, b in zip(cpu, _cpu_seconds(), strict=True))
                row = (done - opened, time.perf_counter() - start, own + workers_cpu)
                times[engine].append(row)
                sweeps[engine] = (sum(s.chunks for s in e.summaries),
                                  sum(s.seconds for s in e.summaries))
                found = _result_files(out)
                files[engine] = found if engine not in files or found == files[engine] else {}
                shutil.rmtree(out)
                print(f"  round {repeat + 1} {engine:<10} {row[0]:7.1f} s running, "
                      f"{row[1]:7.1f} s with start-up and shutdown, {row[2]:7.1f} s CPU (this "
                      f"process {own:.1f} s, workers {workers_cpu:.1f} s); load average "
                      f"{load:.1f} -> {os.getloadavg()[0]:.1f}", flush=True)
    best = {engine: tuple(min(column) for column in zip(*rows, strict=True))
            for engine, rows in times.items()}
    for engine, (run, total, cpu) in best.items():
        same = "identical to serial" if files[engine] == files["serial"] else "DIFFERENT"
        chunks, seconds = sweeps[engine]
        print(f"  {engine:<10} best {run:7.1f} s running, {total:7.1f} s with start-up and "
              f"shutdown, {cpu:7.1f} s CPU; {chunks} chunks ({1e3 * seconds / max(chunks, 1):.0f}"
              f" ms each on the sweeps' wall clock); {len(files[engine])} results {same}")
    (pool, pool_total, pool_cpu), (dask, dask_total, dask_cpu) = best["processes"], best["dask"]
    cpu_sums = [sum(row[2] for row in times[engine]) for engine in ("processes", "dask")]
    print(f"dask over the process pool: {100 * (dask / pool - 1):+.1f} % running, "
          f"{100 * (dask_total / pool_total - 1):+.1f} % with start-up, "
          f"{100 * (dask_cpu / pool_cpu - 1):+.1f} % CPU (best of {repeats}, same run); "
          f"{100 * (cpu_sums[1] / cpu_sums[0] - 1):+.1f} % CPU over all rounds; load average "
          f"{os.getloadavg()[0]:.1f} at the end")
    return 0 if all(f == files["serial"] for f in files.values()) else 1


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="pronk bench sweep", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", type=int, default=32, help="timed runs (default 32)")
    parser.add_argument("--strides", type=int, default=60, help="strides per run (default 60)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="round-robin repetitions, best kept (default 3)")
    parser.add_argument("--plant", action="append", choices=PLANTS, default=None,
                        help="the plant (default: slimpod; --suite: both, repeatable)")
    parser.add_argument("--overhead-tasks", type=int, default=200,
                        help="no-op tasks of the overhead measurement (default 200)")
    parser.add_argument("--suite", nargs="+", metavar="NAME",
                        help="compare the engines on these experiments instead, 'all' for "
                             "every one (see above)")
    parser.add_argument("--full", action="store_true",
                        help="--suite at the experiments' full sizes (default: --quick)")
    parser.add_argument("--order", nargs=3, choices=ENGINES, default=list(ENGINES),
                        metavar="ENGINE", help="the order --suite runs the engines in "
                                               "(default: serial processes dask)")
    args = parser.parse_args(argv)
    if args.suite:
        if sorted(args.order) != sorted(ENGINES):
            parser.error(f"--order needs each of {ENGINES} once")
        plants = tuple(dict.fromkeys(args.plant or PLANTS))
        return suite_comparison(args.suite, plants, os.cpu_count() or 1, tuple(args.order),
                                args.repeats, quick=not args.full)
    if args.plant is not None and len(args.plant) > 1:
        parser.error("the timed sweep runs on one --plant")
    plant = "slimpod" if args.plant is None else args.plant[0]
    if args.tasks < 2 or args.strides < 12 or args.overhead_tasks < 1 or args.repeats < 1:
        parser.error("needs --tasks >= 2, --strides >= 12, --overhead-tasks >= 1 and "
                     "--repeats >= 1")
    workers = os.cpu_count() or 1
    settings = ExperimentSettings(sweep_strides=args.strides)
    base = load_scenario("nominal").with_changes(plant=plant)
    draws = StudySettings(samples=math.ceil(args.tasks / 2) + 2 * workers, seed=5)
    every = miscalibration_tasks(base, settings, draws)
    tasks, warm = every[:args.tasks], every[args.tasks:args.tasks + 4 * workers]
    load = os.getloadavg()[0]
    print(f"sweep bench: {args.tasks} Monte Carlo runs on {plant}, <= {args.strides} "
          f"strides each; {workers} cores, load average {load:.1f} at the start")

    start = time.perf_counter()
    with open_engine(EngineOptions("serial", 1)) as serial, \
            open_engine(EngineOptions("processes", workers)) as pool, \
            open_engine(EngineOptions("dask", 2)) as dask:
        startup = time.perf_counter() - start
        engines = {"serial, 1 worker": (serial, 1), f"processes, {workers} workers":
                   (pool, workers), "dask LocalCluster, 2 workers": (dask, 2)}
        for engine, _ in engines.values():
            engine.map(miscalibration_task, warm, description="warm-up")
        best = {label: math.inf for label in engines}
        reference = None
        for _ in range(args.repeats):
            for label, (engine, _) in engines.items():
                seconds, results = _timed(engine, tasks)
                best[label] = min(best[label], seconds)
                reference = results if reference is None else reference
                assert identical(results, reference), f"{label}: results differ from serial"
        overhead = {
            f"processes, {workers} workers": _overhead(
                lambda i: pool.executor.submit(noop, i),  # type: ignore[union-attr]
                lambda fs: [f.result() for f in fs], args.overhead_tasks),
            "dask LocalCluster, 2 workers": _overhead(
                lambda i: dask.client.submit(noop, i, pure=False), dask.client.gather,
                args.overhead_tasks)}
    assert reference is not None
    strides = sum(int(r[STRIDES]) for r in reference)
    t1 = best["serial, 1 worker"]
    for label, (_, count) in engines.items():
        seconds = best[label]
        extra = (f"  speed-up {t1 / seconds:.2f}x  efficiency {t1 / (count * seconds):.2f}  "
                 f"overhead {1e3 * overhead[label]:.2f} ms/task" if label in overhead
                 else "  (baseline)")
        print(f"  {label + ':':<30}{seconds:7.2f} s  {strides / seconds:8.1f} strides/s{extra}")
    print(f"  best of {args.repeats}; start-up of the pool and the Dask cluster {startup:.1f} s "
          f"(not timed); results identical to serial on every engine; load average "
          f"{os.getloadavg()[0]:.1f} at the end")
    pool_label, dask_label = f"processes, {workers} workers", "dask LocalCluster, 2 workers"
    print(f"dask over the process pool: {100 * (best[dask_label] / best[pool_label] - 1):+.1f} % "
          f"on the timed sweep ({workers} vs 2 workers, same run); scheduling overhead "
          f"{1e3 * overhead[pool_label]:.2f} vs {1e3 * overhead[dask_label]:.2f} ms/task")
    print(f"speedup: {t1 / best[pool_label]:.3f}  ({pool_label} / serial, same run; efficiency "
          f"{t1 / (workers * best[pool_label]):.2f})")
    overhead_dask = overhead[dask_label]
    full = StudySettings()
    runs = 2 * full.samples
    run_cost = t1 / strides * ExperimentSettings().sweep_strides
    print(f"  projection, full Monte Carlo ({runs} runs x {ExperimentSettings().sweep_strides} "
          f"strides, {1e3 * run_cost:.0f} ms/run measured serially, "
          f"{1e3 * overhead_dask:.2f} ms/chunk on Dask):")
    for count in (1, 8, 64):
        size = chunk_size(runs, count)
        chunks = math.ceil(runs / size)
        wall = math.ceil(chunks / count) * (size * run_cost + overhead_dask)
        print(f"    {count:>2} worker{'s' if count > 1 else ' '}: {chunks:>3} chunks of <= "
              f"{size:>2} runs, {wall:8.1f} s")
    return 0
