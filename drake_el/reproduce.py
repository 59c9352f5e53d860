"""The letter's simulation with HODO orders 1, 2, 3, and the claims report
(drake-el reproduce): a batch of fixed cases (drake_el.batch.run_batch) on
the runner's Dask engine.

Library code: no printing, no exit codes (cli.py does that).
"""

import copy
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from drake_el.batch import BatchCase, checked_engine, run_batch
from drake_el.choices import choices_text
from drake_el.claims import ZENO_PROBE_T, claims_report
from drake_el.files import atomic_write_text
from drake_el.resources import check_memory
from drake_el.results import (
    DIAGRAM_FILES,
    FIGURE_FILES,
    REPLAY_FILES,
    RUN_FILES,
    FolderLayout,
    metrics,
)
from drake_el.scenario import Scenario, ScenarioError, load_scenario, replace, validate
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


def folder_layout(orders) -> FolderLayout:
    """What reproduce writes: files at the top, {order<m>: its run's files}."""
    top = ("summary.json", "report.md", *FIGURE_FILES, *DIAGRAM_FILES)
    return FolderLayout("reproduce", top, {f"order{m}": RUN_FILES + REPLAY_FILES for m in orders})


ZENO_PROBE = "zeno_probe"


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
    from drake_el.builder import build_diagram
    from drake_el.results import write_diagram
    from drake_el.theory import theory_report

    base = load_scenario() if base is None else validate(base)
    if t_final is not None:
        t_final = positive_number("t_final", t_final)  # bad input before any file
    checked_progress(progress, "progress(key, t)")
    jobs, scheduler = checked_engine(jobs, scheduler, client)
    outdir = Path(outdir)
    orders = tuple(orders)
    if not orders:
        raise ScenarioError("orders: expected at least one HODO order")
    order_scenario(base, max(orders))  # names the gains it needs: all of the highest order
    scenarios = {m: order_scenario(base, m) for m in orders}  # bad input before any file
    check_memory(scenarios[max(orders)], t_final or base.t_final)
    main_order = max(orders)
    cases = [BatchCase(f"order{m}", scenarios[m], t_final, outdir / f"order{m}") for m in orders]
    cases.append(BatchCase(ZENO_PROBE, zeno_probe_scenario(base, t_final)))  # its own t_final
    side_jobs = {}

    def on_progress(key: str, t: float) -> None:
        if progress is not None and key != ZENO_PROBE:
            progress(int(key.removeprefix("order")), t)

    # What needs no run (Theorems 1-3, the diagram) is done in a thread
    # while the runs go on in their workers, once the folder is marked.
    with ThreadPoolExecutor(max_workers=1) as side:

        def before_runs() -> None:
            side_jobs["theory"] = side.submit(theory_report, scenarios[main_order])
            side_jobs["diagram"] = side.submit(
                lambda: write_diagram(outdir, build_diagram(scenarios[main_order]).diagram)
            )

        def report(outcomes: dict) -> dict:
            theory_checks = side_jobs["theory"].result()
            side_jobs["diagram"].result()
            return _report(outdir, orders, outcomes, theory_checks)

        try:
            return run_batch(
                outdir,
                folder_layout(orders),
                cases,
                report=report,
                before_runs=before_runs,
                on_progress=on_progress,
                client=client,
                scheduler=scheduler,
                jobs=jobs,
            )
        except BaseException:  # e.g. Ctrl-C: the side jobs not started are dropped
            side.shutdown(wait=False, cancel_futures=True)
            raise


def _report(outdir: Path, orders: tuple, outcomes: dict, theory_checks: dict) -> dict:
    """Figs. 3-5, report.md and summary.json's content from the outcomes;
    when a run's worker died, no report: a summary saying so."""
    from drake_el import plots
    from drake_el.theory import add_run_measurements

    failed = {k: o.failure for k, o in outcomes.items() if o.result is None}
    if failed:
        reason = "; ".join(f"{k}: {why}" for k, why in failed.items())
        return {"complete": False, "reason": f"failed: {reason}", "failed": failed}
    main_order = max(orders)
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
    return {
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
