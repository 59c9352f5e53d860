"""drake-el study: a study's cases run on Dask, written into a results
folder that a second run of the same command completes.

The folder::

    study.json            the study, its seed, the package versions, "complete"
    runs.csv, runs.parquet one row per case (see study_report.ROW_COLUMNS)
    study.md              the tables and what they show
    tradeoff.png          (a grid) events against tracking error
    distributions.png     (random draws) tracking error and events
    cases/<id>/summary.json  each case (+ trajectories.npz, events.csv, figures if kept)

A case is done when its summary.json has its id, a result of the
simulation (finished, or stopped by Zeno detection, divergence, a stall or
an error of the run) and the files the study keeps; an interrupted case,
one whose worker died, one without a kept file and a missing one run
again. The id is the case's scenario (t_final included), so an edit of the
study that changes a scenario makes new cases; what the study computes
from a case's stored numbers (consensus, with consensus_tolerance) is
computed again on every run. Library code: no printing.
"""

import json
import platform
import time
from collections.abc import Callable
from pathlib import Path

from drake_el.batch import BatchCase, checked_engine, run_batch
from drake_el.files import holds_folder_locks, lock_folder, write_json
from drake_el.resources import check_memory
from drake_el.results import FolderLayout, machine_description, mark_started, write_run
from drake_el.runner import Outcome
from drake_el.scenario import ScenarioError
from drake_el.scenario_types import StopKind
from drake_el.study import Study, StudyCase, load_study, study_cases
from drake_el.text import shown

CASES = "cases"
STUDY_FILES = ("study.json", "runs.csv", "runs.parquet", "study.md")
FIGURES = ("tradeoff.png", "distributions.png")
# A case's stop_kind that is a result of its simulation (kept on resume).
RESULT_KINDS = tuple(
    k.value
    for k in (
        StopKind.FINISHED,
        StopKind.ZENO,
        StopKind.DIVERGENCE,
        StopKind.STALLED,
        StopKind.ERROR,
    )
)
FAILED = StopKind.FAILED.value  # stop_kind of a case without a result (its worker died)


def versions() -> dict:
    """The versions of the packages a study's numbers depend on."""
    from importlib import metadata

    out = {"python": platform.python_version()}
    for name in ("drake-el", "drake", "numpy", "dask", "distributed", "pandas", "pyarrow"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def case_folder(outdir: Path, case: StudyCase) -> Path:
    return Path(outdir) / CASES / case.case_id


def kept_files(study: Study) -> tuple[str, ...]:
    """The files each case's folder holds beyond summary.json (``keep``)."""
    keep = study.settings.keep
    return (
        *(("trajectories.npz",) if keep.trajectories else ()),
        *(("events.csv",) if keep.events else ()),
        *(("observer.png", "tracking.png", "triggers.png") if keep.figures else ()),
    )


def stored_case(outdir: Path, case: StudyCase, study: Study) -> dict | None:
    """The summary.json of ``case`` if its folder holds its result and
    every file the study keeps, else None (the case runs again). Its
    ``metrics`` get the consensus of this study's consensus_tolerance
    (recomputed from the stored last-10 % error); ``stale`` says whether
    the stored summary had another tolerance."""
    from drake_el.study_report import reached_consensus

    folder = case_folder(outdir, case)
    try:
        data = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("case_id") != case.case_id:
        return None
    metrics = data.get("metrics")
    if data.get("stop_kind") not in RESULT_KINDS or not isinstance(metrics, dict):
        return None
    listed = data.get("files") if isinstance(data.get("files"), list) else []
    if any(name not in listed or not (folder / name).is_file() for name in kept_files(study)):
        return None
    tolerance = study.settings.consensus_tolerance
    consensus = reached_consensus(
        metrics.get("complete"), metrics.get("tracking_error_last_10pct"), tolerance
    )
    data["stale"] = (
        data.get("consensus_tolerance") != tolerance or metrics.get("consensus") != consensus
    )
    data["consensus_tolerance"] = tolerance
    metrics["consensus"] = consensus
    return data


def folder_layout() -> FolderLayout:
    """What a study writes: its tables and figures at the top, its cases
    under cases/, and study.json, which says whether it finished."""
    return FolderLayout("study", STUDY_FILES + FIGURES, {CASES: ()}, marker="study.json")


def check_study_folder(outdir: Path) -> None:
    """Refuses (ScenarioError naming --output) a folder a study cannot use:
    not a folder, one of another command's kind (a run's, reproduce's or
    compare's: see folder_kinds.folder_kinds) or inside one's, or one
    where a study's file name is a folder, a FIFO or a device."""
    folder_layout().check(Path(outdir), "--output")


@holds_folder_locks
def run_study(
    study: Study | str | Path,
    outdir: str | Path,
    *,
    t_final: float | None = None,
    scheduler: str | None = None,
    jobs: int | None = None,
    client=None,
    on_case: Callable[[int, int, int], None] | None = None,
    on_start: Callable[[int, int], None] | None = None,
) -> dict:
    """Runs every case of ``study`` not done yet in ``outdir`` and writes
    the tables, figures and study.md.

    Args:
        study: a :class:`drake_el.study.Study`, or a study file's path.
        outdir: the study's folder (created; a second run resumes it).
        t_final: every case's horizon (default: the study's, else the
            base scenario's); refused when the study varies t_final (a
            grid or draws over it give each case its own).
        scheduler, jobs, client: where the cases run (see
            :func:`drake_el.runner.run_cases`).
        on_case: receives (cases ended in this run, cases to run, failed)
            after each case.
        on_start: receives (cases to run, cases already done) before the
            first run.

    Returns:
        study.json's content. ``complete`` is True once every case has a
        result; False when a case failed (its worker died: ``failed``
        counts them, and the same call runs them again).

    Raises:
        ScenarioError: a bad study or argument, before anything is written.
        KeyboardInterrupt: after Ctrl-C, with every run in progress written
            (incomplete) and study.json saying the study is incomplete.
    """
    from drake_el import study_report
    from drake_el.study_report import row

    if not isinstance(study, Study):
        study = load_study(study)
    if t_final is not None:
        from drake_el.simulate import positive_number

        t_final = positive_number("t_final", t_final)
    jobs, scheduler = checked_engine(jobs, scheduler, client)
    cases = study_cases(study, t_final)  # every case validated before anything runs
    for c in cases:
        try:
            check_memory(c.scenario, c.scenario.t_final)
        except ScenarioError as e:
            raise ScenarioError(f"case {c.case_id} ({shown(c.varied)}): {e}") from None
    outdir = Path(outdir)
    check_study_folder(outdir)
    # Locked before the done cases are read (run_batch holds it from here on).
    lock_folder(outdir, "--output")  # one study writing it at a time
    horizons = sorted({c.scenario.t_final for c in cases})
    header = {
        "study": study.source,
        "seed": study.settings.random.seed,
        # One horizon, or null when the study varies t_final (the range says).
        "t_final": horizons[0] if len(horizons) == 1 else None,
        "t_final_range": [horizons[0], horizons[-1]],
        "num_cases": len(cases),
        "versions": versions(),
        "machine": machine_description(),
        "engine": scheduler or "Dask LocalCluster on this machine",
        "started": time.strftime("%Y-%m-%d %H:%M:%S"),
    }

    stored = {c.case_id: stored_case(outdir, c, study) for c in cases}
    rows = {
        c.case_id: None if stored[c.case_id] is None else row(c, stored[c.case_id]["metrics"])
        for c in cases
    }
    todo = [c for c in cases if rows[c.case_id] is None]
    columns = study_report.columns(cases)
    by_id = {c.case_id: c for c in cases}
    counts = {"ended": 0, "failed": 0}

    def write_case(batch_case: BatchCase, outcome: Outcome) -> None:
        case = by_id[batch_case.key]
        case_row = _write_case(outdir, case, outcome, study)
        if outcome.result is None or outcome.result.stop_kind is not StopKind.INTERRUPTED:
            rows[case.case_id] = case_row
            counts["ended"] += 1
            counts["failed"] += outcome.result is None
        if on_case is not None:
            on_case(counts["ended"], len(todo), counts["failed"])

    def before_runs() -> None:
        for c in cases:  # a done case's summary says this study's consensus
            data = stored[c.case_id]
            if data is not None and data.pop("stale"):
                write_json(case_folder(outdir, c) / "summary.json", data)
        if on_start is not None:
            on_start(len(todo), len(cases) - len(todo))

    def on_failure(e: BaseException) -> dict:
        table = [rows[c.case_id] for c in cases if rows[c.case_id] is not None]
        study_report.write_tables(outdir, table, columns)
        interrupted = isinstance(e, KeyboardInterrupt)
        why = "interrupted (Ctrl-C or SIGTERM)" if interrupted else f"failed: {type(e).__name__}"
        return {
            "complete": False,
            "reason": f"{why}; {len(table)} of {len(cases)} cases done; "
            "the same command resumes it",
            **header,
        }

    def report(outcomes: dict) -> dict:
        table = [rows[c.case_id] for c in cases]
        failed = sum(r["ended"] == FAILED for r in table)
        study_report.write_tables(outdir, table, columns)
        files = study_report.write_figures(outdir, study, table, header)
        study_report.write_markdown(outdir, study, table, header)
        return {
            # A failed case has no result: the study is not complete until the
            # same command has run it again.
            "complete": not failed,
            "reason": "finished"
            if not failed
            else f"{failed} of {len(cases)} case(s) failed (no result); the same command "
            "runs them again",
            **header,
            "finished": time.strftime("%Y-%m-%d %H:%M:%S"),
            "ran_now": len(todo),
            "resumed": len(cases) - len(todo),
            "failed": failed,
            "stopped_early": sum(r["ended"] not in ("finished", FAILED) for r in table),
            "files": [*STUDY_FILES, *files],
        }

    return run_batch(  # each case to its own t_final
        outdir,
        folder_layout(),
        [
            BatchCase(c.case_id, c.scenario, c.scenario.t_final, case_folder(outdir, c))
            for c in todo
        ],
        report=report,
        write_case=write_case,
        started={"complete": False, "reason": "study started and has not finished", **header},
        on_failure=on_failure,
        before_runs=before_runs,
        mark_queued=False,  # a case's folder is left as it is until its run starts
        key="--output",
        client=client,
        scheduler=scheduler,
        jobs=jobs,
    )


def _write_case(outdir: Path, case: StudyCase, outcome: Outcome, study: Study) -> dict:
    """The case's folder from its outcome (client side); returns its row."""
    from drake_el.study_report import case_metrics, failed_metrics, row

    folder = case_folder(outdir, case)
    mark_started(folder, "case")
    meta = {
        "case_id": case.case_id,
        "grid_point": case.grid_point,
        "sample": case.sample,
        "varied": case.varied,
        "worker": outcome.worker,
    }
    if outcome.result is None:
        metrics = failed_metrics(outcome)
        write_json(
            folder / "summary.json",
            {
                "complete": False,
                "stop_kind": FAILED,
                "reason": outcome.failure,
                **meta,
                "metrics": metrics,
            },
        )
        return row(case, metrics)
    keep = study.settings.keep
    tolerance = study.settings.consensus_tolerance
    metrics = case_metrics(outcome, tolerance)
    write_run(
        folder,
        outcome.result,
        None,
        figures=keep.figures,
        replay=keep.trajectories,
        trajectories=keep.trajectories,
        events=keep.events,
        extra={
            **meta,
            "t_requested": case.scenario.t_final,
            "consensus_tolerance": tolerance,
            "metrics": metrics,
        },
    )
    return row(case, metrics)
