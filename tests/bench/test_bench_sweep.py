"""`pronk bench sweep` on a tiny workload: every engine timed, identical results, its speedup
line (the pool over one worker, same run) and the projection of the full Monte Carlo study."""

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
