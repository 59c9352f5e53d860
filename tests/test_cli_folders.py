"""A results folder that is reused: a refused input leaves an earlier run's
folder as it was; a new run removes the files of the earlier one (the names
this program writes, nothing else); every command writes only those names."""

import json
from pathlib import Path

import pytest

from drake_el import cli
from drake_el.files import LOCK_NAME
from drake_el.results import PROGRAM_FILES, RUN_SUBFOLDER


@pytest.fixture
def complete_folder(tmp_path):
    out = tmp_path / "out_ok"
    assert cli.main(["simulate", "--output", str(out), "--t-final", "0.05", "--no-figures"]) == 0
    summary = (out / "summary.json").read_bytes()
    assert json.loads(summary)["complete"] is True
    return out, summary


@pytest.fixture
def bad_yaml(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("t_finall: 1\n")
    return bad


@pytest.mark.parametrize(
    "command",
    [
        ["simulate", "{bad}", "--output", "{out}", "--t-final", "0.05"],
        ["compare", "{bad}", "--output", "{out}", "--t-final", "0.05"],
        ["reproduce", "--scenario", "{bad}", "--output", "{out}", "--t-final", "0.05"],
        ["diagram", "{bad}", "--output", "{out}"],
    ],
    ids=lambda c: c[0],
)
def test_a_refused_input_leaves_an_earlier_complete_folder_alone(
    command, complete_folder, bad_yaml, capsys
):
    out, summary = complete_folder
    files = sorted(p.name for p in out.iterdir())
    args = [a.format(bad=bad_yaml, out=out) for a in command]
    assert cli.main(args) == 2
    err = [e for e in capsys.readouterr().err.splitlines() if not e.startswith("warning:")]
    if command[0] in ("simulate", "diagram"):  # diagram reads its scenario first
        assert err == [f"drake-el: t_finall: unknown key {err[0].split('unknown key ', 1)[1]}"]
    else:  # a run's folder is not theirs (tests/test_folder_safety.py: their own folders)
        assert err == [
            f"drake-el: --output: {out} is a run folder (summary.json); "
            f"{command[0]} writes a {command[0]} folder: choose another folder"
        ]
    assert (out / "summary.json").read_bytes() == summary
    assert sorted(p.name for p in out.iterdir()) == files


def test_a_failure_in_a_reused_folder_marks_it(complete_folder, monkeypatch, capsys):
    """The folder was complete before, but this run started it: marked."""
    from drake_el import results

    def broken(*args, **kwargs):
        raise RuntimeError("disk full of figures")

    monkeypatch.setattr(results, "write_events", broken)
    out, _ = complete_folder
    assert cli.main(["simulate", "--output", str(out), "--t-final", "0.05"]) == 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and "disk full of figures" in summary["reason"]
    assert not (out / "events.csv").exists()  # the earlier run's file is gone, not kept as ours


def tree(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def assert_only_program_files(folder: Path) -> None:
    """Every file a command wrote has a name of the one list that
    mark_started cleans up, in the folder or a run subfolder, but the lock
    file at the top (which is never removed: see files.lock_folder)."""
    for rel in tree(folder):
        subfolder, _, name = rel.rpartition("/")
        if rel == LOCK_NAME:
            continue
        assert name in PROGRAM_FILES, rel
        assert not subfolder or RUN_SUBFOLDER.fullmatch(subfolder), rel


# What an earlier simulate (with figures, killed while writing one) leaves.
EARLIER_RUN = (
    "trajectories.npz events.csv observer.png tracking.png triggers.png diagram.dot "
    "diagram.svg replay.html .tracking.png.x81kq2.tmp"
).split()
# What earlier reproduce and compare runs leave in their run subfolders.
EARLIER_BATCH = (
    "order1/summary.json order1/events.csv order1/trajectories.npz order3/summary.json "
    "order3/.events.csv.w1s0a9.tmp variants/letter/summary.json variants/letter/events.csv "
    "variants/periodic/trajectories.npz"
).split()
USERS = (
    "notes.txt",
    "events.csv.bak",
    "order1/mine.txt",
    "variants/periodic/plot.py",
    "misc/events.csv",
)


def _fill(out: Path, rels) -> None:
    for rel in rels:
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_text("earlier\n")


def test_a_reused_folder_holds_only_the_new_runs_files(tmp_path):
    out = tmp_path / "stale"
    _fill(out, (*EARLIER_RUN, *USERS, "summary.json"))
    cont = tmp_path / "cont.yaml"
    cont.write_text("trigger: {mode: continuous}\ncontroller: {switching: saturation}\n")
    argv = ["simulate", str(cont), "--output", str(out), "--t-final", "0.05", "--no-figures"]
    assert cli.main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is True
    assert tree(out) == {"summary.json", LOCK_NAME, *summary["files"]} | set(USERS)
    for rel in ("trajectories.npz", "events.csv", "diagram.dot"):
        assert (out / rel).read_bytes() != b"earlier\n"  # written by this run
    for rel in USERS:
        assert (out / rel).read_text() == "earlier\n"


def test_starting_a_batch_removes_only_earlier_files_of_its_names(tmp_path):
    """(reproduce and compare start their folders with mark_started)"""
    from drake_el.results import mark_started

    out = tmp_path / "stale"
    _fill(out, (*EARLIER_RUN, *EARLIER_BATCH, *USERS, "report.md", "compare.md", "compare.png"))
    (out / "order2").mkdir()  # an empty run folder of an earlier reproduce
    mark_started(out, "reproduce")
    assert tree(out) == {"summary.json", *USERS}
    for rel in USERS:
        assert (out / rel).read_text() == "earlier\n"
    # Run folders left empty are removed; those holding a user's file stay.
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["misc", "order1", "variants"]
    assert [p.name for p in (out / "variants").iterdir()] == ["periodic"]


def test_compare_writes_only_listed_names(tmp_path):
    """(simulate and reproduce: tests/test_cli.py)"""
    from drake_el.compare import VARIANTS, compare
    from drake_el.scenario import load_scenario

    compare(tmp_path, load_scenario(), t_final=0.05, jobs=1, variants=VARIANTS[:2])
    assert {"compare.md", "compare.png", "summary.json", "variants/letter/events.csv"} <= tree(
        tmp_path
    )
    assert_only_program_files(tmp_path)


@pytest.mark.parametrize("command", ["simulate", "compare", "reproduce", "diagram"])
@pytest.mark.parametrize("blocked", ["tracking.png", "diagram.dot", "summary.json", "compare.md"])
def test_a_folder_where_a_file_of_ours_is_a_folder_is_refused_before_writing(
    command, blocked, complete_folder, capsys
):
    out, summary = complete_folder
    (out / blocked).unlink(missing_ok=True)
    (out / blocked).mkdir()
    files = sorted(p.name for p in out.iterdir())
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    args = [command, "--output", str(out)] + ([] if command == "diagram" else ["--t-final", "0.05"])
    if command == "reproduce":
        args += ["--jobs", "1"]
    writes = {  # what each command writes at the top of its folder
        "simulate": {"tracking.png", "diagram.dot", "summary.json"},
        "compare": {"summary.json", "compare.md"},
        "reproduce": {"tracking.png", "diagram.dot", "summary.json"},
        "diagram": {"diagram.dot"},
    }[command]
    if command != "simulate" and blocked not in writes:
        # A run's folder is not theirs: refused (a diagram.dot there is that
        # run's; compare and reproduce write folders of their own kinds).
        assert cli.main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()[-1]
        assert err.startswith(f"drake-el: --output: {out} is a run folder (")
        assert err.endswith("choose another folder")
        assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
        return
    if blocked not in writes:
        assert cli.main(args) == 0  # a folder it never writes does not stop it
        return
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert (
        err
        == f"drake-el: --output: {out / blocked} is a folder; drake-el writes a file of that name"
    )
    assert sorted(p.name for p in out.iterdir()) == files
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before


def test_an_output_that_is_a_file_is_refused(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("mine")
    assert cli.main(["diagram", "--output", str(target)]) == 2
    assert (
        capsys.readouterr().err.strip()
        == f"drake-el: --output: {target} exists and is not a folder"
    )
    assert target.read_text() == "mine"


@pytest.mark.parametrize("command", ["simulate", "compare", "reproduce", "diagram"])
@pytest.mark.parametrize("output", ["dangling", "dangling/sub"])
def test_an_output_through_a_dangling_symlink_is_refused_before_anything_runs(
    command, output, tmp_path, capsys
):
    link = tmp_path / "dangling"
    link.symlink_to(tmp_path / "missing")
    args = [command, "--output", str(tmp_path / output)]
    args += [] if command == "diagram" else ["--t-final", "0.05"]
    assert cli.main(args) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # refused before the theory report
    assert (
        captured.err.strip() == f"drake-el: --output: {link} is a symbolic link to a missing target"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling"]


def test_a_write_error_names_the_file_asked_for(tmp_path):
    from drake_el.files import atomic_write_text

    (tmp_path / "x.txt").mkdir()
    with pytest.raises(OSError) as info:
        atomic_write_text(tmp_path / "x.txt", "data")
    assert info.value.filename == str(tmp_path / "x.txt")
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]  # no temporary file left


@pytest.mark.parametrize(
    "command, make, bad",
    [
        ("compare", "file", "variants"),
        ("compare", "dir", "variants/periodic/events.csv"),
        ("reproduce", "dir", "order2/summary.json"),
        ("reproduce", "file", "order3"),
    ],
)
def test_run_subfolders_are_checked_before_writing(command, make, bad, tmp_path, capsys):
    out = tmp_path / "out"
    target = out / bad
    target.parent.mkdir(parents=True, exist_ok=True)
    if make == "file":
        target.write_text("mine")
    else:
        target.mkdir()
    before = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    args = [command, "--output", str(out), "--t-final", "0.05", "--jobs", "1"]
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    what = "exists and is not a folder" if make == "file" else "is a folder; drake-el writes a file"
    assert err == f"drake-el: --output: {target} {what}" + (
        "" if make == "file" else " of that name"
    )
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == before
