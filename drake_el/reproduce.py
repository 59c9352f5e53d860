"""The letter's simulation with HODO orders 1, 2, 3, and the claims report.

Library code: no printing, no exit codes (cli.py does that).
"""

import contextlib
import copy
import multiprocessing as mp
import multiprocessing.resource_tracker
import os
import queue as queue_module
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from drake_el.choices import choices_text
from drake_el.claims import claims_report
from drake_el.files import write_json
from drake_el.results import (
    RUN_QUEUED,
    RUN_STARTED,
    mark_started,
    metrics,
    write_run,
)
from drake_el.scenario import Scenario, ScenarioError, load_scenario, replace, validate
from drake_el.simulate import Result, checked_progress, positive_number, run
from drake_el.systems.arguments import shown


def zeno_probe_scenario(base: Scenario) -> Scenario:
    """The letter's trigger as written on ``base``: witness detection of
    h_i = 0 (a continuous-mode base has no trigger to probe), no
    min_interval."""
    return replace(base, **{"trigger.mode": "witness", "trigger.min_interval": 0.0})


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


# After a Ctrl-C, how long run_many waits for the runs to stop (each at its
# next chunk, 0.1 s of simulated time) and write their partial results.
INTERRUPT_GRACE_S = 30.0

# State of a worker process (set by _init_worker and _worker, never in the
# parent). "running": a run is in progress (see _watch_parent).
_worker_state = {"interrupted": False, "progress_queue": None, "running": False}


# Blocked while the workers start (they inherit the mask): a Ctrl-C, or a
# SIGTERM, waits until _init_worker has installed their handlers.
_HELD_SIGNALS = {signal.SIGINT, signal.SIGTERM}


def _on_sigint(signum, frame) -> None:
    _worker_state["interrupted"] = True


# How often a worker looks whether its parent process is still there.
PARENT_POLL_S = 1.0


def _watch_parent(parent_pid: int) -> None:
    """In a worker, a daemon thread: when the parent process is gone (killed,
    say), the run in progress stops at its next chunk and writes its
    partial results, and the worker then exits. multiprocessing.Pool's
    workers would otherwise wait for tasks for ever (seen: the idle workers
    of a killed parent)."""
    signal.pthread_sigmask(signal.SIG_BLOCK, _HELD_SIGNALS)  # this thread only
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    _worker_state["interrupted"] = True
    while _worker_state["running"]:
        time.sleep(0.05)
    os._exit(1)


def _init_worker(progress_queue, parent_pid: int) -> None:
    """Pool initializer, in each worker process before its first task.

    A worker starts with SIGINT blocked (run_many blocks it while it spawns
    the workers, and the mask is inherited), so that a Ctrl-C during its
    start-up (unpickling, importing pydrake) waits until here. From now on
    SIGINT only sets a flag, which the run's progress callback turns into a
    KeyboardInterrupt: the run stops between two chunks with everything it
    has logged (simulate.run), and _worker writes it. A SIGINT that the
    parent ignores (a background job) stays ignored. SIGTERM, held too
    while the worker starts, keeps its default: Pool.terminate() ends idle
    workers with it (drake-el's command line takes a SIGTERM sent to itself
    as Ctrl-C and passes SIGINT on)."""
    _worker_state["progress_queue"] = progress_queue
    # Started while SIGINT and SIGTERM may still be blocked; it blocks them
    # itself too, so that they go to the main thread.
    threading.Thread(
        target=_watch_parent,
        args=(parent_pid,),
        name="watch_parent",
        daemon=True,
    ).start()
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_sigint)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _HELD_SIGNALS)


def _worker(
    scenario: Scenario, t_final: float | None, key, outdir: Path | None = None
) -> Result | None:
    """One run in a worker process; None, and its folder left with its
    "queued" placeholder, when a Ctrl-C came before the run started (the
    parent then raises KeyboardInterrupt and uses no result)."""
    if _worker_state["interrupted"]:
        return None
    last = [0.0]
    progress_queue = _worker_state["progress_queue"]

    def report(t):
        if _worker_state["interrupted"]:
            raise KeyboardInterrupt  # run() ends the run here, as for Ctrl-C
        now = time.monotonic()
        if progress_queue is not None and (now - last[0] > 0.5):
            last[0] = now
            progress_queue.put((key, t))

    _worker_state["running"] = True
    try:
        return _run_and_write(scenario, t_final, report, outdir)
    finally:
        _worker_state["running"] = False


def _run_and_write(scenario: Scenario, t_final, progress, outdir: Path | None) -> Result:
    """One run, and its files (no figures) in ``outdir`` as soon as it ends:
    in a worker, runs that end early write while the others run."""
    if outdir is not None:  # its placeholder said "queued" until now
        write_json(Path(outdir) / "summary.json", {"complete": False, "reason": RUN_STARTED})
    result = run(scenario, t_final=t_final, progress=progress)
    if outdir is not None:
        write_run(outdir, result, figures=False, extra={"t_requested": t_final})
    return result


class WorkerDied(RuntimeError):
    """A worker process ended without returning its run (killed, or aborted
    by a C++ assertion, which Python cannot catch)."""


def _wait(
    pending: dict,
    progress_queue,
    progress,
    timeout: float | None = None,
    workers=(),
    lost: int = 0,
) -> bool:
    """Waits for every AsyncResult of ``pending`` but ``lost`` (the tasks of
    dead workers, which never return), passing progress on; False if
    ``timeout`` seconds passed first. Raises WorkerDied when one of
    ``workers`` (the pool's processes, which never exit while it runs) has
    ended: multiprocessing.Pool would wait for its task for ever."""
    deadline = None if timeout is None else time.monotonic() + timeout
    while sum(not p.ready() for p in pending.values()) > lost:
        if deadline is not None and time.monotonic() >= deadline:
            return False
        dead = [w for w in workers if w.exitcode is not None]
        if dead:
            codes = ", ".join(str(w.exitcode) for w in dead)
            raise WorkerDied(
                f"a run's worker process ended without its result (exit code {codes}; "
                "a negative code is the signal that killed it)"
            )
        if progress_queue is None:
            time.sleep(0.2)
            continue
        try:
            key, t = progress_queue.get(timeout=0.2)
        except queue_module.Empty:
            continue
        progress(key, t)
    return True


def _interrupt_workers() -> None:
    """Passes a Ctrl-C on to this process's worker processes. From a
    terminal they have it already (it goes to the whole process group); a
    second one only sets the same flag."""
    for child in mp.active_children():
        with contextlib.suppress(OSError):
            os.kill(child.pid, signal.SIGINT)


def checked_jobs(jobs) -> int | None:
    """``jobs`` if it is None (the default) or an integer >= 1 (as the CLI's
    --jobs), else ScenarioError: run_many, compare and reproduce check it
    before writing anything."""
    if jobs is not None and (
        isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1
    ):
        raise ScenarioError(f"jobs: expected None or an integer >= 1, got {shown(jobs)}")
    return None if jobs is None else int(jobs)


def run_many(
    scenarios: dict,
    *,
    t_final: float | None = None,
    jobs: int | None = None,
    progress: Callable[[object, float], None] | None = None,
    outdirs: dict | None = None,
) -> dict:
    """Runs several scenarios, in parallel processes when ``jobs`` > 1.
    ``progress(key, t)`` receives the simulated time of each run. With
    ``outdirs`` (key -> folder), each run's files (results.write_run, no
    figures) are written by its own process as soon as it ends; each folder
    says "complete": false from the start.

    Ctrl-C (KeyboardInterrupt in this process, SIGINT in the workers) stops
    every run at its next chunk; each writes its partial results (marked
    incomplete) into its folder, within INTERRUPT_GRACE_S, and then
    run_many raises KeyboardInterrupt. A run not started keeps its
    placeholder summary.

    By default every run gets its own process (up to twice the cores): for
    runs of similar length, time-slicing three runs over two cores ends
    sooner than running two and then the third."""
    checked_progress(progress, "progress(key, t)")
    cores = os.cpu_count() or 1
    jobs = min(len(scenarios), checked_jobs(jobs) or 2 * cores)
    if outdirs is not None:
        for key in scenarios:
            mark_started(outdirs[key], "run", reason=RUN_QUEUED)
    if jobs <= 1:
        out = {}
        for key, s in scenarios.items():
            report = (lambda t, k=key: progress(k, t)) if progress else None
            out[key] = _run_and_write(s, t_final, report, outdirs[key] if outdirs else None)
            if out[key].stop_kind == "interrupted":
                raise KeyboardInterrupt  # Ctrl-C: the runs not started are not started
        return out
    ctx = mp.get_context("spawn")
    q = ctx.Queue() if progress else None
    # Started now, not inside ctx.Pool(): starting it unblocks SIGINT and
    # SIGTERM in this process (resource_tracker.ensure_running), which would
    # undo the block below and let a Ctrl-C kill workers in their start-up.
    multiprocessing.resource_tracker.ensure_running()
    # The workers inherit the blocked SIGINT and SIGTERM; _init_worker
    # unblocks them.
    unblocked = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD_SIGNALS)
    try:
        pool = ctx.Pool(jobs, initializer=_init_worker, initargs=(q, os.getpid()))
    except BaseException:
        signal.pthread_sigmask(signal.SIG_SETMASK, unblocked)
        raise
    with pool:  # terminates the workers on the way out
        pending, workers = {}, []
        try:
            try:
                for key, s in scenarios.items():
                    outdir = outdirs[key] if outdirs else None
                    pending[key] = pool.apply_async(_worker, (s, t_final, key, outdir))
            finally:
                # A Ctrl-C held meanwhile is raised here, with the runs submitted.
                signal.pthread_sigmask(signal.SIG_SETMASK, unblocked)
            # The pool's processes, as started (Pool's own list changes when
            # it replaces a dead one, and then the lost task never returns).
            workers = list(pool._pool)
            _wait(pending, q, progress, workers=workers)
        except (KeyboardInterrupt, WorkerDied):
            # The other runs stop at their next chunk and write their
            # partial results (marked incomplete), as after Ctrl-C.
            _interrupt_workers()
            lost = sum(w.exitcode is not None for w in workers)
            _wait(pending, q, progress, timeout=INTERRUPT_GRACE_S, lost=lost)
            raise
        return {key: p.get() for key, p in pending.items()}


def reproduce(
    outdir: Path,
    *,
    base: Scenario | None = None,
    t_final: float | None = None,
    orders=(1, 2, 3),
    jobs: int | None = None,
    progress: Callable[[object, float], None] | None = None,
) -> dict:
    """Runs the letter for each HODO order and writes Figs. 3-5, report.md
    and summary.json into ``outdir``. Returns the summary."""
    from drake_el import plots
    from drake_el.builder import build_diagram
    from drake_el.results import check_output_folder, mark_started, write_diagram
    from drake_el.theory import add_run_measurements, theory_report

    base = load_scenario() if base is None else validate(base)
    if t_final is not None:
        t_final = positive_number("t_final", t_final)  # bad input before any file
    jobs = checked_jobs(jobs)
    outdir = Path(outdir)
    orders = tuple(orders)
    if not orders:
        raise ScenarioError("orders: expected at least one HODO order")
    order_scenario(base, max(orders))  # names the gains it needs: all of the highest order
    scenarios = {m: order_scenario(base, m) for m in orders}  # bad input before any file
    check_output_folder(outdir, "reproduce", "outdir")
    mark_started(outdir, "reproduce")
    main_order = max(orders)
    # What needs no run (Theorem 1-3 checks, the diagram, the short probe of
    # the letter as written) is done in a thread while the runs go on in
    # their processes: the main process only waits for them.
    with ThreadPoolExecutor(max_workers=1) as side:
        theory = side.submit(theory_report, scenarios[main_order])
        diagram_files = side.submit(
            lambda: write_diagram(outdir, build_diagram(scenarios[main_order]).diagram)
        )
        probe = side.submit(run, zeno_probe_scenario(base), t_final=1.0)
        try:
            by_order = run_many(
                scenarios,
                t_final=t_final,
                jobs=jobs,
                progress=progress,
                outdirs={order: outdir / f"order{order}" for order in orders},
            )
        except BaseException:  # e.g. Ctrl-C: the side jobs not started are dropped
            side.shutdown(wait=False, cancel_futures=True)
            raise
        zeno_probe, theory_checks = probe.result(), theory.result()
        diagram_files.result()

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
    date = time.strftime("%Y-%m-%d")
    report, rows = claims_report(by_order, zeno_probe, checks, date)
    from drake_el.files import atomic_write_text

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
        "zeno_probe": {"complete": zeno_probe.complete, "reason": zeno_probe.reason},
        "checks": checks,
        "choices": choices_text(by_order[max(by_order)].scenario),
        "stop_kinds": {k: r.stop_kind for k, r in by_order.items()},
    }
    write_json(outdir / "summary.json", data)
    return data
