"""Ctrl-C: at start-up (inside pydrake's module initialisation), while
writing, and in reproduce's worker processes. Exit code 130, one line, and
the results folder consistent and marked incomplete."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest

from drake_el import cli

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
    monkeypatch.setitem(sys.modules, "drake_el.builder", import_failure_from_ctrl_c("builder"))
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
        with cli._interrupts_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler runs here: it only records
            done.append(True)
    assert done == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_sequential_runs_stop_at_ctrl_c(tmp_path):
    """run_many with jobs=1: the interrupted run is written, marked
    incomplete; the next one is not started (its placeholder stays)."""
    from drake_el.reproduce import order_scenario, run_many
    from drake_el.scenario import load_scenario

    def progress(key, t):
        if t >= 0.1:
            raise KeyboardInterrupt

    base = load_scenario()
    scenarios = {m: order_scenario(base, m) for m in (1, 2)}
    outdirs = {m: tmp_path / f"order{m}" for m in scenarios}
    with pytest.raises(KeyboardInterrupt):
        run_many(scenarios, t_final=1.0, jobs=1, progress=progress, outdirs=outdirs)
    first = json.loads((outdirs[1] / "summary.json").read_text())
    assert first["complete"] is False and first["stop_kind"] == "interrupted"
    assert 0.09 < first["t_reached"] < 0.2 and (outdirs[1] / "events.csv").is_file()
    second = json.loads((outdirs[2] / "summary.json").read_text())
    assert second == {"complete": False, "reason": "run queued; not started"}
    assert not (outdirs[2] / "events.csv").exists()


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


def worker_pids(pid: int) -> list[int]:
    """The multiprocessing workers among the children of ``pid`` (Linux)."""
    children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    out = []
    for child in children:
        try:
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmdline:
            out.append(int(child))
    return out


def workers_running(pid: int, count: int) -> bool:
    """``count`` workers have pydrake loaded (so their runs are starting)."""
    pids = worker_pids(pid)
    if len(pids) != count:
        return False
    try:
        return all("libdrake" in Path(f"/proc/{w}/maps").read_text() for w in pids)
    except OSError:
        return False


HAS_CHILDREN_FILE = Path(f"/proc/{os.getpid()}/task/{os.getpid()}/children").exists()


@pytest.mark.parametrize(
    "target, signum",
    [
        ("process group", signal.SIGINT),
        ("main process", signal.SIGINT),
        # kill: SIGTERM to drake-el is taken as Ctrl-C (its workers keep
        # SIGTERM's default, which Pool.terminate() relies on)
        ("main process", signal.SIGTERM),
    ],
    ids=["SIGINT-group", "SIGINT-main", "SIGTERM-main"],
)
def test_ctrl_c_in_reproduce_keeps_every_runs_partial_results(tmp_path, target, signum):
    """SIGINT to the process group (Ctrl-C in a terminal), or to the main
    process only (which passes it on to its workers), and SIGTERM to the
    main process: every run stops, writes its partial results and is
    marked incomplete."""
    out = tmp_path / "rep"
    proc = start("reproduce", "--output", out, "--t-final", "30", cwd=tmp_path)
    orders = [out / f"order{m}" for m in (1, 2, 3)]
    # The runs' placeholders are written just before the workers start.
    wait_until(lambda: all((d / "summary.json").exists() for d in orders), proc)
    if HAS_CHILDREN_FILE:  # a slow machine: let the workers load pydrake first
        wait_until(lambda: workers_running(proc.pid, 3), proc)
    time.sleep(3.0)
    assert proc.poll() is None
    if target == "process group":
        os.killpg(proc.pid, signum)
    else:
        os.kill(proc.pid, signum)
    t0 = time.monotonic()
    errors = finish(proc)
    assert errors == ["drake-el: interrupted"]
    assert proc.returncode == 130
    # bounded, not instant: the main process also finishes the side job it is in
    # (theory report, diagram or the short Zeno probe), seconds on a slow machine
    assert time.monotonic() - t0 < 45
    top = json.loads((out / "summary.json").read_text())
    assert top == {"complete": False, "reason": INTERRUPTED}
    for d in orders:
        summary = json.loads((d / "summary.json").read_text())
        assert summary["complete"] is False, d
        assert summary["stop_kind"] == "interrupted" and summary["reason"] == INTERRUPTED
        assert 0 < summary["t_reached"] < 30
        assert (d / "events.csv").is_file() and (d / "trajectories.npz").is_file()
    assert not list(out.rglob(".*.tmp"))


@pytest.mark.skipif(not HAS_CHILDREN_FILE, reason="needs Linux /proc/PID/task/PID/children")
def test_a_worker_that_dies_does_not_hang_reproduce(tmp_path):
    """A worker killed (or aborted by a C++ assertion, which Python cannot
    catch) would leave multiprocessing.Pool waiting for its task for ever:
    reproduce ends with one line and exit code 4, the other runs keep their
    partial results, and the folder says it is incomplete."""
    out = tmp_path / "rep"
    proc = start("reproduce", "--output", out, "--t-final", "30", cwd=tmp_path)
    orders = [out / f"order{m}" for m in (1, 2, 3)]
    wait_until(lambda: all((d / "summary.json").exists() for d in orders), proc)
    wait_until(lambda: workers_running(proc.pid, 3), proc)
    time.sleep(3.0)
    assert proc.poll() is None
    os.kill(worker_pids(proc.pid)[0], signal.SIGKILL)
    t0 = time.monotonic()
    errors = finish(proc)
    assert proc.returncode == 4
    assert len(errors) == 1 and errors[0].startswith("drake-el: internal error: WorkerDied:")
    assert "exit code -9" in errors[0]
    assert time.monotonic() - t0 < 55  # bounded (see test_wait_* for the lost run)
    top = json.loads((out / "summary.json").read_text())
    assert top["complete"] is False and "WorkerDied" in top["reason"]
    kinds = sorted(
        json.loads((d / "summary.json").read_text()).get("stop_kind", "none") for d in orders
    )
    # the killed run keeps its placeholder; the two others stopped and wrote
    assert kinds == ["interrupted", "interrupted", "none"]
    assert not list(out.rglob(".*.tmp"))


class FakeResult:
    def __init__(self, ready):
        self._ready = ready

    def ready(self):
        return self._ready


class FakeWorker:
    def __init__(self, exitcode):
        self.exitcode = exitcode


def test_wait_raises_when_a_worker_died():
    from drake_el.reproduce import WorkerDied, _wait

    pending = {1: FakeResult(True), 2: FakeResult(False)}
    with pytest.raises(WorkerDied, match="exit code -9"):
        _wait(pending, None, None, workers=[FakeWorker(None), FakeWorker(-9)])


def test_wait_does_not_wait_for_the_runs_of_dead_workers():
    from drake_el.reproduce import _wait

    pending = {1: FakeResult(True), 2: FakeResult(False)}
    t0 = time.monotonic()
    assert _wait(pending, None, None, timeout=5.0, lost=1) is True
    assert time.monotonic() - t0 < 0.1
    assert _wait(pending, None, None, timeout=0.3, lost=0) is False  # the timeout bounds it


RUN_MANY_FROM_PYTHON = """
from pathlib import Path
from drake_el import reproduce
from drake_el.scenario import load_scenario

outdirs = {k: Path(f"run{k}") for k in (1, 2)}
reproduce.run_many({1: load_scenario(), 2: load_scenario()}, t_final=30.0, jobs=2,
                   outdirs=outdirs)
"""


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.skipif(not HAS_CHILDREN_FILE, reason="needs Linux /proc/PID/task/PID/children")
def test_workers_of_a_parent_that_died_write_their_partial_results_and_exit(tmp_path):
    """multiprocessing.Pool's workers would wait for tasks for ever once
    their parent is gone: each stops its run at the next chunk, writes it
    and exits."""
    proc = subprocess.Popen(
        [sys.executable, "-c", RUN_MANY_FROM_PYTHON],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its workers too: the cleanup below kills the group
    )
    try:
        wait_until(lambda: workers_running(proc.pid, 2), proc)
        workers = worker_pids(proc.pid)
        time.sleep(3.0)
        os.kill(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=30)
        deadline = time.monotonic() + 30
        while any(pid_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(pid_alive(w) for w in workers), "orphaned workers are still running"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    for k in (1, 2):
        summary = json.loads((tmp_path / f"run{k}" / "summary.json").read_text())
        assert summary["complete"] is False and summary["stop_kind"] == "interrupted", summary
        assert 0 < summary["t_reached"] < 30
        assert (tmp_path / f"run{k}" / "trajectories.npz").is_file()
    assert not list(tmp_path.rglob(".*.tmp"))


def test_a_run_queued_when_ctrl_c_came_is_not_started(tmp_path, monkeypatch):
    """A worker that takes a queued run after its Ctrl-C leaves the run's
    "queued" placeholder (before: it built the diagram, ran a chunk and
    wrote "interrupted")."""
    from drake_el import reproduce
    from drake_el.results import RUN_QUEUED, mark_started
    from drake_el.scenario import load_scenario

    monkeypatch.setitem(reproduce._worker_state, "interrupted", True)
    mark_started(tmp_path, "run", reason=RUN_QUEUED)
    assert reproduce._worker(load_scenario(), 0.5, 3, tmp_path) is None
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary == {"complete": False, "reason": "run queued; not started"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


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
    with cli._sigterm_as_ctrl_c():
        progress_probe()
    assert seen == [cli._terminate_as_interrupt]
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
