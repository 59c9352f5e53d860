"""The benchmark script runs (no timing asserts: speed is measured by
benchmarks/run.py, never by tests)."""

from support import BENCHMARKS, load_module

BENCH = BENCHMARKS / "run.py"


def test_benchmark_case_runs_and_reports_its_columns():
    bench = load_module(BENCH, "bench")
    row = bench.run_case("ring_periodic_N4", quick=True)
    for key in ("wall_s", "t_sim", "steps", "events", "python_calls_per_sim_s", "peak_rss_mib"):
        assert key in row
    assert row["complete"] and row["events"] > 0 and row["python_calls_per_sim_s"] > 0


def _load(name):
    return load_module(BENCHMARKS / f"{name}.py")


def test_drake_floor_runs_the_diagram_without_python_systems_but_the_monitors():
    import numpy as np

    from drake_el.scenario import load_scenario, replace

    floor = _load("drake_floor")
    scenario = replace(load_scenario(), **{"trigger.mode": "periodic"})
    out = floor.simulate_floor(scenario, 0.05, replay=True)
    # Only the tau monitors are Python, and they run at log times only
    # (every 10 ms, 4 followers: 6 samples each in 0.05 s, and the first).
    assert out["python_systems"] == [f"follower{i}/lumped_disturbance" for i in range(1, 5)]
    assert out["python_calls"] <= 4 * 7
    # The stand-ins are sampled every 1 ms (both per follower: one event
    # time), as drake_el's observer and controller are (there the observer's
    # is an unrestricted update, here both are discrete).
    assert out["discrete_updates"] == 50
    assert out["steps"] >= 50 and np.all(np.isfinite(out["q_final"]))
    # The arms are driven by drake_el's u_i(t), replayed: they take drake_el's
    # trajectories (numpy_bar holds drake_el's periodic mode to 1e-8).
    from drake_el.simulate import run

    reference = run(scenario, t_final=0.05)
    q0 = np.array([f.q0 for f in scenario.followers])
    assert np.max(np.abs(out["q_final"] - q0)) > 1e-3
    np.testing.assert_allclose(out["q_final"], reference.q[-1], atol=1e-7)


def test_the_team_shaped_floor_takes_the_per_follower_floors_steps():
    import numpy as np

    from drake_el.scenario import load_scenario, replace

    floor = _load("drake_floor")
    scenario = replace(load_scenario(), **{"trigger.mode": "periodic"})
    per = floor.simulate_floor(scenario, 0.05, replay=True)
    team = floor.simulate_floor(
        replace(scenario, **{"simulation.layout": "team"}), 0.05, replay=True
    )
    assert team["python_systems"] == ["team/lumped_disturbance"]
    assert (team["steps"], team["discrete_updates"]) == (per["steps"], 50)
    np.testing.assert_allclose(team["q_final"], per["q_final"], rtol=0, atol=1e-12)
    pd = floor.simulate_floor(replace(scenario, **{"simulation.layout": "team"}), 0.05)
    assert np.max(np.abs(pd["q_final"] - np.array([f.q0 for f in scenario.followers]))) > 1e-3


def test_drake_floor_by_default_uses_its_pd_law():
    import numpy as np

    from drake_el.scenario import load_scenario, replace

    floor = _load("drake_floor")
    scenario = replace(load_scenario(), **{"trigger.mode": "periodic"})
    out = floor.simulate_floor(scenario, 0.05)
    q0 = np.array([f.q0 for f in scenario.followers])
    assert np.max(np.abs(out["q_final"] - q0)) > 1e-3 and out["discrete_updates"] == 50


def test_drake_floor_cli_refuses_a_bad_horizon(capsys):
    floor = _load("drake_floor")
    assert floor.main(["--t-final", "nan"]) == 2
    assert "--t-final" in capsys.readouterr().err


def test_the_study_engine_benchmark_reports_its_ratios():
    engine = _load("study_engine")
    row = engine.main(["--quick"])
    assert row["runs"] == 4 and row["parallel_efficiency"] > 0
    for key in ("direct_s", "one_worker_s", "two_workers_s", "overhead_per_case_s"):
        assert key in row


def test_callback_costs_times_and_counts_each_callback():
    costs = _load("callback_costs")
    times, wall = costs.callback_times("periodic", 0.05)
    check = "EventTriggeredSlidingModeController._on_check"
    calls, seconds = times[check]
    assert calls == 4 * 50  # four followers, one check per ms
    assert 0 < seconds < wall
    crossings = costs.crossings_per_callback("periodic", 0.02)
    n_calls, counter = crossings[check]
    assert n_calls == 4 * 20
    assert counter["Eval"] == 3 * n_calls  # the controller's three inputs, once each
    assert "Succeeded" not in counter  # callbacks return None


def test_callback_costs_prints_its_table(capsys):
    assert _load("callback_costs").main(["--t-final", "0.02", "--loops", "200"]) == 0
    out = capsys.readouterr().out
    assert "| EventTriggeredSlidingModeController._on_check | 4000 |" in out
    assert "Drake entering an idle Python update" in out


def test_benchmark_rounds_interleave_the_cases_and_give_each_rounds_ratio(capsys):
    bench = load_module(BENCH, "bench")
    argv = ["--t-final", "0.02", "--rounds", "2", "--case", "periodic_1ms", "--case", "drake_floor"]
    assert bench.main(argv) == 0
    out = capsys.readouterr().out.splitlines()
    rows = [line for line in out if line.startswith("{")]
    assert [r.split('"case": "')[1].split('"')[0] for r in rows] == [
        "periodic_1ms",
        "drake_floor",
        "periodic_1ms",
        "drake_floor",
    ]  # in turn, not one case's rounds together
    ratio = [line for line in out if line.startswith("periodic_1ms: ")]
    assert len(ratio) == 1 and "x drake_floor (target <= 1.3, rounds " in ratio[0]
