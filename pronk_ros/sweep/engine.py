"""Where a sweep's independent tasks run: one option for every sweep verb.

Engines (`EngineOptions.engine`):

* ``serial`` — in this process, chunk after chunk;
* ``processes`` — a local `concurrent.futures` process pool of ``workers`` processes;
* ``dask`` — `dask.distributed`: a `LocalCluster` of ``workers`` single-threaded processes,
  every socket on 127.0.0.1 (the dashboard only when asked for), or the existing cluster at
  ``scheduler`` (``tcp://HOST:PORT``; also read from ``DASK_SCHEDULER_ADDRESS``).

A sweep is a task function of picklable data and a list of tasks. Tasks are batched into
chunks (`chunk_size`: about `CHUNKS_PER_WORKER` chunks per worker, at most `MAX_CHUNK` tasks) so
that one scheduling round trip carries several closed-loop runs, and results are put back in
task order: a sweep gives the same bits on every engine and worker count, since every task is a
deterministic function of its own data. With a checkpoint directory every finished chunk is
stored (`checkpoint.ChunkStore`), and the same sweep started again computes only what is
missing. On Dask, a chunk whose worker dies is re-run elsewhere by the scheduler (its
``distributed.scheduler.allowed-failures`` retries); the summary counts those chunks.

The local default is the process pool, not a `LocalCluster`: measured with `pronk bench sweep`
on this 2-core machine, the pool schedules a task in ~0.2 ms against Dask's ~2 ms, and both
reach about the same throughput on coarse chunks once the cluster's workers come from a fork
server and its dashboard feeders are off (`local_worker_config`); Dask is for its retries of
lost workers, its dashboard and clusters beyond this machine.
"""

from __future__ import annotations

import logging
import math
import os
import signal
import struct
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.sweep.checkpoint import ChunkStore, sweep_fingerprint

ENGINES: tuple[str, ...] = ("serial", "processes", "dask")
LOOPBACK = "127.0.0.1"
#: The environment variable Dask itself reads for a scheduler address.
SCHEDULER_VARIABLE = "DASK_SCHEDULER_ADDRESS"
#: Chunks per worker: enough for load balance and a short tail, few round trips.
CHUNKS_PER_WORKER = 4
#: At most this many tasks per chunk: bounds what a Ctrl-C or a lost worker throws away.
MAX_CHUNK = 16


@dataclass(frozen=True)
class EngineOptions:
    """Which engine, how many local workers, and which existing Dask cluster.

    ``scheduler`` implies the Dask engine; ``workers`` is ignored on a remote cluster (its
    workers are counted when it is reached). ``dashboard`` starts the local cluster's dashboard
    on 127.0.0.1 (a free port).
    """

    engine: str = "processes"
    workers: int = os.cpu_count() or 1
    scheduler: str | None = None
    dashboard: bool = False

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise InvalidParameterError(f"engine must be one of {ENGINES}, got {self.engine!r}")
        if self.workers < 1:
            raise InvalidParameterError(f"workers must be >= 1, got {self.workers!r}")
        if self.scheduler is not None and self.engine != "dask":
            raise InvalidParameterError(f"a scheduler address needs the dask engine, "
                                        f"not {self.engine!r}")

    @classmethod
    def from_arguments(cls, engine: str | None, workers: int | None,
                       scheduler: str | None, dashboard: bool = False) -> EngineOptions:
        """Options from command-line values: a scheduler (given, or from the environment when
        no engine is named) selects Dask; ``workers`` 1 without an engine is serial."""
        if scheduler is None and engine in (None, "dask"):
            scheduler = os.environ.get(SCHEDULER_VARIABLE) or None
        if engine is None:
            engine = ("dask" if scheduler is not None
                      else "serial" if workers == 1 else "processes")
        return cls(engine, (os.cpu_count() or 1) if workers is None else workers, scheduler,
                   dashboard)


def chunk_size(tasks: int, workers: int) -> int:
    """Tasks per chunk for ``tasks`` tasks on ``workers`` workers (module docstring)."""
    return max(1, min(MAX_CHUNK, math.ceil(tasks / (workers * CHUNKS_PER_WORKER))))


def identical(a: Any, b: Any) -> bool:
    """Bit-for-bit equal results: floats and arrays by their bytes (NaN equals the same NaN),
    containers and dataclasses item by item, anything else by ``==``."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    if isinstance(a, (np.ndarray, np.generic)):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(identical(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(identical(a[k], b[k]) for k in a)
    if is_dataclass(a):
        return all(identical(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))
    return bool(a == b)


def timed_chunk(function: Callable[[Any], Any], tasks: Sequence[Any]
                ) -> tuple[list[Any], float]:
    """The task function over one chunk, in order, and the CPU time that took in its process
    [s] (what a worker runs)."""
    start = time.process_time()
    results = [function(task) for task in tasks]
    return results, time.process_time() - start


@dataclass(frozen=True)
class SweepSummary:
    """What one sweep did: tasks, chunking, what came from a checkpoint, what was re-run, its
    wall time and the CPU time of its computed chunks (in whichever process ran them)."""

    description: str
    engine: str
    workers: int
    tasks: int
    chunk: int
    chunks: int
    resumed: int
    rerun_chunks: int
    seconds: float
    cpu_seconds: float

    def line(self) -> str:
        resumed = f", {self.resumed} resumed from the checkpoint" if self.resumed else ""
        rerun = (f", {self.rerun_chunks} chunk{'s' if self.rerun_chunks != 1 else ''} re-run "
                 f"after a worker died" if self.rerun_chunks else "")
        return (f"{self.description}: {self.tasks} tasks in {self.chunks} chunks of <= "
                f"{self.chunk} on {self.engine} ({self.workers} worker"
                f"{'s' if self.workers != 1 else ''}) in {self.seconds:.1f} s{resumed}{rerun}")


@dataclass
class SweepEngine:
    """An open engine: `map` runs sweeps on it, `summaries` records every sweep it ran.

    ``progress``: where each sweep's progress goes (None: nowhere); ``local``: the workers
    share this machine's files (False on a cluster by address)."""

    engine: str
    workers: int
    progress: TextIO | None = None
    executor: ProcessPoolExecutor | None = None
    client: Any = None
    dashboard: str | None = None
    local: bool = True
    summaries: list[SweepSummary] = field(default_factory=list)

    def map(self, function: Callable[[Any], Any], tasks: Sequence[Any], *,
            description: str = "sweep", checkpoint: Path | None = None) -> list[Any]:
        """``[function(t) for t in tasks]`` on the engine, in task order.

        Parameters
        ----------
        function : callable
            A module-level function of one task (picklable, deterministic).
        tasks : sequence
            Picklable task data.
        description : str
            The progress bar's and the summary's label.
        checkpoint : Path, optional
            Directory to keep finished chunks in until the sweep completes; a rerun of the
            same sweep loads them and computes only the rest.

        Returns
        -------
        list
            One result per task, in the order of ``tasks``.
        """
        start = time.perf_counter()
        tasks = list(tasks)
        store = (None if checkpoint is None
                 else ChunkStore(checkpoint, sweep_fingerprint(function, tasks)))
        done = {} if store is None else store.load()
        missing = [i for i in range(len(tasks)) if i not in done]
        size = chunk_size(len(missing), self.workers)
        chunks = [missing[i:i + size] for i in range(0, len(missing), size)]
        resumed = len(done)
        rerun = 0
        cpu = 0.0
        bar = (None if self.progress is None
               else _bar(len(tasks), resumed, description, self.progress))
        try:
            def finished(indices: list[int], results: list[Any], seconds: float) -> None:
                nonlocal cpu
                cpu += seconds
                chunk = dict(zip(indices, results, strict=True))
                if store is not None:
                    store.save(chunk)
                done.update(chunk)
                if bar is not None:
                    bar.update(len(indices))

            if self.client is not None:
                rerun = _dask_chunks(self.client, function, tasks, chunks, description,
                                     finished)
            elif self.executor is not None:
                _pool_chunks(self.executor, function, tasks, chunks, finished)
            else:
                for indices in chunks:
                    finished(indices, *timed_chunk(function, [tasks[i] for i in indices]))
        finally:
            if bar is not None:
                bar.close()
        if store is not None:
            store.clear()
        self.summaries.append(SweepSummary(description, self.engine, self.workers, len(tasks),
                                           size, len(chunks), resumed, rerun,
                                           time.perf_counter() - start, cpu))
        return [done[i] for i in range(len(tasks))]

    def mapper(self, description: str, checkpoint: Path | None = None
               ) -> Callable[[Callable[[Any], Any], Sequence[Any]], list[Any]]:
        """A ``map``-like callable for the core's sweeps (their ``mapper`` argument)."""

        def mapper(function: Callable[[Any], Any], tasks: Sequence[Any]) -> list[Any]:
            return self.map(function, tasks, description=description, checkpoint=checkpoint)

        return mapper

    def rerun_chunks(self) -> int:
        """Chunks re-run after a worker died, over every sweep so far."""
        return sum(s.rerun_chunks for s in self.summaries)


@contextmanager
def open_engine(options: EngineOptions, *, progress: bool = False,
                log: TextIO | None = None) -> Iterator[SweepEngine]:
    """Start (or connect to) the engine; stop what was started on exit.

    With ``progress``, every sweep shows its progress on ``log`` (default: standard error).
    Prints the Dask dashboard link to ``log`` when the cluster has a dashboard, and says so when
    a cluster by address has none.
    """
    log = sys.stderr if log is None else log
    shown = log if progress else None
    if options.engine == "serial":
        yield SweepEngine("serial", 1, shown)
    elif options.engine == "processes":
        with ProcessPoolExecutor(max_workers=options.workers) as executor:
            yield SweepEngine("processes", options.workers, shown, executor=executor)
    else:
        with _dask_client(options) as client:
            workers = len(client.scheduler_info()["workers"]) or options.workers
            link = client.dashboard_link if client.run_on_scheduler(_serves_dashboard) else None
            if link is not None:
                print(f"dask dashboard: {link}", file=log)
            elif options.scheduler is not None:
                print(f"dask dashboard: none (the scheduler at {options.scheduler} runs "
                      f"without one)", file=log)
            where = "dask" if options.scheduler is None else f"dask {options.scheduler}"
            yield SweepEngine(where, workers, shown, client=client, dashboard=link,
                              local=options.scheduler is None)


@contextmanager
def _dask_client(options: EngineOptions) -> Iterator[Any]:
    import dask
    from distributed import Client, LocalCluster
    from distributed.utils import get_mp_context

    if options.scheduler is not None:
        with Client(options.scheduler, set_as_default=False) as client:
            yield client
        return
    # The scheduler's HTTP server (health, metrics; the dashboard when asked for) listens even
    # without a dashboard, on 0.0.0.0:8787 unless told otherwise: a free loopback port.
    with dask.config.set(local_worker_config(options.dashboard)):
        # The fork server's imports (read when it starts: once per process).
        get_mp_context().set_forkserver_preload(list(WORKER_PRELOAD))
        with LocalCluster(n_workers=options.workers, threads_per_worker=1, processes=True,
                          host=LOOPBACK, dashboard_address=f"{LOOPBACK}:0",
                          scheduler_kwargs={"dashboard": options.dashboard},
                          worker_dashboard_address=None) as cluster, \
                Client(cluster, set_as_default=False, direct_to_workers=True) as client:
            # The workers share the terminal's process group: a Ctrl-C is this process's to
            # handle (it stops the cluster), not theirs to print tracebacks about.
            client.run(_ignore_interrupts)
            yield client


#: What the local cluster's fork server imports once, before it forks a worker (the imports
#: that a spawned worker would repeat, ~3.8 s CPU each, measured).
WORKER_PRELOAD = ("distributed", "numpy", "scipy.integrate", "scipy.optimize", "xarray",
                  "matplotlib", "numba", "pronk_ros.core.studies")


def local_worker_config(dashboard: bool) -> dict[str, Any]:
    """Dask settings of the local cluster (held while it runs: a worker restarted after a death
    starts the same way).

    Workers are forked by a fork server, a single-threaded process started once that has
    imported `WORKER_PRELOAD`, not spawned: a spawned worker is a fresh interpreter that
    imports distributed, the core, scipy, xarray and matplotlib again (~3.8 s CPU each,
    measured) before its first task, and takes seconds more to stop. Nor are they forked from
    this process: the cluster's event loop runs in a thread of it, and a fork copies a lock that
    another thread holds, locked, into a child that has no thread to release it (seen once: a
    worker of a test-suite process never registered in 300 s, at load 8-10: py-spy found it
    waiting forever for a lock in a logging handler's flush).
    Without the dashboard, what only feeds it is off or slowed: the workers' sampling profiler
    (a thread walking the task's stack every 10 ms), the event-loop health ticks (every 20 ms in
    the scheduler, each nanny and each worker), the system monitors (500 ms) and the memory
    monitors (100 ms). Measured on an idle 2-worker cluster, they cost 8.5 % of a core (1.7 s
    CPU in 20 s), against 1.2 % (0.25 s) with the settings here.
    """
    if dashboard:
        return {"distributed.worker.multiprocessing-method": "forkserver"}
    return {"distributed.worker.multiprocessing-method": "forkserver",
            "distributed.worker.profile.enabled": False,
            "distributed.admin.tick.interval": "1s",
            "distributed.admin.system-monitor.interval": "5s",
            "distributed.worker.memory.monitor-interval": "1s"}


def _ignore_interrupts() -> None:
    """Run on each local worker (in its main thread): SIGINT ignored, and the errors, with
    their tracebacks, that a worker logs when this process goes away not printed: after a
    Ctrl-C this process says so itself (seen under load in an interrupted `pronk experiments
    run`: "failed during get data" when the reader of a result left mid-transfer, "Failed to
    communicate with scheduler during heartbeat" when the local scheduler, in this process,
    was gone)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.getLogger("distributed.worker").addFilter(_not_this_process_gone)


#: How the worker's log messages start when this process (reader, local scheduler) is gone.
_GONE = ("failed during get data", "Failed to communicate with scheduler during heartbeat")


def _not_this_process_gone(record: logging.LogRecord) -> bool:
    return not str(record.msg).startswith(_GONE)


def _serves_dashboard(dask_scheduler: Any) -> bool:
    """Whether the scheduler serves the Bokeh dashboard (its HTTP server also runs without:
    a dashboard link to it would answer 404)."""
    return bool(getattr(dask_scheduler.http_application, "applications", ()))


#: The progress bar: tasks done, elapsed time, ETA and rate.
BAR_FORMAT = ("{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} tasks "
              "[{elapsed} elapsed, ETA {remaining}, {rate_fmt}]")


class ProgressLines:
    """Progress off a terminal (a log file, a batch job): a line at every tenth of the tasks,
    with the elapsed time and the ETA (`update` and `close`, as a tqdm bar)."""

    STEPS = 10

    def __init__(self, total: int, initial: int, description: str, stream: TextIO) -> None:
        self.total, self.done, self.description, self.stream = total, initial, description, stream
        self.start, self.computed = time.perf_counter(), 0
        self.step = self._step()

    def _step(self) -> int:
        return self.done * self.STEPS // max(self.total, 1)

    def update(self, count: int) -> None:
        self.done += count
        self.computed += count
        if self._step() == self.step:
            return
        self.step = self._step()
        elapsed = time.perf_counter() - self.start
        left = elapsed / self.computed * (self.total - self.done)
        print(f"{self.description}: {self.done}/{self.total} tasks "
              f"({100 * self.done // self.total} %), {_duration(elapsed)} elapsed, "
              f"ETA {_duration(left)}", file=self.stream, flush=True)

    def close(self) -> None:
        pass


def _duration(seconds: float) -> str:
    minutes, rest = divmod(round(seconds), 60)
    return f"{minutes} min {rest:02d} s" if minutes else f"{rest} s"


def _bar(total: int, initial: int, description: str, stream: TextIO) -> Any:
    """A tqdm bar on a terminal, `ProgressLines` elsewhere."""
    if not stream.isatty():
        return ProgressLines(total, initial, description, stream)
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=description, unit="task", leave=False,
                file=stream, bar_format=BAR_FORMAT)


Finished = Callable[[list[int], list[Any], float], None]


def _pool_chunks(executor: ProcessPoolExecutor, function: Callable[[Any], Any],
                 tasks: list[Any], chunks: list[list[int]], finished: Finished) -> None:
    pending: dict[Future[tuple[list[Any], float]], list[int]] = {
        executor.submit(timed_chunk, function, [tasks[i] for i in indices]): indices
        for indices in chunks}
    try:
        while pending:
            complete, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in complete:
                finished(pending.pop(future), *future.result())
    finally:
        for future in pending:
            future.cancel()


def _dask_chunks(client: Any, function: Callable[[Any], Any], tasks: list[Any],
                 chunks: list[list[int]], description: str, finished: Finished) -> int:
    from distributed import as_completed

    label = "".join(c if c.isalnum() else "-" for c in description)
    stamp = f"{os.getpid()}-{time.monotonic_ns()}"
    # One `map`: the whole sweep reaches the scheduler in one graph update, and each result
    # is fetched by the client's event loop as its chunk completes.
    futures = client.map(timed_chunk, [function] * len(chunks),
                         [[tasks[i] for i in indices] for indices in chunks],
                         key=[f"pronk-{label}-{stamp}-{indices[0]}" for indices in chunks],
                         pure=False)
    indices_of = {future.key: indices for future, indices in zip(futures, chunks, strict=True)}
    try:
        for future, result in as_completed(futures, loop=client.loop, with_results=True):
            finished(indices_of[future.key], *result)
        counts = client.run_on_scheduler(_suspicious_counts, keys=list(indices_of))
        return sum(1 for count in counts.values() if count > 0)
    finally:
        client.cancel(futures)


def _suspicious_counts(dask_scheduler: Any, keys: list[str]) -> dict[str, int]:
    """Per task key, how often the scheduler re-ran it after its worker died."""
    return {key: dask_scheduler.tasks[key].suspicious for key in keys
            if key in dask_scheduler.tasks}
