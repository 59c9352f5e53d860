"""The Dask engine (drake_el.runner): outcomes, progress, a cooperative
Ctrl-C, a worker that dies, and its argument checks."""

import os
import signal
import time

import pytest

from drake_el.runner import (
    Case,
    checked_scheduler,
    default_workers,
    run_cases,
)
from drake_el.scenario import ScenarioError, load_scenario, replace


@pytest.fixture(scope="module")
def periodic():
    return replace(load_scenario(), **{"trigger.mode": "periodic"})


def test_every_case_comes_back_with_its_progress(dask_client, periodic):
    outcomes, progress = {}, []
    cases = [
        Case("a", periodic, 0.05),
        Case("b", replace(periodic, **{"observer.order": 1, "observer.gains": [20.0]}), 0.05),
    ]
    run_cases(
        cases,
        on_outcome=lambda o: outcomes.setdefault(o.key, o),
        on_progress=lambda k, t: progress.append((k, t)),
        client=dask_client,
    )
    assert sorted(outcomes) == ["a", "b"]
    for o in outcomes.values():
        assert o.failure is None and o.result.complete
        assert o.result.t_reached == pytest.approx(0.05)
        assert o.worker.startswith("tcp://127.0.0.1:")
    assert outcomes["b"].result.scenario.observer.order == 1
    assert {k for k, t in progress if t == 0.0} == {"a", "b"}  # each start is reported


def test_ctrl_c_stops_the_run_in_progress_and_starts_no_other(dask_client, periodic):
    """jobs=1: one case in flight. The Ctrl-C (here raised by the progress
    callback, as the signal would be in the waiting loop) stops it at its
    next chunk: it comes back incomplete with what it logged; the queued
    case never starts."""
    outcomes = {}

    def progress(key, t):
        if t > 0:
            raise KeyboardInterrupt

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        run_cases(
            [Case("first", periodic, 30.0), Case("second", periodic, 30.0)],
            on_outcome=lambda o: outcomes.setdefault(o.key, o),
            on_progress=progress,
            client=dask_client,
            jobs=1,
        )
    assert time.monotonic() - t0 < 20
    assert list(outcomes) == ["first"]
    result = outcomes["first"].result
    assert result.stop_kind == "interrupted" and not result.complete
    assert 0 < result.t_reached < 30 and result.t.size > 0


def test_a_worker_that_dies_fails_its_own_case_only(dask_client, periodic):
    """SIGKILL to the worker of one case: that case fails with the reason,
    the other one finishes (no retry, no bystander)."""
    outcomes, killed = {}, []

    def progress(key, t):
        if key == "victim" and t > 0 and not killed:
            processing = dask_client.processing()
            (address,) = [w for w, keys in processing.items() if any("victim" in k for k in keys)]
            pid = dask_client.run(os.getpid, workers=[address])[address]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    run_cases(
        [Case("victim", periodic, 20.0), Case("bystander", periodic, 1.0)],
        on_outcome=lambda o: outcomes.setdefault(o.key, o),
        on_progress=progress,
        client=dask_client,
    )
    assert killed
    assert outcomes["victim"].result is None
    assert "worker process died" in outcomes["victim"].failure
    assert outcomes["bystander"].result.complete
    dask_client.wait_for_workers(2, timeout=60)  # the nanny restarts it for the next tests


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(jobs=0), "jobs: expected None or an integer >= 1, got 0"),
        (dict(jobs=True), "jobs: expected None or an integer >= 1, got True"),
        (dict(scheduler="tcp://"), "scheduler: 'tcp://' is not a scheduler address"),
        (dict(scheduler=""), "scheduler: expected an address"),
        (dict(scheduler="tcp://127.0.0.1:1"), "scheduler: cannot reach tcp://127.0.0.1:1"),
    ],
)
def test_bad_arguments_are_refused_in_one_line(kwargs, message, periodic):
    with pytest.raises(ScenarioError, match="^" + message.replace("(", r"\(").replace(")", r"\)")):
        run_cases([Case("a", periodic, 0.01)], on_outcome=lambda o: None, **kwargs)


def test_duplicate_keys_are_refused(periodic):
    with pytest.raises(ScenarioError, match="keys must be unique"):
        run_cases([Case("a", periodic), Case("a", periodic)], on_outcome=lambda o: None)


def test_a_scheduler_address_gets_tcp_when_it_has_no_protocol():
    assert checked_scheduler("host:8786", reach=False) == "tcp://host:8786"
    assert checked_scheduler(" tcp://10.0.0.2:8786 ", reach=False) == "tcp://10.0.0.2:8786"


@pytest.mark.parametrize("cases, workers", [(1, 1), (3, 3), (4, 4), (5, 2), (100, 2)])
def test_default_workers(cases, workers, monkeypatch):
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    assert default_workers(cases) == workers


@pytest.mark.parametrize("allowed_failures", [0, 3])
def test_a_scheduler_that_retries_dead_workers_cases_is_pointed_out(capsys, allowed_failures):
    import dask
    from distributed import Client, LocalCluster

    from drake_el.runner import _note_retries

    config = {"distributed.scheduler.allowed-failures": allowed_failures}
    with (
        dask.config.set(config),
        LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        _note_retries(client, "tcp://example:8786")
    err = capsys.readouterr().err
    if allowed_failures:
        assert err.count("\n") == 1
        assert err.startswith("drake-el: the scheduler at tcp://example:8786 retries a case")
        assert "allowed-failures = 3" in err and "up to 4 times" in err
    else:
        assert err == ""


@pytest.mark.parametrize(
    "followers, growth", [(1, 1.0), (4, 1.0), (16, 1.74), (64, 2.34), (256, 2.91), (1024, 2.91)]
)
def test_the_wall_time_estimate_grows_per_follower_as_the_benchmark_measured(followers, growth):
    from drake_el.resources import growth_per_follower

    assert growth_per_follower(followers) == pytest.approx(growth)
    assert 1.0 < growth_per_follower(8) < 1.74  # interpolated between the measured rings


SCRIPT_WITHOUT_GUARD = """\
from drake_el.runner import Case, run_cases
from drake_el.scenario import load_scenario, replace

s = replace(load_scenario(), **{"trigger.mode": "periodic", "t_final": 0.01})
run_cases([Case("a", s)], jobs=1, on_outcome=lambda *a: None)
"""


@pytest.mark.slow
@pytest.mark.parametrize("how", ["file", "stdin"])
def test_workers_that_cannot_import_the_main_script_say_why(how, tmp_path):
    """A script without the __main__ guard (each worker would run it again)
    or read from stdin (no file to import): a RuntimeError saying so, not
    Dask's "Nanny failed to start"."""
    import subprocess
    import sys

    script = tmp_path / "batch.py"
    script.write_text(SCRIPT_WITHOUT_GUARD)
    args, stdin = ([str(script)], None) if how == "file" else (["-"], SCRIPT_WITHOUT_GUARD)
    proc = subprocess.run(
        [sys.executable, *args],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 1
    last = proc.stderr.strip().splitlines()[-1]
    want = "needs its code under if __name__" if how == "file" else "<stdin> is not a file"
    assert last.startswith("RuntimeError: the local Dask workers did not start: "), last
    assert want in last
