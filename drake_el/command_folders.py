"""A command's results folder around the command: checked before anything
is written, and marked incomplete (summary.json, complete: false) when the
command fails or is interrupted after it started writing."""

import os
import re
from pathlib import Path

from drake_el.files import holds_folder_locks, lock_folder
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

# The kinds of results folder, by the command that writes them.
KIND_OF_COMMAND = {
    "simulate": "run",
    "reproduce": "reproduce",
    "compare": "compare",
    "study": "study",
    "diagram": None,  # diagram.dot and .svg only: a folder of no kind
}
_ORDER = re.compile(r"order\d+")


def _summary_data(path: Path):
    """summary.json's content: a dict, or None when unreadable."""
    import json

    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def folder_kinds(folder: Path) -> dict[str, str]:
    """What kinds of results folder ``folder`` is: {kind: the file that
    tells}, kinds among "run" (simulate's, and each run of a batch),
    "reproduce", "compare" and "study"; empty for a missing folder or one
    that holds no results of drake_el (a diagram's folder is of no kind).

    What tells:

    - study: study.json or study.md;
    - reproduce: report.md, an ``order<m>/summary.json``, or a summary.json
      of reproduce (its claims, or its placeholder);
    - compare: compare.md, compare.png, a ``variants/<key>/summary.json``,
      or a summary.json of compare (its variants, or its placeholder);
    - run: trajectories.npz or events.csv at the top, or any other
      summary.json (one with a scenario, a run's placeholder, or one not
      readable) when neither of the above told; a bare placeholder
      (``complete`` false and a reason, of a command stopped before it
      wrote anything) tells nothing.

    More than one kind means a folder that mixes commands' results."""
    folder = Path(folder)
    kinds: dict[str, str] = {}
    if not folder.is_dir():
        return kinds

    def found(kind: str, rel: str) -> None:
        kinds.setdefault(kind, rel)

    def there(rel: str) -> bool:  # a file (or a link) of that name; not a folder
        path = folder / rel
        return path.is_symlink() or path.is_file()

    for name in ("study.json", "study.md"):
        if there(name):
            found("study", name)
    if there("report.md"):
        found("reproduce", "report.md")
    for name in ("compare.md", "compare.png"):
        if there(name):
            found("compare", name)
    try:
        entries = sorted(os.listdir(folder))
    except OSError:
        entries = []
    for name in entries:
        if _ORDER.fullmatch(name) and there(f"{name}/summary.json"):
            found("reproduce", f"{name}/summary.json")
    if (folder / "variants").is_dir():
        try:
            variants = sorted(os.listdir(folder / "variants"))
        except OSError:
            variants = []
        for name in variants:
            if there(f"variants/{name}/summary.json"):
                found("compare", f"variants/{name}/summary.json")
    if there("summary.json"):
        data = _summary_data(folder / "summary.json") or {}
        reason = data.get("reason") if isinstance(data.get("reason"), str) else ""
        if "claims" in data or "zeno_probe" in data or reason.startswith("reproduce "):
            found("reproduce", "summary.json")
        elif "variants" in data or "stopped_variants" in data or reason.startswith("compare "):
            found("compare", "summary.json")
        elif reason.startswith("simulate ") or "scenario" in data:
            found("run", "summary.json")
        elif set(data) <= {"complete", "reason"} and data.get("complete") is False:
            pass  # a placeholder of a command stopped before it wrote a result
        elif not ({"reproduce", "compare"} & kinds.keys()):
            found("run", "summary.json")
    for name in ("trajectories.npz", "events.csv"):
        if there(name):
            found("run", name)
    return kinds


def check_folder_kind(outdir: Path, command: str, key: str = "--output") -> None:
    """Refuses (ScenarioError naming ``key``) a folder that ``command``
    (simulate, reproduce, compare, study, diagram) must not write: one
    that holds results of another kind than the command's (a study's
    folder for simulate, a run's for compare, ...; any results for
    diagram), or one inside a reproduce, compare or study folder (its run
    subfolders belong to that batch)."""
    from drake_el.scenario_error import ScenarioError

    outdir = Path(outdir)
    own = KIND_OF_COMMAND[command]
    for kind, rel in folder_kinds(outdir).items():
        if kind != own:
            mixed = f"; {command} writes {_a(own)} folder" if own else ""
            raise ScenarioError(
                f"{key}: {outdir} is {_a(kind)} folder ({rel}){mixed}: choose another folder"
            )
    for parent in list(outdir.absolute().parents)[:2]:
        for kind, rel in folder_kinds(parent).items():
            if kind != "run":
                raise ScenarioError(
                    f"{key}: {outdir} is inside {parent}, {_a(kind)} folder ({rel}): "
                    "choose a folder outside it"
                )


def _a(kind: str | None) -> str:
    return {"run": "a run", "reproduce": "a reproduce", "compare": "a compare"}.get(
        kind, f"a {kind}"
    )


def subfolder_hint(folder: Path) -> str:
    """For a reproduce, compare or study folder given where a run folder is
    expected: which of its subfolders are runs ("" for any other)."""
    folder = Path(folder)
    kinds = folder_kinds(folder)
    if "reproduce" in kinds:
        subs = sorted(p.name for p in folder.glob("order*") if _ORDER.fullmatch(p.name))
        where = ", ".join(str(folder / s) for s in subs) or str(folder / "order<m>")
        return f"it is a reproduce folder; its runs are in {where}"
    if "compare" in kinds:
        subs = sorted(p.name for p in (folder / "variants").glob("*") if p.is_dir())
        where = ", ".join(str(folder / "variants" / s) for s in subs[:3])
        more = f" (and {len(subs) - 3} more)" if len(subs) > 3 else ""
        return f"it is a compare folder; its runs are in {where or folder / 'variants/<key>'}{more}"
    if "study" in kinds:
        return f"it is a study folder; its runs are in {folder / 'cases'}/<id> (kept files only)"
    return ""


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

            # before any write
            check_output_folder(Path(out), *folder_layout(args.command), kind=args.command)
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
