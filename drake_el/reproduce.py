"""The letter's simulation with HODO orders 1, 2, 3, and the claims report
(drake-el reproduce): a batch of fixed cases on the runner's Dask engine.

Library code: no printing, no exit codes (cli.py does that).
"""

import copy
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from drake_el.choices import choices_text
from drake_el.claims import ZENO_PROBE_T, claims_report
from drake_el.files import atomic_write_text, holds_folder_locks, lock_folder, write_json
from drake_el.resources import check_memory
from drake_el.results import (
    DIAGRAM_FILES,
    FIGURE_FILES,
    REPLAY_FILES,
    RUN_FILES,
    RUN_QUEUED,
    RUN_STARTED,
    mark_started,
    metrics,
    write_run,
)
from drake_el.runner import Case, checked_jobs, checked_scheduler, run_cases
from drake_el.scenario import Scenario, ScenarioError, load_scenario, replace, validate
from drake_el.scenario_types import StopKind
from drake_el.simulate import checked_progress, positive_number


def zeno_probe_scenario(base: Scenario, t_final: float | None = None) -> Scenario:
    """The letter's trigger as written on ``base``: witness detection of
    h_i = 0 (a continuous-mode base has no trigger to probe), no
    min_interval, over ZENO_PROBE_T or the runs' horizon ``t_final``
    (default: the base's) if that is shorter."""
    horizon = min(ZENO_PROBE_T, base.t_final if t_final is None else t_final)
    return replace(
        base, **{"trigger.mode": "witness", "trigger.min_interval": 0.0, "t_final": horizon}
    )


def order_scenario(base: Scenario, order: int) -> Scenario:
    """The scenario with an order-``order`` HODO whose gains are the first
    ``order`` of the base gains (our choice: the letter gives K_i1..K_i3 only
    for m = 3)."""
    s = copy.deepcopy(base)
    obs = s.observer
    available = len(obs.gain_matrices or obs.gains)
    key = "observer.gain_matrices" if obs.gain_matrices else "observer.gains"
    if order > available:
        raise ScenarioError(
            f"{key}: reproduce runs HODO orders 1-3 with the first m gains, so it needs "
            f"at least {order}, got {available}"
        )
    s.observer.order = order
    if obs.gain_matrices:
        s.observer.gain_matrices = obs.gain_matrices[:order]
    else:
        s.observer.gains = list(obs.gains[:order])
    try:
        return validate(s)
    except ScenarioError as e:  # valid at the scenario's order, not at this one
        raise ScenarioError(
            f"reproduce's order-{order} HODO (the first {order} of {key}): {e}"
        ) from None


def folder_layout(orders) -> tuple[tuple[str, ...], dict[str, tuple[str, ...]]]:
    """What reproduce writes: (files at the top, {order<m>: its run's files})."""
    top = ("summary.json", "report.md", *FIGURE_FILES, *DIAGRAM_FILES)
    return top, {f"order{m}": RUN_FILES + REPLAY_FILES for m in orders}


ZENO_PROBE = "zeno_probe"


@holds_folder_locks
def reproduce(
    outdir: Path,
    *,
    base: Scenario | None = None,
    t_final: float | None = None,
    orders=(1, 2, 3),
    jobs: int | None = None,
    progress: Callable[[object, float], None] | None = None,
    scheduler: str | None = None,
    client=None,
) -> dict:
    """Runs the letter for each HODO order, and a short probe of its trigger
    as written, on Dask (:func:`drake_el.runner.run_cases`), and writes
    Figs. 3-5, report.md and summary.json into ``outdir``, each run in
    ``order<m>/`` as it ends.

    Args:
        outdir: the results folder.
        base: the base scenario (default: the letter's).
        t_final: the runs' horizon (default: the base's).
        orders: the HODO orders (the first m of the base's gains each).
        jobs, scheduler, client: where the runs go (see run_cases).
        progress: receives (order, simulated time) of the runs in progress.

    Returns:
        summary.json's content; ``complete`` is False when a run stopped
        early or its worker died (then no report is written).

    Raises:
        ScenarioError: bad input, before any file is written.
        KeyboardInterrupt: after Ctrl-C, with every run's partial results
            written and the folder marked incomplete (by the caller).
    """
    from drake_el import plots
    from drake_el.builder import build_diagram
    from drake_el.results import check_output_folder, write_diagram
    from drake_el.theory import add_run_measurements, theory_report

    base = load_scenario() if base is None else validate(base)
    if t_final is not None:
        t_final = positive_number("t_final", t_final)  # bad input before any file
    checked_progress(progress, "progress(key, t)")
    jobs = checked_jobs(jobs, local=scheduler is None and client is None)
    scheduler = checked_scheduler(scheduler)
    outdir = Path(outdir)
    orders = tuple(orders)
    if not orders:
        raise ScenarioError("orders: expected at least one HODO order")
    order_scenario(base, max(orders))  # names the gains it needs: all of the highest order
    scenarios = {m: order_scenario(base, m) for m in orders}  # bad input before any file
    check_memory(scenarios[max(orders)], t_final or base.t_final)
    check_output_folder(outdir, *folder_layout(orders), "outdir", kind="reproduce")
    lock_folder(outdir, "outdir")  # one writer at a time
    mark_started(outdir, "reproduce")
    main_order = max(orders)
    folders = {f"order{m}": outdir / f"order{m}" for m in orders}
    for folder in folders.values():
        mark_started(folder, "run", reason=RUN_QUEUED)
    cases = [Case(f"order{m}", scenarios[m], t_final) for m in orders]
    cases.append(Case(ZENO_PROBE, zeno_probe_scenario(base, t_final)))  # its own t_final
    outcomes: dict = {}
    started: set = set()

    def on_outcome(outcome) -> None:
        outcomes[outcome.key] = outcome
        if outcome.key in folders:
            write_outcome(folders[outcome.key], outcome, t_final)

    def on_progress(key: str, t: float) -> None:
        if key not in folders:
            return
        if key not in started:
            started.add(key)
            write_json(folders[key] / "summary.json", {"complete": False, "reason": RUN_STARTED})
        if progress is not None:
            progress(int(key.removeprefix("order")), t)

    # What needs no run (Theorems 1-3, the diagram) is done in a thread
    # while the runs go on in their workers.
    with ThreadPoolExecutor(max_workers=1) as side:
        theory = side.submit(theory_report, scenarios[main_order])
        diagram_files = side.submit(
            lambda: write_diagram(outdir, build_diagram(scenarios[main_order]).diagram)
        )
        try:
            run_cases(
                cases,
                on_outcome=on_outcome,
                on_progress=on_progress,
                client=client,
                scheduler=scheduler,
                jobs=jobs,
            )
        except BaseException:  # e.g. Ctrl-C: the side jobs not started are dropped
            side.shutdown(wait=False, cancel_futures=True)
            raise
        theory_checks = theory.result()
        diagram_files.result()

    failed = {k: o.failure for k, o in outcomes.items() if o.result is None}
    if failed:
        reason = "; ".join(f"{k}: {why}" for k, why in failed.items())
        data = {"complete": False, "reason": f"failed: {reason}", "failed": failed}
        write_json(outdir / "summary.json", data)
        return data
    by_order = {m: outcomes[f"order{m}"].result for m in orders}
    zeno_probe = outcomes[ZENO_PROBE].result
    main = by_order[main_order]
    m = metrics(main)
    checks = add_run_measurements(
        theory_checks,
        m["min_inter_event_time"],
        m["events_per_follower"],
        main.t_reached,
        (main.stop_kind, main.reason),
    )
    plots.save_figure(plots.observer_figure(by_order), outdir / "observer.png")
    plots.save_figure(plots.tracking_figure(main), outdir / "tracking.png")
    plots.save_figure(plots.triggers_figure(main), outdir / "triggers.png")
    report, rows = claims_report(by_order, zeno_probe, checks, time.strftime("%Y-%m-%d"))
    atomic_write_text(outdir / "report.md", report)
    complete = all(r.complete for r in by_order.values())
    data = {
        "complete": complete,
        "reason": "finished"
        if complete
        else "; ".join(f"order {k}: {r.reason}" for k, r in by_order.items() if not r.complete),
        "t_final": main.t_reached,
        "num_followers": main.num_followers,
        **m,
        "wall_time_s": {k: r.wall_time_s for k, r in by_order.items()},
        "claims": rows,
        "zeno_probe": {
            "complete": zeno_probe.complete,
            "reason": zeno_probe.reason,
            "t_requested": zeno_probe.scenario.t_final,  # ZENO_PROBE_T, or a shorter t_final
        },
        "checks": checks,
        "choices": choices_text(main.scenario),
        "stop_kinds": {k: r.stop_kind for k, r in by_order.items()},
    }
    write_json(outdir / "summary.json", data)
    return data


def write_outcome(folder: Path, outcome, t_final: float | None) -> None:
    """A run's folder from its outcome: its files (no figures), or, when
    its worker died, a summary saying so (stop_kind "failed"). A run's
    folder holds its trajectories, so it gets its replay.html too."""
    if outcome.result is None:
        write_json(
            folder / "summary.json",
            {"complete": False, "stop_kind": StopKind.FAILED.value, "reason": outcome.failure},
        )
        return
    write_run(
        folder,
        outcome.result,
        figures=False,
        replay=True,
        extra={"t_requested": t_final, "worker": outcome.worker},
    )
