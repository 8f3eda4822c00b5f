"""Sweeps on a real Dask cluster: a `dask scheduler` and two `dask worker` processes started
here on 127.0.0.1 only, stopped at the end. A quick study through ``--scheduler`` equals the
serial run bit for bit, and a sweep that loses a worker midway still gives every result,
identical, and says that chunks were re-run."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import psutil
import pytest
import xarray as xr

from pronk_ros.cli import main
from pronk_ros.core.experiments import ExperimentSettings
from pronk_ros.core.scenario import load_scenario
from pronk_ros.core.studies import StudySettings, miscalibration_task, miscalibration_tasks
from pronk_ros.sweep.engine import SCHEDULER_VARIABLE, EngineOptions, identical, open_engine

DASK = str(Path(sys.executable).with_name("dask"))
LOOPBACK = "127.0.0.1"


@contextmanager
def dask_cluster(directory: Path, workers: int = 2, dashboard: bool = False
                 ) -> Iterator[tuple[str, list[subprocess.Popen]]]:
    """A scheduler (with its dashboard or not) and ``workers`` single-threaded workers on
    loopback; all stopped on exit."""
    from distributed import Client

    directory.mkdir(parents=True, exist_ok=True)
    scheduler_file = directory / "scheduler.json"
    log = (directory / "cluster.log").open("wb")
    processes: list[subprocess.Popen] = []

    def start(*argv: str) -> subprocess.Popen:
        processes.append(subprocess.Popen([DASK, *argv], stdout=log, stderr=subprocess.STDOUT,
                                          start_new_session=True))
        return processes[-1]

    try:
        # --no-dashboard leaves the HTTP server on, on 0.0.0.0:8787 unless given an address.
        start("scheduler", "--host", LOOPBACK, "--port", "0",
              "--dashboard" if dashboard else "--no-dashboard",
              "--dashboard-address", f"{LOOPBACK}:0", "--scheduler-file", str(scheduler_file))
        deadline = time.monotonic() + 90.0
        while not scheduler_file.exists():
            assert time.monotonic() < deadline, "the dask scheduler did not start"
            assert processes[0].poll() is None, (directory / "cluster.log").read_text()
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        worker_processes = [start("worker", address, "--host", LOOPBACK, "--nthreads", "1",
                                  "--no-nanny", "--no-dashboard", "--dashboard-address",
                                  f"{LOOPBACK}:0", "--name", f"w{i}")
                            for i in range(workers)]
        with Client(address, set_as_default=False) as client:
            client.wait_for_workers(workers, timeout=90)
        yield address, worker_processes
    finally:
        for process in processes:
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        for process in processes:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        log.close()
        assert all(p.poll() is not None for p in processes), "a dask process was left running"


def inet_addresses(pids: list[int]) -> set[str]:
    """Every local and remote IP of the processes' internet sockets."""
    found: set[str] = set()
    for pid in pids:
        for connection in psutil.Process(pid).net_connections(kind="inet"):
            found.add(connection.laddr.ip)
            if connection.raddr:
                found.add(connection.raddr.ip)
    return found


def sweep_bytes(path: Path) -> dict[str, bytes]:
    with xr.open_dataset(path) as dataset:
        return {name: dataset[name].values.tobytes() for name in dataset.variables}


def test_a_quick_study_through_the_scheduler_equals_the_serial_run(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.delenv(SCHEDULER_VARIABLE, raising=False)
    common = ["experiments", "run", "monte_carlo", "--plant", "slip", "--quick", "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "serial"), "--engine", "serial"]) == 0
    with dask_cluster(tmp_path / "cluster", dashboard=True) as (address, workers):
        assert address.startswith(f"tcp://{LOOPBACK}:")
        assert main([*common, "--out", str(tmp_path / "remote"), "--scheduler", address]) == 0
        pids = [int(p.pid) for p in workers] + [
            int(p.pid) for p in psutil.Process().children() if "scheduler" in " ".join(
                p.cmdline())]
        assert inet_addresses(pids) == {LOOPBACK}
    out, err = capsys.readouterr()
    assert f"(2 workers) on dask {address}" in out
    assert re.search(rf"^dask dashboard: http://{LOOPBACK}:\d+/status$", err, re.MULTILINE), err
    serial = sweep_bytes(tmp_path / "serial" / "slip" / "monte_carlo.nc")
    remote = sweep_bytes(tmp_path / "remote" / "slip" / "monte_carlo.nc")
    assert serial == remote and "weighted_error" in serial


def test_a_worker_killed_midway_costs_nothing_but_time(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tasks = miscalibration_tasks(load_scenario("nominal").with_changes(plant="slip"),
                                 ExperimentSettings(sweep_strides=80), StudySettings(samples=8))
    serial = [miscalibration_task(task) for task in tasks]
    checkpoint = tmp_path / "checkpoint"
    with dask_cluster(tmp_path / "cluster") as (address, workers):
        killed = threading.Event()

        def kill_after_the_first_chunk() -> None:
            while not killed.is_set():
                if any(checkpoint.rglob("chunk-*.pkl")):
                    os.kill(workers[0].pid, signal.SIGKILL)
                    killed.set()
                time.sleep(0.01)

        watcher = threading.Thread(target=kill_after_the_first_chunk, daemon=True)
        watcher.start()
        try:
            with open_engine(EngineOptions("dask", scheduler=address)) as engine:
                # The scheduler's HTTP server runs, but serves no dashboard to link to.
                assert engine.dashboard is None
                assert f"dask dashboard: none (the scheduler at {address} runs without one)" in (
                    capsys.readouterr().err)
                results = engine.map(miscalibration_task, tasks, description="killed",
                                     checkpoint=checkpoint)
        finally:
            killed.set()
            watcher.join()
        assert workers[0].wait(timeout=10) == -signal.SIGKILL
    assert identical(results, serial)
    summary = engine.summaries[-1]
    assert summary.rerun_chunks >= 1, summary
    assert "re-run after a worker died" in summary.line()
