"""One batch of runs into one results folder: the skeleton that reproduce,
compare and study share.

:func:`run_batch` owns what every batch does to its folder: the check of
the folder (before anything is written), its lock, the top marker that
says the batch has not finished, each case's folder marked queued and then
started, the runs on Dask (:func:`drake_el.runner.run_cases`), each
outcome written as it arrives, and the final marker, written last. A
command hands it what is its own: its cases, how an outcome becomes files,
its report, and what its marker says after a failure. Library code: no
printing.

The promises (docs/robustness.md): a finished batch's marker
(``"complete": true`` where it is) is written after every other file; an
interrupted batch leaves every run written so far, the cases not started
marked queued and the top marker incomplete; a case that fails (its worker
died) fails alone.
"""

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from drake_el.files import holds_folder_locks, lock_folder, write_json
from drake_el.results import RUN_QUEUED, RUN_STARTED, FolderLayout, mark_started, write_run
from drake_el.runner import Case, Outcome, checked_jobs, checked_scheduler, run_cases
from drake_el.scenario_types import StopKind


@dataclass(frozen=True)
class BatchCase:
    """One case of a batch: ``scenario`` run to ``t_final`` (None: the
    scenario's own), known by ``key`` (unique in the batch), written into
    ``folder`` (None: a case with no folder of its own, whose outcome only
    the report reads, as reproduce's Zeno probe)."""

    key: str
    scenario: object  # drake_el.scenario.Scenario
    t_final: float | None = None
    folder: Path | None = None


def checked_engine(jobs, scheduler, client) -> tuple[int | None, str | None]:
    """(jobs, scheduler) checked as run_cases takes them (the scheduler
    reached), for a command to call before it touches its folder."""
    jobs = checked_jobs(jobs, local=scheduler is None and client is None)
    return jobs, checked_scheduler(scheduler)


def write_run_outcome(case: BatchCase, outcome: Outcome) -> None:
    """A case's run folder from its outcome (reproduce's and compare's):
    the run's files (no figures, its replay.html), or, when its worker
    died, a summary saying so (stop_kind "failed"). A case without a
    folder is left to the report."""
    if case.folder is None:
        return
    if outcome.result is None:
        write_json(
            case.folder / "summary.json",
            {"complete": False, "stop_kind": StopKind.FAILED.value, "reason": outcome.failure},
        )
        return
    write_run(
        case.folder,
        outcome.result,
        figures=False,
        replay=True,
        extra={"t_requested": case.t_final, "worker": outcome.worker},
    )


@holds_folder_locks
def run_batch(
    outdir: Path,
    layout: FolderLayout,
    cases: Sequence[BatchCase],
    *,
    report: Callable[[dict[str, Outcome]], dict],
    write_case: Callable[[BatchCase, Outcome], object] = write_run_outcome,
    started: dict | None = None,
    on_failure: Callable[[BaseException], dict | None] | None = None,
    before_runs: Callable[[], None] | None = None,
    on_progress: Callable[[str, float], None] | None = None,
    mark_queued: bool = True,
    key: str = "outdir",
    client=None,
    scheduler: str | None = None,
    jobs: int | None = None,
) -> dict:
    """Runs ``cases`` on Dask into ``outdir`` and returns the marker's
    content. Bad input is the caller's to refuse before this is called
    (its scenarios, :func:`checked_engine`); this refuses the folder
    (ScenarioError naming ``key``) before it writes anything.

    In order: ``layout.check``; the folder locked (one writer at a time);
    the top marker written: ``started`` into ``layout.marker``, or (None)
    :func:`drake_el.results.mark_started` for ``layout.kind``, which also
    removes an earlier run's files; with ``mark_queued``, each case's
    folder marked "run queued; not started"; ``before_runs()``; the runs,
    each case's folder marked "run started" when its run starts and
    ``write_case(case, outcome)`` called for every outcome (finished,
    stopped early, interrupted, or without a result when its worker died);
    then ``report(outcomes)`` (outcomes by key, in the order they came),
    which writes the command's own files and returns the marker's content,
    written last.

    Args:
        outdir: the batch's folder (created).
        layout: what the command writes there, and its marker's name.
        cases: the cases, with unique keys; submitted in this order.
        report: the command's report (see above).
        write_case: a case's files from its outcome (default: a run folder,
            :func:`write_run_outcome`).
        started: the marker's content while the batch runs (None: the
            placeholder of mark_started).
        on_failure: after a failure or Ctrl-C (before it is raised again):
            writes what the command keeps and returns the marker's new
            content (None: the marker stays as it is: incomplete).
        before_runs: called once the folder is marked, before the first run
            (work that writes into the folder alongside the runs).
        on_progress: receives (key, simulated time) of the runs in progress.
        mark_queued: whether the cases' folders are marked queued first (a
            study's are not: a done case's folder is kept as it is).
        key: the argument that names the folder in messages.
        client, scheduler, jobs: where the runs go (see run_cases).

    Raises:
        ScenarioError: the folder cannot be used, before anything is written.
        KeyboardInterrupt: after Ctrl-C, once every run in progress is written.
    """
    outdir = Path(outdir)
    layout.check(outdir, key)
    lock_folder(outdir, key)
    if started is None:
        mark_started(outdir, layout.kind)
    else:
        write_json(outdir / layout.marker, started)
    by_key = {c.key: c for c in cases}
    if mark_queued:
        for case in cases:
            if case.folder is not None:
                mark_started(case.folder, "run", reason=RUN_QUEUED)
    outcomes: dict[str, Outcome] = {}
    running: set[str] = set()

    def outcome_came(outcome: Outcome) -> None:
        outcomes[outcome.key] = outcome
        write_case(by_key[outcome.key], outcome)

    def progress(case_key: str, t: float) -> None:
        folder = by_key[case_key].folder
        # A late message of a run already written must not mark it again.
        if case_key not in running and case_key not in outcomes and folder is not None:
            running.add(case_key)
            mark_started(folder, "run", reason=RUN_STARTED)
        if on_progress is not None:
            on_progress(case_key, t)

    try:
        if before_runs is not None:
            before_runs()
        run_cases(
            [Case(c.key, c.scenario, c.t_final) for c in cases],
            on_outcome=outcome_came,
            on_progress=progress,
            client=client,
            scheduler=scheduler,
            jobs=jobs,
        )
    except BaseException as e:
        data = None if on_failure is None else on_failure(e)
        if data is not None:
            write_json(outdir / layout.marker, data)
        raise
    data = report(outcomes)
    write_json(outdir / layout.marker, data)
    return data


__all__ = ["BatchCase", "checked_engine", "run_batch", "write_run_outcome"]
