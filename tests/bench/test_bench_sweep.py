"""`pronk bench sweep` on a tiny workload: every engine timed, identical results, its speedup
line (the pool over one worker, same run) and the projection of the full Monte Carlo study;
``--suite`` (slow): the pool and Dask in interleaved rounds, compared with the serial run."""

from __future__ import annotations

import re

import pytest

from pronk_ros.bench import sweep
from pronk_ros.bench.all_benchmarks import SPEEDUP


def test_a_tiny_sweep_bench_prints_every_engine_and_its_speedup(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert sweep.main(["--tasks", "4", "--strides", "12", "--repeats", "1", "--plant", "slip",
                       "--overhead-tasks", "5"]) == 0
    out = capsys.readouterr().out
    rows = re.findall(r"^  (serial|processes|dask)\S*.*strides/s", out, re.MULTILINE)
    assert rows == ["serial", "processes", "dask"], out
    assert "results identical to serial on every engine" in out
    assert len(SPEEDUP.findall(out)) == 1 and float(SPEEDUP.findall(out)[0]) > 0.0
    assert re.search(r"^    64 workers: .* s$", out, re.MULTILINE), out


@pytest.mark.slow  # three engines started, five suite runs: ~50 s at load 9
def test_the_suite_bench_times_both_engines_and_compares_with_serial(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert sweep.main(["--suite", "0", "--plant", "slip", "--repeats", "2",
                       "--order", "processes", "dask", "serial"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("suite bench: pronk experiments run 0 --quick --plant slip; "), out
    rounds = re.findall(r"^  round (\d) (\S+) .* s CPU \(this process .*\); load average",
                        out, re.MULTILINE)
    assert rounds == [("1", "processes"), ("1", "dask"), ("1", "serial"), ("2", "processes"),
                      ("2", "dask")], out
    best = re.findall(r"^  (\S+) +best .* (\d+) results identical to serial$", out, re.MULTILINE)
    assert [engine for engine, _ in best] == ["processes", "dask", "serial"], out
    assert all(int(count) > 0 for _, count in best)
    assert re.search(r"^dask over the process pool: .* % CPU over all rounds", out, re.MULTILINE)
