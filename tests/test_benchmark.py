"""The benchmark script runs (no timing asserts: speed is measured by
benchmarks/run.py, never by tests)."""

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "run.py"


def test_benchmark_case_runs_and_reports_its_columns():
    spec = importlib.util.spec_from_file_location("bench", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    row = bench.run_case("ring_periodic_N4", quick=True)
    for key in ("wall_s", "t_sim", "steps", "events", "python_calls_per_sim_s", "peak_rss_mib"):
        assert key in row
    assert row["complete"] and row["events"] > 0 and row["python_calls_per_sim_s"] > 0
