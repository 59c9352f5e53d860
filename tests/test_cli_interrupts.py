"""Ctrl-C and SIGTERM: at start-up (inside pydrake's module
initialisation), while writing, and in the batches' Dask workers; a worker
or the client killed. Exit code 130, one line, and
the results folder consistent and marked incomplete."""

import json
import os
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest

from drake_el import cli, interrupts

INTERRUPTED = "interrupted (Ctrl-C or SIGTERM)"


def import_failure_from_ctrl_c(name):
    """A module whose names raise what pybind11 raises when a
    KeyboardInterrupt lands in a C++ module's initialisation."""

    def getattr_(attr):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as e:
            raise ImportError("initialization failed") from e

    module = types.ModuleType(name)
    module.__getattr__ = getattr_
    return module


def test_ctrl_c_inside_an_import_exits_130(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "drake_el.theory", import_failure_from_ctrl_c("theory"))
    out = tmp_path / "out"
    assert cli.main(["simulate", "--output", str(out), "--t-final", "0.05"]) == 130
    assert capsys.readouterr().err.splitlines() == ["drake-el: interrupted"]
    assert not out.exists()


def test_ctrl_c_inside_an_import_while_writing_marks_the_folder(tmp_path, monkeypatch, capsys):
    from drake_el import results

    def write_events(path, result):
        import_failure_from_ctrl_c("csv_writer").writer  # noqa: B018

    monkeypatch.setattr(results, "write_events", write_events)
    out = tmp_path / "out"
    assert cli.main(["simulate", "--output", str(out), "--t-final", "0.05"]) == 130
    errors = [e for e in capsys.readouterr().err.splitlines() if not e.startswith("warning:")]
    assert errors == ["drake-el: interrupted"]
    assert json.loads((out / "summary.json").read_text()) == {
        "complete": False,
        "reason": INTERRUPTED,
    }


@pytest.mark.skipif(
    signal.getsignal(signal.SIGINT) is not signal.default_int_handler,
    reason="SIGINT is not Python's default handler in this process",
)
def test_ctrl_c_during_the_drake_imports_is_held_until_they_end():
    done = []
    with pytest.raises(KeyboardInterrupt):
        with interrupts.interrupts_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler runs here: it only records
            done.append(True)
    assert done == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


# ------------------------------------------------------------ subprocesses


def start(*args, cwd, sigint=signal.SIG_DFL):
    """drake-el in its own process group, with SIGINT at its default (a
    test run in the background would otherwise pass on SIG_IGN), or at
    ``sigint``."""
    return subprocess.Popen(
        [sys.executable, "-m", "drake_el.cli", *map(str, args)],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, sigint),
    )


def finish(proc, timeout=60):
    try:
        _, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:  # a hang: stop the group, then fail
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    return [e for e in err.splitlines() if not e.startswith("warning:")]


def wait_until(condition, proc, timeout=60):
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, "drake-el ended before the signal"
        assert time.monotonic() < deadline, "timed out waiting"
        time.sleep(0.005)


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("delay", [0.0, 0.05])
def test_ctrl_c_while_pydrake_initialises(tmp_path, delay):
    """SIGINT right after libdrake.so is mapped, while pydrake's modules
    initialise (before: ImportError "initialization failed", exit code 4)."""
    proc = start("simulate", "--output", tmp_path / "out", "--t-final", "50", cwd=tmp_path)

    def drake_loading():
        return "libdrake" in Path(f"/proc/{proc.pid}/maps").read_text()

    wait_until(drake_loading, proc)
    time.sleep(delay)
    os.kill(proc.pid, signal.SIGINT)
    assert finish(proc) == ["drake-el: interrupted"]
    assert proc.returncode == 130
    assert not (tmp_path / "out").exists()


def descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (Linux): the local Dask cluster's nannies
    and their workers."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        children = []
        for task in Path(f"/proc/{p}/task").glob("*"):  # children of every thread
            try:
                children += (task / "children").read_text().split()
            except OSError:
                continue
        out += map(int, children)
        todo += map(int, children)
    return out


def cpu_ticks(pid: int) -> int:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0
    return int(fields[11]) + int(fields[12])  # utime + stime


def has_pydrake(pid: int) -> bool:
    try:
        return "libdrake" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def busiest_worker(pid: int) -> int:
    """The worker below ``pid`` (a process with pydrake loaded, not a nanny
    or the resource tracker) that used the most CPU over half a second: one
    in the middle of a run."""
    procs = [p for p in descendants(pid) if has_pydrake(p)]
    before = {p: cpu_ticks(p) for p in procs}
    time.sleep(0.5)
    return max(procs, key=lambda p: cpu_ticks(p) - before[p])


HAS_CHILDREN_FILE = Path(f"/proc/{os.getpid()}/task/{os.getpid()}/children").exists()


def runs_started(folders) -> bool:
    """Each run folder says its run is under way (the client writes it when
    the run's first progress report arrives)."""
    try:
        return all("run started" in (d / "summary.json").read_text() for d in folders)
    except OSError:
        return False


@pytest.mark.parametrize(
    "target, signum",
    [
        ("process group", signal.SIGINT),
        ("main process", signal.SIGINT),
        ("main process", signal.SIGTERM),
        ("process group", signal.SIGTERM),
    ],
    ids=["SIGINT-group", "SIGINT-main", "SIGTERM-main", "SIGTERM-group"],
)
@pytest.mark.slow
def test_ctrl_c_in_reproduce_keeps_every_runs_partial_results(tmp_path, target, signum):
    """SIGINT or SIGTERM, to the process group (Ctrl-C in a terminal;
    timeout and batch schedulers) or to drake-el only (kill): every run
    stops, comes back with its partial results, is written and marked
    incomplete; exit code 130 within seconds."""
    out = tmp_path / "rep"
    proc = start("reproduce", "--output", out, "--t-final", "30", cwd=tmp_path)
    orders = [out / f"order{m}" for m in (1, 2, 3)]
    wait_until(lambda: runs_started(orders), proc, timeout=120)
    time.sleep(1.0)
    assert proc.poll() is None
    if target == "process group":
        os.killpg(proc.pid, signum)
    else:
        os.kill(proc.pid, signum)
    t0 = time.monotonic()
    errors = finish(proc)
    assert errors == ["drake-el: interrupted"]
    assert proc.returncode == 130
    assert time.monotonic() - t0 < 30
    top = json.loads((out / "summary.json").read_text())
    assert top == {"complete": False, "reason": INTERRUPTED}
    for d in orders:
        summary = json.loads((d / "summary.json").read_text())
        assert summary["complete"] is False, d
        assert summary["stop_kind"] == "interrupted" and summary["reason"] == INTERRUPTED
        assert 0 < summary["t_reached"] < 30
        assert (d / "events.csv").is_file() and (d / "trajectories.npz").is_file()
    assert not list(out.rglob(".*.tmp"))


@pytest.mark.slow
@pytest.mark.skipif(not HAS_CHILDREN_FILE, reason="needs Linux /proc/PID/task/PID/children")
def test_a_worker_that_dies_fails_its_own_run_only(tmp_path):
    """A worker killed mid-run (or aborted by a C++ assertion, which Python
    cannot catch): its run is marked failed with the reason, the others
    finish, reproduce writes no report and exits 3 with one line."""
    out = tmp_path / "rep"
    # Periodic checks: runs of a few seconds, still under way at the kill (the
    # witness mode's transient would make the others' remainders slow).
    base = tmp_path / "periodic.yaml"
    base.write_text("trigger: {mode: periodic}\n")
    proc = start("reproduce", "--scenario", base, "--output", out, "--t-final", "6", cwd=tmp_path)
    orders = [out / f"order{m}" for m in (1, 2, 3)]
    wait_until(lambda: runs_started(orders), proc, timeout=120)
    time.sleep(1.0)
    assert proc.poll() is None
    os.kill(busiest_worker(proc.pid), signal.SIGKILL)
    errors = finish(proc, timeout=300)
    assert proc.returncode == 3, errors
    assert len(errors) == 1 and errors[0].startswith("stopped: failed: ")
    assert "its worker process died" in errors[0]
    top = json.loads((out / "summary.json").read_text())
    assert top["complete"] is False and len(top["failed"]) == 1
    (killed,) = top["failed"]  # an order's run, or the short probe of the trigger
    kinds = {d.name: json.loads((d / "summary.json").read_text())["stop_kind"] for d in orders}
    assert kinds == {d.name: "failed" if d.name == killed else "finished" for d in orders}
    assert not (out / "report.md").exists()
    assert not list(out.rglob(".*.tmp"))


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.slow
@pytest.mark.skipif(not HAS_CHILDREN_FILE, reason="needs Linux /proc/PID/task/PID/children")
def test_a_study_whose_client_is_killed_leaves_no_worker_and_loses_nothing(tmp_path):
    """SIGKILL to drake-el study: its local workers end by themselves, the
    cases written before are kept, and the same command resumes."""
    study = tmp_path / "study.yaml"
    study.write_text(
        "base: {trigger: {mode: periodic}}\nt_final: 0.4\n"
        "grid: {trigger.sigma: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]}\n"
    )
    out = tmp_path / "out"
    proc = start("study", study, "--output", out, "--jobs", "2", cwd=tmp_path)
    finished = []

    def some_finished():
        finished[:] = [
            p
            for p in out.glob("cases/*/summary.json")
            if '"stop_kind": "finished"' in p.read_text()
        ]
        return len(finished) >= 2

    wait_until(some_finished, proc, timeout=120)
    workers = descendants(proc.pid)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    deadline = time.monotonic() + 60
    while any(pid_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    leftover = [w for w in workers if pid_alive(w)]
    for w in leftover:
        os.kill(w, signal.SIGKILL)
    assert not leftover, "the killed client's workers are still running"
    kept = {p: p.stat().st_mtime_ns for p in finished}
    again = subprocess.run(
        [sys.executable, "-m", "drake_el.cli", "study", str(study), "--output", str(out)],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert again.returncode == 0, again.stderr
    state = json.loads((out / "study.json").read_text())
    assert state["complete"] is True and state["resumed"] >= len(kept)
    assert all(p.stat().st_mtime_ns == m for p, m in kept.items())


def test_sigterm_stops_a_simulate_run_as_ctrl_c_does(tmp_path):
    """(Before: SIGTERM killed the process, and the folder kept only its
    placeholder summary; the partial results were lost.)"""
    out = tmp_path / "out"
    proc = start("simulate", "--output", out, "--t-final", "50", "--no-figures", cwd=tmp_path)
    wait_until(lambda: (out / "summary.json").exists(), proc)
    time.sleep(3.0)  # the run is under way
    assert proc.poll() is None
    os.kill(proc.pid, signal.SIGTERM)
    assert finish(proc) == [f"stopped: {INTERRUPTED}; partial results in {out}"]
    assert proc.returncode == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["stop_kind"] == "interrupted"
    assert summary["reason"] == INTERRUPTED and 0 < summary["t_reached"] < 50
    assert (out / "events.csv").is_file() and (out / "trajectories.npz").is_file()
    assert not list(out.rglob(".*.tmp"))


def test_sigterm_keeps_its_default_where_ctrl_c_is_ignored(tmp_path):
    """A background job (SIGINT ignored) is not asked to stop by SIGTERM
    through Ctrl-C's handler, which it ignores: SIGTERM ends it."""
    out = tmp_path / "out"
    proc = start(
        "simulate", "--output", out, "--t-final", "50", cwd=tmp_path, sigint=signal.SIG_IGN
    )
    wait_until(lambda: (out / "summary.json").exists(), proc)
    os.kill(proc.pid, signal.SIGTERM)
    finish(proc)
    assert proc.returncode == -signal.SIGTERM
    assert json.loads((out / "summary.json").read_text())["complete"] is False


def test_main_called_from_python_leaves_sigterm_as_it_was(tmp_path):
    """cli.main() takes SIGTERM as Ctrl-C only while it runs: a Python
    caller's own SIGTERM (and multiprocessing's Pool.terminate() in the
    same process) are not changed behind its back."""
    from drake_el import cli

    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    seen = []

    def progress_probe(*_):
        seen.append(signal.getsignal(signal.SIGTERM))

    assert cli.main(["diagram", "--output", str(tmp_path)]) == 0
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    with interrupts.sigterm_as_ctrl_c():
        progress_probe()
    assert seen == [interrupts.terminate_as_interrupt]
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
