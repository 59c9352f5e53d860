"""Speed benchmark of drake_el: one run of each case, side by side with Drake's own floor.

    python benchmarks/run.py            # every case, full horizons (several minutes)
    python benchmarks/run.py --quick    # short horizons, to check that it works
    python benchmarks/run.py --case witness_1ms

Each case runs in its own process (so that peak memory is its own) and
prints one JSON line; the parent prints a table. For each case: wall time,
simulated time, integrator steps, events, and the calls into Python
callbacks per simulated second (counted in a separate 1 s run with counting
wrappers, so that counting does not slow the timed run).
"""

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CASES = {
    # The bar: a vectorized NumPy sampled-data model of the same
    # loop, periodic checks at 1 ms, RK4 (benchmarks/numpy_bar.py). Measured
    # in the same run, it calibrates the machine.
    "numpy_bar": dict(kind="numpy_bar", t=100.0),
    "periodic_1ms": dict(kind="simulate", changes={"trigger.mode": "periodic"}, t=100.0),
    # The floor (benchmarks/drake_floor.py): the same diagram and integrator
    # with C++ stand-ins for the HODO and the controller, no Python at run
    # time: what no change to drake_el's Python can remove.
    "drake_floor": dict(kind="drake_floor", t=100.0),
    "witness_1ms": dict(kind="simulate", changes={}, t=100.0),
    "reproduce": dict(kind="reproduce", t=100.0),
    # reproduce's floor: the floor diagram for each of its three HODO orders
    # (periodic stand-ins), two processes at a time as reproduce's two workers.
    "reproduce_floor": dict(kind="reproduce_floor", t=100.0),
    # Scaling, periodic checks (1 ms), 20 s, every N the same horizon.
    "ring_periodic_N4": dict(kind="ring", N=4, t=20.0, mode="periodic"),
    # The same with an ideal network section (sample_period = check period,
    # delay 0, loss 0: the same run): the cost of the network's systems.
    "ring_periodic_N4_network": dict(kind="ring", N=4, t=20.0, mode="periodic", network=True),
    "ring_periodic_N16": dict(kind="ring", N=16, t=20.0, mode="periodic"),
    "ring_periodic_N64": dict(kind="ring", N=64, t=20.0, mode="periodic"),
    "ring_periodic_N256": dict(kind="ring", N=256, t=20.0, mode="periodic"),
    # The floor on the same rings: how Drake alone scales with N. The arms
    # are driven by drake_el's own u_i(t), replayed open loop (so 2 s only):
    # they take drake_el's trajectories and steps. Compared per follower and
    # step, the floor's growth with N is set beside drake_el's 20 s rings.
    "ring_floor_N4": dict(kind="drake_floor", N=4, t=2.0),
    "ring_floor_N16": dict(kind="drake_floor", N=16, t=2.0),
    "ring_floor_N64": dict(kind="drake_floor", N=64, t=2.0),
    "ring_floor_N256": dict(kind="drake_floor", N=256, t=2.0),
    # Scaling, witness (the letter's trigger): every witness isolation
    # re-integrates the whole diagram, and events grow with N, so the cost
    # per follower grows with N; 2 s only (N = 64 would take hours).
    "ring_witness_N4": dict(kind="ring", N=4, t=2.0, mode="witness"),
    "ring_witness_N16": dict(kind="ring", N=16, t=2.0, mode="witness"),
    # simulation.layout: team (one plant, one vectorized system per kind),
    # beside the per-follower rings above; ring_periodic_N256_2s is the
    # per-follower N = 256 over 2 s, scaled to 20 s in the ratio.
    "team_periodic_1ms": dict(
        kind="simulate", changes={"trigger.mode": "periodic"}, t=100.0, layout="team"
    ),
    "team_witness_1ms": dict(kind="simulate", changes={}, t=100.0, layout="team"),
    "ring_team_periodic_N4": dict(kind="ring", N=4, t=20.0, mode="periodic", layout="team"),
    "ring_team_periodic_N16": dict(kind="ring", N=16, t=20.0, mode="periodic", layout="team"),
    "ring_team_periodic_N64": dict(kind="ring", N=64, t=20.0, mode="periodic", layout="team"),
    "ring_team_periodic_N256": dict(kind="ring", N=256, t=20.0, mode="periodic", layout="team"),
    "ring_team_periodic_N1024": dict(
        kind="ring", N=1024, t=20.0, mode="periodic", layout="team", count=False
    ),
    "ring_periodic_N256_2s": dict(kind="ring", N=256, t=2.0, mode="periodic", count=False),
    # The same N = 256 over 0.5 s in both layouts (per_follower's 2 s take
    # many minutes on a loaded machine): a like-for-like ratio, and the
    # per-follower layout's 0.5 s scaled to the whole team's 20 s.
    "ring_periodic_N256_05s": dict(
        kind="ring", N=256, t=0.5, mode="periodic", count=False, label="periodic_0.5s"
    ),
    "ring_team_periodic_N256_05s": dict(
        kind="ring",
        N=256,
        t=0.5,
        mode="periodic",
        layout="team",
        count=False,
        label="team_periodic_0.5s",
    ),
    # A team-shaped floor (benchmarks/drake_floor.py: C++ stand-ins for the
    # team's observer and controllers, one plant), u_i(t) replayed as the
    # ring floors above; ring_floor_N256_05s is the per-follower floor at
    # N = 256 over 0.5 s.
    "ring_team_floor_N4": dict(kind="drake_floor", N=4, t=2.0, layout="team"),
    "ring_team_floor_N256": dict(kind="drake_floor", N=256, t=2.0, layout="team"),
    "ring_team_floor_N256_05s": dict(
        kind="drake_floor", N=256, t=0.5, layout="team", label="team_floor_0.5s"
    ),
    "ring_floor_N256_05s": dict(kind="drake_floor", N=256, t=0.5, label="floor_0.5s"),
    # The letter (N = 4) over 10 s in both layouts, periodic and witness.
    "letter_periodic_10s": dict(kind="simulate", changes={"trigger.mode": "periodic"}, t=10.0),
    "team_letter_periodic_10s": dict(
        kind="simulate", changes={"trigger.mode": "periodic"}, t=10.0, layout="team"
    ),
    "letter_witness_10s": dict(kind="simulate", changes={}, t=10.0),
    "team_letter_witness_10s": dict(kind="simulate", changes={}, t=10.0, layout="team"),
    # The crossover of simulation.layout: auto (layouts.LAYOUT_CROSSOVER):
    # rings of 4, 8, 16 over 0.5 s, both layouts, periodic and witness.
    **{
        f"cross_{layout}_{mode}_N{N}": dict(
            kind="ring",
            N=N,
            t=0.5,
            mode=mode,
            count=False,
            label=f"cross_{layout}_{mode}",
            **({"layout": "team"} if layout == "team" else {}),
        )
        for layout in ("per_follower", "team")
        for mode in ("periodic", "witness")
        for N in (4, 8, 16)
    },
}
TARGETS = {
    "numpy_bar": "(the bar: the same loop in plain NumPy)",
    "periodic_1ms": "<= 1.3 x drake_floor",
    "drake_floor": "(no Python: a lower bound for periodic_1ms)",
    "witness_1ms": "<= 1.6 x drake_floor",
    "reproduce": "<= 1.5 x reproduce_floor",
    "ring_periodic_N4_network": "wall <= 1.1 x ring_periodic_N4",
    "ring_periodic_N64": "per-follower wall <= 1.3 x N=4",
    "ring_periodic_N256": "per-follower wall <= 1.6 x N=4; peak RSS < 1 GiB",
    "team_periodic_1ms": "wall <= periodic_1ms",
    "team_witness_1ms": "wall <= witness_1ms",
    "ring_team_periodic_N256": ">= 20 x faster than per_follower; per follower <= 1.3 x N=4",
    "ring_team_periodic_N1024": "finishes; peak RSS < 4 GiB",
}
# case -> (its floor, the target ratio).
FLOOR_TARGETS = {
    "periodic_1ms": ("drake_floor", 1.3),
    "witness_1ms": ("drake_floor", 1.6),
    "reproduce": ("reproduce_floor", 1.5),
}


def ring_scenario(N: int):
    from drake_el.graph import directed_ring
    from drake_el.scenario import load_scenario, replace

    base = load_scenario()
    A, b = directed_ring(N, pinned=(1, N // 2 + 1))
    followers = [base.followers[k % 4] for k in range(N)]
    return replace(
        base, **{"graph.adjacency": A.tolist(), "graph.pinning": b.tolist(), "followers": followers}
    )


CALLBACKS = {
    "drake_el.systems.controller.EventTriggeredSlidingModeController": [
        "_on_check",
        "_calc_trigger_function",
        "_calc_terms",
        "_initialize",
    ],
    "drake_el.systems.controller.ContinuousController": ["_calc_continuous_control"],
    # The witness classes only (see drake_el.systems.controller.controller_class).
    "drake_el.systems.controller.WitnessController": [
        "DoGetWitnessFunctions",
        "_guard",
        "_on_witness",
    ],
    "drake_el.systems.controller.StatefulWitnessController": ["DoCalcTimeDerivatives"],
    "drake_el.systems.observer.HighOrderDisturbanceObserver": [
        "_zoh_update",
        "_calc_estimate",
        "_calc_all",
        "_initialize",
    ],
    "drake_el.systems.observer.ContinuousHighOrderDisturbanceObserver": ["DoCalcTimeDerivatives"],
    "drake_el.systems.monitors.LumpedDisturbanceMonitor": ["_calc"],
    "drake_el.systems.network.NetworkLinks": ["_on_initialize", "_on_periodic", "_calc_received"],
    "drake_el.systems.graph_mux.ScheduledGain": ["_calc"],
    "drake_el.systems.team.TeamController": [
        "_on_check",
        "_calc_trigger_function",
        "_calc_terms",
        "_initialize",
        "_calc_mixed_control",
    ],
    "drake_el.systems.team.TeamContinuousController": ["_calc_continuous_control"],
    "drake_el.systems.team.TeamWitnessController": [
        "DoGetWitnessFunctions",
        "_calc_witness_values",
    ],
    "drake_el.systems.team.TeamDynamicController": ["DoCalcTimeDerivatives"],
    "drake_el.systems.team.TeamObserver": ["_zoh_update", "_calc_estimate", "_initialize"],
    "drake_el.systems.team.TeamLumpedDisturbanceMonitor": ["_calc"],
}


def count_callbacks(scenario, t: float) -> int:
    """Runs ``t`` seconds with counting wrappers; returns the number of calls."""
    import importlib

    from drake_el.simulate import run

    counter = [0]
    originals = []
    for path, names in CALLBACKS.items():
        module_name, cls_name = path.rsplit(".", 1)
        cls = getattr(importlib.import_module(module_name), cls_name)
        for name in names:
            f = cls.__dict__.get(name)
            if f is None:
                continue

            def wrapped(*a, _f=f, **k):
                counter[0] += 1
                return _f(*a, **k)

            originals.append((cls, name, f))
            setattr(cls, name, wrapped)
    try:
        run(scenario, t_final=t)
    finally:
        for cls, name, f in originals:
            setattr(cls, name, f)
    return counter[0]


def _order_floor(args) -> dict:
    """The floor of reproduce's order-``m`` run (in a worker process)."""
    m, t_final = args
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import drake_floor

    from drake_el.reproduce import order_scenario
    from drake_el.scenario import load_scenario, replace

    scenario = replace(order_scenario(load_scenario(), m), **{"trigger.mode": "periodic"})
    data = drake_floor.simulate_floor(scenario, t_final)
    return dict(steps=data["steps"], python_calls=data["python_calls"])


def run_case(name: str, quick: bool, t_final: float | None = None) -> dict:
    """Runs one case in this process (over ``t_final`` s instead of its own
    horizon if given); its JSON row, with the CPU time and the load average
    at the end added by ``measured_case``."""
    from drake_el.scenario import load_scenario, replace
    from drake_el.simulate import run

    case = CASES[name]
    if t_final is None:
        t_final = min(case["t"], 0.5) if quick else case["t"]
    out = dict(case=name, t_sim=t_final)
    if case["kind"] == "reproduce":
        import tempfile

        from drake_el.reproduce import reproduce

        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            data = reproduce(Path(d), t_final=t_final)
            out["wall_s"] = time.perf_counter() - t0
            out["events"] = sum(data["events_per_follower"])
            out["complete"] = data["complete"]
        out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        return out
    if case["kind"] == "reproduce_floor":
        from concurrent.futures import ProcessPoolExecutor

        t0 = time.perf_counter()
        with ProcessPoolExecutor(max_workers=2) as pool:
            rows = list(pool.map(_order_floor, [(m, t_final) for m in (1, 2, 3)]))
        out["wall_s"] = time.perf_counter() - t0
        out["steps"] = sum(r["steps"] for r in rows)
        out["events"] = 0
        out["complete"] = True
        out["python_calls_per_sim_s"] = sum(r["python_calls"] for r in rows) / t_final
        out["peak_rss_mib"] = max(
            resource.getrusage(who).ru_maxrss / 1024
            for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
        )
        return out
    if case["kind"] == "numpy_bar":
        sys.path.insert(0, str(ROOT / "benchmarks"))
        import numpy_bar

        t0 = time.perf_counter()
        data = numpy_bar.simulate_sampled(load_scenario(), t_final=t_final)
        out["wall_s"] = time.perf_counter() - t0
        out["steps"] = len(data["t"]) - 1
        out["events"] = int(sum(len(e) for e in data["events"]))
        out["complete"] = True
        out["python_calls_per_sim_s"] = 0.0
        out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        return out
    if case["kind"] == "drake_floor":
        sys.path.insert(0, str(ROOT / "benchmarks"))
        import drake_floor

        base = ring_scenario(case["N"]) if "N" in case else load_scenario()
        if "layout" in case:
            base = replace(base, **{"simulation.layout": case["layout"]})
        data = drake_floor.simulate_floor(
            replace(base, **{"trigger.mode": "periodic"}), t_final, replay="N" in case
        )
        out["wall_s"] = data["wall_s"]
        out["sim_wall_s"], out["sim_cpu_s"] = data["wall_s"], data["cpu_s"]
        out["steps"] = data["steps"]
        out["events"] = 0
        out["complete"] = True
        out["python_calls_per_sim_s"] = data["python_calls"] / t_final
        out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        if "N" in case:
            out["N"] = case["N"]
            out["mode"] = case.get("label", "team_floor" if "layout" in case else "floor")
            out["wall_per_follower_s"] = out["wall_s"] / out["N"]
        return out
    if case["kind"] == "ring":
        scenario = replace(ring_scenario(case["N"]), **{"trigger.mode": case["mode"]})
        if case.get("network"):
            from drake_el.scenario import NetworkConfig

            period = scenario.trigger.period
            scenario = replace(scenario, network=NetworkConfig(sample_period=period))
        out["N"] = case["N"]
        out["mode"] = case.get(
            "label", case["mode"] if "layout" not in case else f"team_{case['mode']}"
        )
    else:
        scenario = replace(load_scenario(), **case["changes"])
    if "layout" in case:
        scenario = replace(scenario, **{"simulation.layout": case["layout"]})
    out["layout"] = scenario.simulation.layout
    import drake_el.simulate as simulate_module

    built_at = {}  # the process's CPU time once the diagram is built
    make_simulator = simulate_module.make_simulator

    def marked(built):
        simulator = make_simulator(built)
        built_at["cpu"] = time.process_time()
        return simulator

    simulate_module.make_simulator = marked
    try:
        t0 = time.perf_counter()
        result = run(scenario, t_final=t_final)
        out["wall_s"] = time.perf_counter() - t0
        out["sim_cpu_s"] = time.process_time() - built_at["cpu"]  # without the build
    finally:
        simulate_module.make_simulator = make_simulator
    out["sim_wall_s"] = result.wall_time_s  # without the build
    out["complete"] = result.complete
    out["steps"] = result.stats["steps"]
    out["events"] = int(sum(len(e) for e in result.events))
    out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if case.get("count", True):
        t_count = min(1.0, t_final)
        out["python_calls_per_sim_s"] = count_callbacks(scenario, t_count) / t_count
    if "N" in out:
        out["wall_per_follower_s"] = out["wall_s"] / out["N"]
    return out


def _median_row(rows: list[dict]) -> dict:
    """One case's row over its rounds: the round of median wall time, with
    the number of rounds."""
    ordered = sorted(rows, key=lambda r: r["wall_s"])
    return {**ordered[(len(ordered) - 1) // 2], "rounds": len(rows)}


def cpu_seconds() -> float:
    """User + system CPU time of this process and its waited-for children."""
    return sum(
        resource.getrusage(who).ru_utime + resource.getrusage(who).ru_stime
        for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
    )


def measured_case(name: str, quick: bool, t_final: float | None = None) -> dict:
    """``run_case`` with the process's CPU time (set-up included, so it is
    larger than the wall time of the timed part) and the load average (1 min)
    before and after: rows taken under different loads are not comparable."""
    load_before = os.getloadavg()[0]
    out = run_case(name, quick, t_final)
    out["cpu_s"] = cpu_seconds()
    out["load"] = [round(load_before, 2), round(os.getloadavg()[0], 2)]
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="drake_el speed benchmark")
    parser.add_argument("--quick", action="store_true", help="0.5 s horizons")
    parser.add_argument("--case", choices=sorted(CASES), action="append")
    parser.add_argument(
        "--t-final", type=float, default=None, help="every case over T s (default: its own)"
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=1,
        help="run the cases R times, one after the other in turn (interleaved A/B): "
        "the table gives each case's median and the ratios the median of each round's",
    )
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.t_final is not None and not 0 < args.t_final <= 1000:
        parser.error("--t-final: expected a number of seconds in (0, 1000]")
    if not 1 <= args.rounds <= 100:
        parser.error("--rounds: expected an integer in [1, 100]")
    if args.child:
        print(json.dumps(measured_case(args.case[0], args.quick, args.t_final)))
        return 0
    names = args.case or list(CASES)
    runs: dict[str, list[dict]] = {name: [] for name in names}
    for _ in range(args.rounds):
        for name in names:
            cmd = [sys.executable, __file__, "--child", "--case", name]
            cmd += ["--quick"] if args.quick else []
            cmd += [] if args.t_final is None else ["--t-final", repr(args.t_final)]
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
            if proc.returncode != 0:
                print(f"{name}: failed\n{proc.stderr}", file=sys.stderr)
                return 1
            row = json.loads(proc.stdout.strip().splitlines()[-1])
            runs[name].append(row)
            print(json.dumps(row), flush=True)
    rows = [_median_row(runs[name]) for name in names]
    print()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}; date {time.strftime('%Y-%m-%d')}"
    )
    print(
        "| case | sim [s] | wall [s] | CPU [s] | sim wall [s] | sim CPU [s] | load | steps "
        "| events | Python calls / sim s | peak RSS [MiB] | target |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        load = "-".join(f"{x:.1f}" for x in r["load"])
        print(
            f"| {r['case']} | {r['t_sim']:g} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | "
            f"{r.get('sim_wall_s', float('nan')):.1f} | {r.get('sim_cpu_s', float('nan')):.1f} | "
            f"{load} | "
            f"{r.get('steps', '')} | "
            f"{r['events']} | {r.get('python_calls_per_sim_s', 0):.0f} | {r['peak_rss_mib']:.0f} | "
            f"{TARGETS.get(r['case'], '')} |"
        )
    by_case = {r["case"]: r for r in rows}
    for name, (floor, target) in FLOOR_TARGETS.items():
        if (
            name in by_case
            and floor in by_case
            and by_case[name]["t_sim"] == by_case[floor]["t_sim"]
        ):
            ratios = sorted(a["wall_s"] / b["wall_s"] for a, b in zip(runs[name], runs[floor]))
            spread = f", rounds {ratios[0]:.2f}-{ratios[-1]:.2f}" if len(ratios) > 1 else ""
            ratio = statistics.median(ratios)
            print(f"{name}: {ratio:.2f} x {floor} (target <= {target}{spread})")
    bar = next((r for r in rows if r["case"] == "numpy_bar"), None)
    if bar is not None:
        for r in rows:
            if r["case"] in ("periodic_1ms", "witness_1ms", "drake_floor") and (
                r["t_sim"] == bar["t_sim"]
            ):
                print(f"{r['case']}: {r['wall_s'] / bar['wall_s']:.2f} x the NumPy bar's wall time")
    pairs = (
        ("team_periodic_1ms", "periodic_1ms"),
        ("team_witness_1ms", "witness_1ms"),
        ("ring_team_periodic_N4", "ring_periodic_N4"),
        ("ring_team_periodic_N16", "ring_periodic_N16"),
        ("ring_team_periodic_N64", "ring_periodic_N64"),
        ("ring_team_periodic_N256", "ring_periodic_N256"),
        ("ring_team_periodic_N256", "ring_periodic_N256_2s"),
        ("ring_team_periodic_N256", "ring_periodic_N256_05s"),
        ("ring_team_periodic_N256_05s", "ring_periodic_N256_05s"),
        ("team_letter_periodic_10s", "letter_periodic_10s"),
        ("team_letter_witness_10s", "letter_witness_10s"),
        ("ring_team_floor_N256_05s", "ring_floor_N256_05s"),
    )
    for team, per in pairs:
        if team in by_case and per in by_case:
            a, b = by_case[team], by_case[per]
            scale = a["t_sim"] / b["t_sim"]  # per-follower measured over less, scaled
            note = f" (per_follower over {b['t_sim']:g} s, scaled x{scale:g})" if scale != 1 else ""
            print(f"{per} / {team}: {b['wall_s'] * scale / a['wall_s']:.2f} x faster{note}")
    for team, per in pairs:
        if team in by_case and per in by_case and "sim_wall_s" in by_case[team]:
            a, b = by_case[team], by_case.get(per, {})
            if "sim_wall_s" in b:
                scale = a["t_sim"] / b["t_sim"]
                print(
                    f"{per} / {team} without the build: "
                    f"{b['sim_wall_s'] * scale / a['sim_wall_s']:.2f} x wall, "
                    f"{b['sim_cpu_s'] * scale / a['sim_cpu_s']:.2f} x CPU"
                )
    cross = {}
    for r in rows:
        if r.get("mode", "").startswith("cross_"):
            cross.setdefault(r["mode"], {})[r["N"]] = r
    for mode in ("periodic", "witness"):
        per, team = cross.get(f"cross_per_follower_{mode}"), cross.get(f"cross_team_{mode}")
        if per and team:
            for N in sorted(set(per) & set(team)):
                a, b = team[N], per[N]
                print(
                    f"crossover, {mode}, N={N}: per_follower {b['wall_s']:.1f} s, team "
                    f"{a['wall_s']:.1f} s wall: team {b['wall_s'] / a['wall_s']:.2f} x faster "
                    f"(without the build {b['sim_wall_s'] / a['sim_wall_s']:.2f} x wall, "
                    f"{b['sim_cpu_s'] / a['sim_cpu_s']:.2f} x CPU)"
                )
    for mode in ("periodic", "witness", "floor", "team_periodic", "team_floor"):
        rings = {
            r["N"]: r
            for r in rows
            if r.get("mode") == mode
            and r["t_sim"] >= 20
            or (r.get("mode") == mode and mode in ("witness", "floor", "team_floor"))
        }
        for big in (16, 64, 256, 1024):
            if 4 in rings and big in rings:
                small, large = rings[4], rings[big]
                ratio = large["wall_per_follower_s"] / small["wall_per_follower_s"]
                per_step = ratio * small["steps"] / large["steps"]
                print(
                    f"{mode}: wall time per follower, N={big} / N=4: {ratio:.2f} "
                    f"(per follower and step: {per_step:.2f})"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
