"""An output is never a file or folder that is not the command's own: run
files, devices, FIFOs, symbolic links and folders of another command's
kind are refused in one line, before anything is written; an earlier
complete folder stays as it was, byte for byte, when a command is refused
(an unreachable scheduler too); a failure never loses a summary's numbers;
error lines name the paths given, never temporary files."""

import json
import os
from pathlib import Path

import pytest

from drake_el import cli
from drake_el.files import LOCK_NAME, atomic_write_bytes, atomic_write_text

UNREACHABLE = "tcp://127.0.0.1:1"  # nothing listens on port 1: refused at once


def snapshot(folder: Path) -> dict:
    """Every file's bytes (symbolic links as their target), but the lock
    file's (it holds only the last holder's process id)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        if rel == LOCK_NAME:
            continue
        if p.is_symlink():
            out[rel] = ("link", os.readlink(p))
        elif p.is_file():
            out[rel] = p.read_bytes()
        else:
            out[rel] = "folder" if p.is_dir() else "other"
    return out


def refused(capsys, argv) -> str:
    """Runs drake-el with ``argv``; asserts exit 2 and one line on stderr
    (the theory report's warnings aside); returns that line."""
    code = cli.main([str(a) for a in argv])
    err = [e for e in capsys.readouterr().err.splitlines() if not e.startswith("warning:")]
    assert code == 2, err
    assert len(err) == 1, err
    return err[0]


_MADE: dict = {}


@pytest.fixture
def run_folder(tmp_path_factory):
    """A finished simulate run's folder (made once per module: do not change it)."""
    if "run" not in _MADE:
        out = tmp_path_factory.mktemp("run") / "R"
        argv = ["simulate", "--output", str(out), "--t-final", "0.02", "--no-figures"]
        assert cli.main(argv) == 0
        _MADE["run"] = out
    return _MADE["run"]


@pytest.fixture
def batch_folders(tmp_path_factory, dask_client):
    """A finished reproduce folder (order 1 only) and compare folder (two
    variants), tiny horizons, made once per module on the shared cluster."""
    if "reproduce" not in _MADE:
        from drake_el import plots
        from drake_el import reproduce as reproduce_module
        from drake_el.compare import VARIANTS, compare
        from drake_el.reproduce import reproduce
        from drake_el.scenario import load_scenario

        root = tmp_path_factory.mktemp("batches")
        with pytest.MonkeyPatch.context() as mp:  # seconds, not a minute, on two cores
            mp.setattr(reproduce_module, "ZENO_PROBE_T", 0.02, raising=False)
            for name in ("observer_figure", "tracking_figure", "triggers_figure"):
                mp.setattr(plots, name, lambda *args, **kwargs: None)
            mp.setattr(plots, "save_figure", lambda fig, path: atomic_write_bytes(path, b"png"))
            data = reproduce(root / "P", t_final=0.02, orders=(1,), client=dask_client)
        assert data["complete"] is True and (root / "P" / "report.md").is_file()
        base = load_scenario()
        data = compare(
            root / "C", base, t_final=0.02, variants=VARIANTS[:2], figure=False, client=dask_client
        )
        assert data["complete"] is True and (root / "C" / "compare.md").is_file()
        _MADE["reproduce"], _MADE["compare"] = root / "P", root / "C"
    return {"reproduce": _MADE["reproduce"], "compare": _MADE["compare"]}


@pytest.fixture
def study_folder(tmp_path):
    """A study's folder as `drake-el study` leaves it (its files only)."""
    out = tmp_path / "S"
    (out / "cases" / "grid0").mkdir(parents=True)
    (out / "study.json").write_text(json.dumps({"complete": True, "reason": "finished"}))
    (out / "runs.csv").write_text("case_id,ended\ngrid0,finished\n")
    (out / "cases" / "grid0" / "summary.json").write_text('{"complete": true}\n')
    return out


# ------------------------------------------------- replay --output: a file


@pytest.mark.parametrize("name", ["summary.json", "trajectories.npz", "events.csv", "report.md"])
def test_replay_output_refuses_run_file(name, run_folder, capsys):
    before = snapshot(run_folder)
    line = refused(capsys, ["replay", run_folder, "--output", run_folder / name])
    assert line == (
        f"drake-el: --output: {name} is the name of a file of drake-el's results folders; "
        "give the HTML file another name"
    )
    assert snapshot(run_folder) == before


def test_output_refuses_device(run_folder, monkeypatch, capsys):
    """/dev/null stays a device: refused before the replay is made (were
    it not, the stand-in writer fails the test instead of replacing it)."""
    from drake_el import replay

    def must_not_write(*args, **kwargs):
        pytest.fail("the replay was written to a device")

    monkeypatch.setattr(replay, "write_replay", must_not_write)
    line = refused(capsys, ["replay", run_folder, "--output", "/dev/null"])
    assert line == (
        "drake-el: --output: /dev/null is a character device; "
        "expected a regular file's name (an HTML file to write)"
    )
    for argv in (["simulate", "--t-final", "0.02"], ["diagram"], ["compare"], ["reproduce"]):
        line = refused(capsys, [*argv, "--output", "/dev/null"])
        assert line == "drake-el: --output: /dev/null exists and is not a folder"
    assert Path("/dev/null").is_char_device()


def test_output_refuses_fifo(run_folder, tmp_path, capsys):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    line = refused(capsys, ["replay", run_folder, "--output", fifo])
    assert line.endswith(
        f"{fifo} is a FIFO; expected a regular file's name (an HTML file to write)"
    )
    line = refused(capsys, ["simulate", "--output", fifo, "--t-final", "0.02"])
    assert line == f"drake-el: --output: {fifo} exists and is not a folder"
    assert fifo.is_fifo()


def test_output_folder_holding_a_fifo_of_a_run_files_name_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / "events.csv")
    line = refused(capsys, ["simulate", "--output", out, "--t-final", "0.02", "--no-figures"])
    assert line == (
        f"drake-el: --output: {out / 'events.csv'} is a FIFO; drake-el writes a file of that name"
    )
    assert sorted(p.name for p in out.iterdir()) == ["events.csv"]


def test_symlink_output_is_refused_and_its_target_kept(run_folder, tmp_path, capsys):
    target = tmp_path / "mine.html"
    target.write_text("mine")
    link = tmp_path / "link.html"
    link.symlink_to(target)
    line = refused(capsys, ["replay", run_folder, "--output", link])
    assert line == (
        f"drake-el: --output: {link} is a symbolic link, which drake-el does not follow; "
        "give the path of its target"
    )
    assert link.is_symlink() and target.read_text() == "mine"


def test_symlink_to_a_folder_is_followed(tmp_path, capsys):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    assert cli.main(["diagram", "--output", str(tmp_path / "link")]) == 0
    assert (real / "diagram.dot").is_file() and (tmp_path / "link").is_symlink()


@pytest.mark.parametrize("kind", ["link", "fifo", "folder"])
def test_atomic_write_replaces_regular_files_only(kind, tmp_path):
    path = tmp_path / "x.txt"
    if kind == "link":
        (tmp_path / "target").write_text("kept")
        path.symlink_to(tmp_path / "target")
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        path.mkdir()
    with pytest.raises(OSError) as info:
        atomic_write_text(path, "new")
    assert info.value.filename == str(path)
    assert "not a regular file" in info.value.strerror
    assert {p.name for p in tmp_path.iterdir()} == {"x.txt"} | (
        {"target"} if kind == "link" else set()
    )  # no temporary file left
    assert os.path.lexists(path) and not path.is_file() or kind == "link"
    if kind == "link":
        assert path.is_symlink() and (tmp_path / "target").read_text() == "kept"


# ------------------------------------------ folders of another command's kind


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--t-final", "0.02", "--no-figures"],
        ["compare", "--t-final", "0.02"],
        ["reproduce", "--t-final", "0.02"],
        ["diagram"],
    ],
    ids=lambda a: a[0],
)
def test_simulate_refuses_study_folder(argv, study_folder, capsys):
    """(and compare, reproduce, diagram)"""
    before = snapshot(study_folder)
    line = refused(capsys, [argv[0], "--output", study_folder, *argv[1:]])
    assert line.startswith(f"drake-el: --output: {study_folder} is a study folder (study.json)")
    assert line.endswith("choose another folder")
    assert snapshot(study_folder) == before


@pytest.mark.parametrize(
    "command, folder, kind",
    [
        ("compare", "run", "run"),
        ("reproduce", "run", "run"),
        ("study", "run", "run"),
        ("diagram", "run", "run"),
        ("simulate", "reproduce", "reproduce"),
        ("compare", "reproduce", "reproduce"),
        ("study", "compare", "compare"),
        ("reproduce", "compare", "compare"),
    ],
)
def test_output_refuses_folder_of_another_kind(
    command, folder, kind, run_folder, batch_folders, tmp_path, capsys
):
    out = run_folder if folder == "run" else batch_folders[folder]
    before = snapshot(out)
    argv = [command]
    if command == "study":
        study = tmp_path / "study.yaml"
        study.write_text("grid: {trigger.c: [0.5]}\n")
        argv.append(study)
    argv += ["--output", out] + ([] if command == "diagram" else ["--t-final", "0.02"])
    line = refused(capsys, argv)
    assert line.startswith(f"drake-el: --output: {out} is a {kind} folder (")
    assert snapshot(out) == before


@pytest.mark.parametrize("sub", ["order1", "order1/extra", "new"])
def test_output_inside_a_batch_folder_is_refused(sub, batch_folders, capsys):
    top = batch_folders["reproduce"]
    before = snapshot(top)
    line = refused(capsys, ["simulate", "--output", top / sub, "--t-final", "0.02"])
    assert f"is inside {top}, a reproduce folder" in line
    assert snapshot(top) == before


def test_library_compare_refuses_a_run_folder(run_folder, letter):
    from drake_el.compare import compare
    from drake_el.scenario import ScenarioError

    before = snapshot(run_folder)
    with pytest.raises(ScenarioError, match=r"^outdir: .* is a run folder \(summary.json\)"):
        compare(run_folder, letter, t_final=0.02)
    assert snapshot(run_folder) == before


def test_folder_kinds(run_folder, batch_folders, study_folder, tmp_path):
    from drake_el.folder_kinds import folder_kinds

    assert set(folder_kinds(run_folder)) == {"run"}
    assert set(folder_kinds(batch_folders["reproduce"])) == {"reproduce"}
    assert set(folder_kinds(batch_folders["compare"])) == {"compare"}
    assert set(folder_kinds(study_folder)) == {"study"}
    assert folder_kinds(tmp_path / "missing") == {}
    (tmp_path / "notes.txt").write_text("mine")
    assert folder_kinds(tmp_path) == {}
    (tmp_path / "compare.md").mkdir()  # a folder of that name tells nothing
    assert folder_kinds(tmp_path) == {}
    (tmp_path / "summary.json").write_text('{"complete": false, "reason": "interrupted"}')
    assert folder_kinds(tmp_path) == {}  # stopped before it wrote anything
    (tmp_path / "summary.json").write_text("not JSON")
    assert folder_kinds(tmp_path) == {"run": "summary.json"}


# --------------------------------------------------------- checks first


@pytest.mark.parametrize("command", ["reproduce", "compare"])
def test_unreachable_scheduler_keeps_complete_folder(command, batch_folders, capsys):
    out = batch_folders[command]
    before = snapshot(out)
    assert json.loads((out / "summary.json").read_text())["complete"] is True
    argv = [command, "--output", out, "--t-final", "0.02", "--scheduler", UNREACHABLE]
    line = refused(capsys, argv)
    assert line.startswith(f"drake-el: scheduler: cannot reach {UNREACHABLE}")
    assert snapshot(out) == before


def test_unreachable_scheduler_writes_no_study(tmp_path, capsys):
    study = tmp_path / "study.yaml"
    study.write_text("grid: {trigger.c: [0.5]}\n")
    out = tmp_path / "S"
    line = refused(capsys, ["study", study, "--output", out, "--scheduler", UNREACHABLE])
    assert line.startswith(f"drake-el: scheduler: cannot reach {UNREACHABLE}")
    assert not out.exists()


@pytest.mark.parametrize("bad", ["scenario", "t-final", "jobs"])
@pytest.mark.parametrize("command", ["reproduce", "compare"])
def test_refused_input_keeps_complete_batch_folder(command, bad, batch_folders, tmp_path, capsys):
    out = batch_folders[command]
    before = snapshot(out)
    argv = [command, "--output", out, "--t-final", "0.02"]
    if bad == "scenario":
        (tmp_path / "bad.yaml").write_text("t_finall: 1\n")
        argv += ["--scenario", tmp_path / "bad.yaml"] if command == "reproduce" else []
        argv += [tmp_path / "bad.yaml"] if command == "compare" else []
    elif bad == "t-final":
        argv += ["--t-final", "-1"]
    else:
        argv += ["--jobs", "0"]
    refused(capsys, argv)
    assert snapshot(out) == before


# ------------------------------------------------------------- minor items


@pytest.mark.parametrize("command, sub", [("reproduce", "order1"), ("compare", "variants/letter")])
def test_replay_on_a_batch_folder_names_its_runs(command, sub, batch_folders, capsys):
    out = batch_folders[command]
    line = refused(capsys, ["replay", out])
    assert line.startswith(f"drake-el: {out}: not a run folder: it is a {command} folder")
    assert str(out / sub) in line
    assert not (out / "replay.html").exists()


def test_a_failure_keeps_the_summary_numbers(tmp_path):
    from drake_el.command_folders import mark_failed

    summary = tmp_path / "summary.json"
    numbers = {"complete": False, "reason": "order 1: stopped", "events_per_follower": [3, 4]}
    summary.write_text(json.dumps(numbers))
    mark_failed(tmp_path, KeyboardInterrupt())
    data = json.loads(summary.read_text())
    assert data == {**numbers, "reason": "interrupted (Ctrl-C or SIGTERM)"}


def test_an_interrupt_after_the_final_summary_keeps_it_complete(tmp_path, monkeypatch, capsys):
    """A Ctrl-C once summary.json is written (it is written last)."""
    from drake_el import results

    write_run = results.write_run

    def then_ctrl_c(*args, **kwargs):
        write_run(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(results, "write_run", then_ctrl_c)
    out = tmp_path / "R"
    assert cli.main(["simulate", "--output", str(out), "--t-final", "0.02", "--no-figures"]) == 130
    data = json.loads((out / "summary.json").read_text())
    assert data["complete"] is True and data["events_per_follower"]


def test_write_error_names_the_path_not_a_temporary_file(tmp_path):
    long_ok = tmp_path / ("x" * 250)  # the temporary name must fit too
    atomic_write_text(long_ok, "data")
    assert long_ok.read_text() == "data"
    too_long = tmp_path / ("y" * 256)
    with pytest.raises(OSError) as info:
        atomic_write_text(too_long, "data")
    assert info.value.filename == str(too_long)
    assert sorted(p.name for p in tmp_path.iterdir()) == [long_ok.name]


def test_a_write_error_of_the_replay_names_the_output(run_folder, tmp_path, capsys):
    out = tmp_path / ("z" * 256)
    line = refused(capsys, ["replay", run_folder, "--output", out])
    assert line.endswith(f": {out}") and ".tmp" not in line
