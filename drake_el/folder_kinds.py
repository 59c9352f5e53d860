"""What kind of results folder a folder is (a run's, a reproduce's, a
compare's or a study's), told from the files it holds, and which commands
may write it. Imports nothing of drake_el above the scenario's errors."""

import os
import re
from pathlib import Path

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
