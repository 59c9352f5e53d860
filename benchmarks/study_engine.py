"""The study engine's cost: 8 runs of 5 s of the letter's scenario
(periodic checks), directly with ``simulate.run`` in this process, then
through ``runner.run_cases`` on a local Dask cluster of 1 worker and of 2.

    python benchmarks/study_engine.py           # 8 runs of 5 s (a few minutes)
    python benchmarks/study_engine.py --quick   # 4 runs of 0.2 s, to check that it works

It prints one JSON line with the wall times and the two ratios:

- parallel efficiency = T(1 worker) / (2 x T(2 workers)) (target >= 0.85
  on 2 cores);
- engine overhead per case = (T(1 worker) - T(direct)) / runs (target
  <= 0.5 s), where T(direct) sums the direct runs' wall times, build
  included.

The clusters' start-up is timed apart (it is paid once per batch).
"""

import argparse
import json
import os
import platform
import time


def cases(count: int, t_final: float):
    from drake_el.runner import Case
    from drake_el.scenario import load_scenario, replace

    base = replace(load_scenario(), **{"trigger.mode": "periodic"})
    sigmas = [0.1 + 0.8 * k / max(count - 1, 1) for k in range(count)]
    return [
        Case(f"sigma{k}", replace(base, **{"trigger.sigma": s}), t_final)
        for k, s in enumerate(sigmas)
    ]


def direct(batch) -> float:
    from drake_el.simulate import run

    t0 = time.perf_counter()
    for case in batch:
        assert run(case.scenario, t_final=case.t_final).complete
    return time.perf_counter() - t0


def on_dask(batch, workers: int) -> tuple[float, float]:
    from drake_el.runner import dask_client, run_cases

    t0 = time.perf_counter()
    with dask_client(workers=workers) as client:
        client.run(lambda: __import__("drake_el.simulate"))  # pydrake loaded, as after one case
        start = time.perf_counter() - t0
        done = []
        t1 = time.perf_counter()
        run_cases(batch, on_outcome=done.append, client=client)
        wall = time.perf_counter() - t1
    assert len(done) == len(batch) and all(o.result is not None for o in done)
    return start, wall


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="4 runs of 0.2 s")
    args = p.parse_args(argv)
    count, t_final = (4, 0.2) if args.quick else (8, 5.0)
    batch = cases(count, t_final)
    t_direct = direct(batch)
    start1, t1 = on_dask(batch, 1)
    start2, t2 = on_dask(batch, 2)
    row = {
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "runs": count,
        "t_final_s": t_final,
        "direct_s": round(t_direct, 2),
        "one_worker_s": round(t1, 2),
        "two_workers_s": round(t2, 2),
        "cluster_start_s": [round(start1, 2), round(start2, 2)],
        "parallel_efficiency": round(t1 / (2 * t2), 3),
        "overhead_per_case_s": round((t1 - t_direct) / count, 3),
    }
    print(json.dumps(row))
    return row


if __name__ == "__main__":
    main()
