"""The sweep engine: identical bits on every engine, chunking, checkpoints and resume."""

from __future__ import annotations

import math
import os
import re
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.experiments import ExperimentSettings
from pronk_ros.core.scenario import load_scenario
from pronk_ros.core.studies import StudySettings, miscalibration_task, miscalibration_tasks
from pronk_ros.sweep.engine import (
    MAX_CHUNK,
    SCHEDULER_VARIABLE,
    EngineOptions,
    chunk_size,
    identical,
    open_engine,
)

#: Ten short miscalibrated SLIP runs (about a second in all).
TASKS = miscalibration_tasks(load_scenario("nominal").with_changes(plant="slip"),
                             ExperimentSettings(sweep_strides=15, window=5),
                             StudySettings(samples=5, seed=3))


@pytest.fixture(scope="module")
def serial_results() -> list[tuple[float, ...]]:
    with open_engine(EngineOptions("serial", 1)) as engine:
        return engine.map(miscalibration_task, TASKS)


@pytest.mark.parametrize("options", [EngineOptions("processes", 2), EngineOptions("dask", 2)],
                         ids=["processes", "dask-local"])
def test_every_engine_gives_the_serial_bits(options: EngineOptions,
                                            serial_results: list[tuple[float, ...]]) -> None:
    with open_engine(options) as engine:
        results = engine.map(miscalibration_task, TASKS, description="t")
        assert engine.workers == 2
    assert identical(results, serial_results)
    summary = engine.summaries[-1]
    assert (summary.tasks, summary.chunk, summary.resumed, summary.rerun_chunks) == (
        len(TASKS), chunk_size(len(TASKS), 2), 0, 0)


@pytest.mark.parametrize("dashboard", [False, True])
def test_the_local_cluster_listens_on_loopback_only(dashboard: bool,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    with open_engine(EngineOptions("dask", 2, dashboard=dashboard)) as engine:
        printed = capsys.readouterr().err
        assert (f"dask dashboard: {engine.dashboard}\n" in printed) == dashboard, printed
        me = psutil.Process()
        listening = {c.laddr.ip for p in (me, *me.children(recursive=True))
                     for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN}
        assert listening == {"127.0.0.1"}
        assert (engine.dashboard is not None) == dashboard
        if dashboard:
            assert engine.dashboard.startswith("http://127.0.0.1:")


#: A local cluster's client fetching one large result again and again until interrupted.
_GATHERING = """
import numpy as np
from pronk_ros.sweep.engine import EngineOptions, open_engine
with open_engine(EngineOptions("dask", 1)) as engine:
    future = engine.client.submit(np.ones, 20_000_000)  # 160 MB
    future.result()
    print("gathering", flush=True)
    while True:
        future.result()
"""


def test_a_ctrl_c_while_a_worker_sends_a_result_prints_no_worker_traceback() -> None:
    """Before: the worker logged "failed during get data" with a traceback when this process,
    interrupted, closed the connection mid-transfer (an interrupted `pronk experiments run`
    under load), and "Failed to communicate with scheduler during heartbeat" when its
    heartbeat found the scheduler (in this process) gone (this test under load, session 10)."""
    import signal
    import subprocess
    import sys

    process = subprocess.Popen([sys.executable, "-c", _GATHERING], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    assert process.stdout is not None
    assert process.stdout.readline() == "gathering\n", process.communicate()
    time.sleep(0.5)  # some transfers (each of the 160 MB takes a while): the SIGINT meets one
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert "KeyboardInterrupt" in err, err
    assert "failed during get data" not in err and "distributed.worker - ERROR" not in err, err


def test_progress_off_a_terminal_is_a_line_per_tenth_with_the_eta(
        capsys: pytest.CaptureFixture[str]) -> None:
    with open_engine(EngineOptions("serial", 1), progress=True) as engine:
        assert engine.map(abs, range(-20, 0), description="lines") == list(range(20, 0, -1))
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 20 // chunk_size(20, 1)  # a chunk of 5 crosses a tenth
    assert all(re.fullmatch(r"lines: \d+/20 tasks \(\d+ %\), \d+ s elapsed, ETA \d+ s", line)
               for line in lines), lines
    assert lines[-1].startswith("lines: 20/20 tasks (100 %)")


def test_progress_on_a_terminal_is_a_bar_with_the_eta() -> None:
    leader, follower = os.openpty()
    with os.fdopen(follower, "w") as terminal:
        with open_engine(EngineOptions("serial", 1), progress=True, log=terminal) as engine:
            engine.map(time.sleep, [0.06] * 8, description="bar")  # chunks of 2: 0.12 s
        terminal.flush()
        shown = os.read(leader, 1 << 16).decode()
    os.close(leader)
    assert "\rbar:   0%|" in shown and "| 0/8 tasks [00:00 elapsed, ETA ?, ?task/s]" in shown
    assert re.search(r"\rbar:  [257]5%\|.*\| [246]/8 tasks \[00:00 elapsed, ETA 00:0\d, ", shown)


def test_identical_is_bitwise() -> None:
    assert identical((1.0, math.nan, [np.arange(3.0)]), (1.0, math.nan, [np.arange(3.0)]))
    assert not identical((0.0,), (-0.0,))
    assert not identical(np.array([1.0]), np.array([1.0 + 2**-52]))
    assert not identical([1.0], (1.0,))


def test_chunks_are_coarse_but_bounded() -> None:
    assert chunk_size(10, 2) == 2
    assert chunk_size(625, 2) == MAX_CHUNK
    assert chunk_size(400, 64) == 2
    assert chunk_size(1, 8) == 1


CALLS: list[int] = []
INTERRUPT_AT: list[int] = []


def interrupting_task(task: int) -> float:
    """Counts its calls; raises KeyboardInterrupt (a Ctrl-C) at the call INTERRUPT_AT[0]."""
    CALLS.append(task)
    if INTERRUPT_AT and len(CALLS) == INTERRUPT_AT[0]:
        raise KeyboardInterrupt
    return math.sqrt(task) / 7.0


def test_an_interrupted_sweep_resumes_from_its_checkpoint(tmp_path: Path) -> None:
    tasks = list(range(40))
    CALLS.clear()
    INTERRUPT_AT[:] = [23]
    with open_engine(EngineOptions("serial", 1)) as engine:
        with pytest.raises(KeyboardInterrupt):
            engine.map(interrupting_task, tasks, checkpoint=tmp_path / "ck")
        # 40 tasks on one worker: chunks of 10; two finished before the Ctrl-C.
        assert len(list((tmp_path / "ck").rglob("chunk-*.pkl"))) == 2
        CALLS.clear()
        INTERRUPT_AT.clear()
        resumed = engine.map(interrupting_task, tasks, checkpoint=tmp_path / "ck")
    assert sorted(CALLS) == tasks[20:]
    assert identical(resumed, [interrupting_task(t) for t in tasks])
    assert engine.summaries[-1].resumed == 20
    assert "20 resumed from the checkpoint" in engine.summaries[-1].line()
    assert not (tmp_path / "ck").exists()


def test_a_changed_sweep_does_not_reuse_another_checkpoint(tmp_path: Path) -> None:
    CALLS.clear()
    INTERRUPT_AT[:] = [11]
    with open_engine(EngineOptions("serial", 1)) as engine:
        with pytest.raises(KeyboardInterrupt):
            engine.map(interrupting_task, list(range(40)), checkpoint=tmp_path)
        CALLS.clear()
        INTERRUPT_AT.clear()
        engine.map(interrupting_task, list(range(1, 41)), checkpoint=tmp_path)
    assert sorted(CALLS) == list(range(1, 41))


def test_options_from_the_command_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(SCHEDULER_VARIABLE, raising=False)
    assert EngineOptions.from_arguments(None, 1, None).engine == "serial"
    assert EngineOptions.from_arguments(None, 2, None).engine == "processes"
    assert EngineOptions.from_arguments(None, None, "tcp://127.0.0.1:1").engine == "dask"
    monkeypatch.setenv(SCHEDULER_VARIABLE, "tcp://127.0.0.1:2")
    assert EngineOptions.from_arguments(None, None, None).scheduler == "tcp://127.0.0.1:2"
    assert EngineOptions.from_arguments("processes", 2, None).scheduler is None
    for engine, workers, scheduler in (("serial", 1, "tcp://127.0.0.1:1"), ("threads", 1, None),
                                       (None, 0, None)):
        with pytest.raises(InvalidParameterError):
            EngineOptions.from_arguments(engine, workers, scheduler)
