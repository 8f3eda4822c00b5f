"""`pronk bench all`: runs the benchmarks it is given and writes their figures as JSON."""

from __future__ import annotations

import json

from pronk_ros.bench import all_benchmarks


def test_bench_all_writes_the_figures_of_each_benchmark(tmp_path, capsys) -> None:
    path = tmp_path / "figures.json"
    assert all_benchmarks.main(["--only", "controller", "--json", str(path)]) == 0
    report = json.loads(path.read_text())
    figures = report["benchmarks"]["controller"]["figures"]
    assert figures["speedup"] > 0.0 and figures["warm_median_us"] > 0.0
    assert set(report["benchmarks"]) == {"controller"}
    assert report["commit"] and len(report["load_average_before"]) == 3
    out = capsys.readouterr().out
    assert "== pronk bench controller" in out and f"written to {path}" in out


def test_the_speedup_line_is_read_from_a_benchmark_without_figures() -> None:
    assert all_benchmarks.SPEEDUP.findall("x\nspeedup: 0.321  (ROS / in-process)\n") == ["0.321"]
