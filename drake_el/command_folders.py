"""A command's results folder around the command: checked before anything
is written, and marked incomplete (summary.json, complete: false) when the
command fails or is interrupted after it started writing."""

import os
from pathlib import Path

from drake_el.files import holds_folder_locks, lock_folder
from drake_el.interrupts import interrupted


def mark_failed(outdir: Path, error: BaseException) -> None:
    """After a failure, the results folder says so (complete: false)."""
    from drake_el.files import write_json

    reason = (
        "interrupted (Ctrl-C or SIGTERM)"
        if interrupted(error)
        else (f"failed: {type(error).__name__}: {' '.join(str(error).split())}")
    )
    try:
        write_json(outdir / "summary.json", {"complete": False, "reason": reason})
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


def folder_layout(command: str):
    """What ``command`` writes: (files at the top, {subfolder: files})."""
    from drake_el.results import ONE_RUN

    if command == "reproduce":
        from drake_el.reproduce import folder_layout

        return folder_layout((1, 2, 3))
    if command == "compare":
        from drake_el.compare import folder_layout

        return folder_layout()
    return ONE_RUN, {}


def guarded(fn):
    """Runs a command; if it fails after starting to write its folder, marks
    the folder incomplete. A command starts a folder with
    results.mark_started, which replaces summary.json (a new file: atomic
    rename); a summary.json still the same file as before the command ran
    belongs to an earlier run, which a refused input must not touch."""

    @holds_folder_locks
    def wrapper(args):
        out = getattr(args, "output", None)
        summary = Path(out) / "summary.json" if out is not None else None
        before = file_identity(summary) if summary is not None else None
        if out is not None:
            from drake_el.results import check_output_folder

            check_output_folder(Path(out), *folder_layout(args.command))  # before any write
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
