"""`pronk experiments list | run | all`: output files, exit codes, worker independence,
resuming after Ctrl-C."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import xarray as xr

from pronk_ros.analysis.results import EXPERIMENTS
from pronk_ros.cli import main
from pronk_ros.sweep.studies import STUDIES


def exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse usage errors
        return int(exc.code or 0)


def test_list_names_every_experiment(capsys: pytest.CaptureFixture[str]) -> None:
    assert exit_code(["experiments", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == list(EXPERIMENTS)


@pytest.mark.parametrize("argv", [["run", "fig9"], ["run", "0", "--workers", "0"],
                                  ["run", "0", "--plant", "quadruped"],
                                  ["run", "0", "--input-set", "cpg"], ["run"], ["nope"]])
def test_bad_arguments_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str],
                              tmp_path: Path) -> None:
    assert exit_code(["experiments", *argv, "--out", str(tmp_path)]
                     if argv[:1] == ["run"] else ["experiments", *argv]) == 2
    err = capsys.readouterr().err
    assert "error" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "report.md").exists()


def test_run_writes_figures_results_and_report(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["experiments", "run", "s-2", "eigval_stiffness", "--plant", "slip", "--quick",
            "--out", str(tmp_path), "--workers", "1", "--no-progress"]
    assert exit_code(argv) == 0
    out = capsys.readouterr().out
    for name in ("s-2", "eigval_stiffness"):
        assert (tmp_path / "slip" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
        assert json.loads((tmp_path / "slip" / f"{name}.json").read_text())["experiment"] == name
    assert not (tmp_path / "slimpod").exists()
    report = (tmp_path / "report.md").read_text()
    command = f"pronk experiments run s-2 eigval_stiffness --plant=slip --out {tmp_path} --quick"
    assert f"`{command}`" in report
    assert f"report: {tmp_path / 'report.md'}" in out
    assert "2 experiments on slip in" in out and "(1 worker)" in out
    # Where the time went: every sweep that ran, with the CPU of its tasks, then the processes.
    times = [line for line in out.splitlines() if line.startswith("time: ")]
    assert [line.split(":")[1].strip() for line in times[:-1]] == [
        "slip scenarios", "slip stiffness x gain", "figures"], times
    assert all(re.fullmatch(r"time: .+: \d+\.\d s wall, \d+\.\d s CPU", line)
               for line in times[:-1]), times
    assert re.fullmatch(r"time: CPU \d+\.\d s in this process, \d+\.\d s in the local "
                        r"workers, \d+\.\d s of it the sweeps' tasks", times[-1]), times


def test_results_do_not_depend_on_the_number_of_workers(tmp_path: Path) -> None:
    files = {}
    for workers in ("1", "2"):
        out = tmp_path / workers
        assert exit_code(["experiments", "run", "dev", "0", "--plant", "slimpod", "--quick",
                          "--out", str(out), "--workers", workers, "--no-progress"]) == 0
        files[workers] = [(out / "slimpod" / f"{n}.json").read_text() for n in ("dev", "0")]
    assert files["1"] == files["2"]


def test_torque_input_set_runs_every_stride_on_slip_t_commands(tmp_path: Path) -> None:
    assert exit_code(["experiments", "run", "0", "--plant", "slip", "--input-set", "torque",
                      "--quick", "--out", str(tmp_path), "--workers", "1", "--no-progress"]) == 0
    result = json.loads((tmp_path / "slip" / "0.json").read_text())
    assert result["comparison"]["scenario"]["input_set"] == "torque"
    report = (tmp_path / "report.md").read_text()
    assert "SLIP-T's (theta_td, constant stance hip torque)" in report
    assert f"--plant=slip --input-set torque --out {tmp_path} --quick`" in report


def monte_carlo_command(out: Path, engine: str) -> list[str]:
    return [sys.executable, "-m", "pronk_ros.cli", "experiments", "run", "monte_carlo",
            "--plant", "slimpod", "--quick", "--engine", engine, "--no-progress",
            "--out", str(out)]


@pytest.fixture(scope="module")
def uninterrupted_monte_carlo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The quick Slimpod Monte Carlo study of an uninterrupted serial run (read it, never change
    it: both engines' resumed runs are compared with it)."""
    out = tmp_path_factory.mktemp("uninterrupted")
    fresh = subprocess.run(monte_carlo_command(out, "serial"), capture_output=True, text=True,
                           timeout=300)
    assert fresh.returncode == 0, fresh.stderr
    return out / "slimpod" / "monte_carlo.nc"


@pytest.mark.parametrize("engine", ["serial", "dask"])
def test_an_interrupted_study_resumes_from_what_it_wrote(
        tmp_path: Path, engine: str, uninterrupted_monte_carlo: Path) -> None:
    """A real Ctrl-C (SIGINT to the process group, as a terminal sends it: a local Dask
    cluster's workers get it too) to `pronk experiments run` after its first chunk, then the
    same command again: it computes only the rest and writes the same file as an uninterrupted
    serial run."""
    out = tmp_path / "interrupted"
    process = subprocess.Popen(monte_carlo_command(out, engine), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120.0
    while not list((out / ".sweeps").rglob("chunk-*.pkl")):
        assert process.poll() is None and time.monotonic() < deadline, process.communicate()
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=180)
    assert process.returncode == 130, err
    assert "interrupted; finished chunks are kept in" in err
    assert "Traceback" not in err, err
    assert not (out / "slimpod" / "monte_carlo.nc").exists()
    resumed = subprocess.run(monte_carlo_command(out, engine), capture_output=True, text=True,
                             timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert "resumed from the checkpoint" in resumed.stdout
    assert not (out / ".sweeps").exists()
    with xr.open_dataset(out / "slimpod" / "monte_carlo.nc") as a, \
            xr.open_dataset(uninterrupted_monte_carlo) as b:
        assert all(a[v].values.tobytes() == b[v].values.tobytes() for v in a.variables)


@pytest.mark.slow
@pytest.mark.timeout(6 * 3600)
def test_the_full_studies_on_the_slimpod(tmp_path: Path) -> None:
    """The full studies (25 x 25 region, 200 Monte Carlo draws, 25 x 40 gamma x k, 8 torque
    limits and 7 friction coefficients at 5 targets): hours on one core."""
    assert exit_code(["experiments", "run", *STUDIES, "--plant", "slimpod", "--out",
                      str(tmp_path), "--no-progress"]) == 0
    with xr.open_dataset(tmp_path / "slimpod" / "region_map.nc") as region:
        assert region.radius.shape == (2, 25, 25)
    with xr.open_dataset(tmp_path / "slimpod" / "monte_carlo.nc") as monte_carlo:
        assert monte_carlo.sample.size == 200
        assert float(monte_carlo.fixed_point.sel(mode="adaptive").mean()) > 0.0
