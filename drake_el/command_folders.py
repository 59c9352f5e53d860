"""A command's results folder around the command: checked before anything
is written, and marked incomplete (summary.json, complete: false) when the
command fails or is interrupted after it started writing."""

import functools
import os
from collections.abc import Callable
from pathlib import Path

from drake_el.files import holds_folder_locks, lock_folder
from drake_el.folder_kinds import check_folder_kind, folder_kinds, subfolder_hint  # noqa: F401
from drake_el.interrupts import interrupted


def mark_failed(outdir: Path, error: BaseException) -> None:
    """After a failure, the results folder says so (complete: false). The
    numbers of the summary.json there are kept: only ``complete`` and
    ``reason`` change. A summary.json that says ``"complete": true`` is
    left as it is: it is written last, so every file of the folder was in
    place before the failure (a Ctrl-C just after it, say)."""
    import json

    from drake_el.files import write_json

    reason = (
        "interrupted (Ctrl-C or SIGTERM)"
        if interrupted(error)
        else (f"failed: {type(error).__name__}: {' '.join(str(error).split())}")
    )
    path = outdir / "summary.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        data = None
    if not isinstance(data, dict):
        data = {}
    if data.get("complete") is True:
        return
    try:
        write_json(path, {**data, "complete": False, "reason": reason})
    except OSError:
        pass


def file_identity(path: Path):
    """(device, inode, modification time) of ``path``, None if it is missing:
    tells whether a file is still the one seen before."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino, st.st_mtime_ns)


# ------------------------------------------------------- kinds of folder


# Names of files of drake_el's results folders that an output file given
# by name (replay --output) must not take: a run's files and the others
# but replay.html, a study's tables, the lock file.
def _reserved_names() -> set[str]:
    from drake_el.files import LOCK_NAME
    from drake_el.results import PROGRAM_FILES, REPLAY_FILES

    study = ("study.json", "runs.csv", "runs.parquet", "study.md", "tradeoff.png")
    return (set(PROGRAM_FILES) - set(REPLAY_FILES)) | {*study, "distributions.png", LOCK_NAME}


def check_output_file(path: Path, key: str = "--output") -> None:
    """Refuses (ScenarioError naming ``key``) a file to write (replay's
    HTML) that is not ours to replace: a folder, a symbolic link, a FIFO,
    a device or any other file that is not a regular one, or a file named
    as one of drake_el's results files (summary.json, trajectories.npz,
    events.csv, a figure, report.md, study.json, ...; replay.html is
    allowed). Its folders on the way are checked as an output folder's."""
    from drake_el.files import not_regular
    from drake_el.results import check_output_folder
    from drake_el.scenario_error import ScenarioError

    path = Path(path)
    what = not_regular(path)
    if what == "a symbolic link":
        raise ScenarioError(
            f"{key}: {path} is a symbolic link, which drake-el does not follow; "
            "give the path of its target"
        )
    if what is not None:
        raise ScenarioError(
            f"{key}: {path} is {what}; expected a regular file's name (an HTML file to write)"
        )
    if path.name in _reserved_names():
        raise ScenarioError(
            f"{key}: {path.name} is the name of a file of drake-el's results folders; "
            "give the HTML file another name"
        )
    check_output_folder(path.parent, ())


def guarded(layout: Callable[[], object]):
    """Decorates a command that writes ``args.output``, laid out as
    ``layout()`` says (a :class:`drake_el.results.FolderLayout`; each
    command hands its own): the folder is checked
    and locked before the command runs, and if the command fails after
    starting to write it, marked incomplete. A command starts a folder with
    results.mark_started, which replaces summary.json (a new file: atomic
    rename); a summary.json still the same file as before the command ran
    belongs to an earlier run, which a refused input must not touch."""

    def decorate(fn):
        @functools.wraps(fn)
        @holds_folder_locks
        def wrapper(args):
            out = getattr(args, "output", None)
            summary = Path(out) / "summary.json" if out is not None else None
            before = file_identity(summary) if summary is not None else None
            if out is not None:
                layout().check(Path(out))  # before any write
                if Path(out).is_dir():  # else the command locks the folder it creates
                    lock_folder(out)
            try:
                return fn(args)
            except BaseException as e:
                if summary is not None:
                    after = file_identity(summary)
                    if after is not None and after != before:
                        mark_failed(Path(out), e)
                raise

        return wrapper

    return decorate
