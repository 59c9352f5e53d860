"""drake-el study: study files, their cases, a grid and a Monte Carlo run
on Dask, resumption, a worker killed mid-run, a real scheduler through
--scheduler, and the refusals."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drake_el import cli
from drake_el.scenario import ScenarioError
from drake_el.study import case_id, load_study, parse_key, study_cases
from drake_el.study_runs import run_study

PERIODIC = "base: {trigger: {mode: periodic}}\n"
GRID = PERIODIC + "t_final: 0.1\ngrid:\n  trigger.sigma: [0.2, 0.4]\n  controller.k1: [0.9, 1.8]\n"
RANDOM = (
    PERIODIC
    + "t_final: 0.1\n"
    + "random:\n  samples: 4\n  seed: 5\n  draws:\n"
    + "    followers[*].actual.masses: {distribution: uniform, low: -0.3, high: 0.3, "
    + "apply: relative}\n"
    + "    followers[*].disturbance[*][*].phase: {distribution: uniform, low: 0.0, high: 6.28}\n"
)


def test_keys_address_one_follower_or_all():
    assert parse_key("followers[*].actual.masses") == ["followers", "*", "actual", "masses"]
    assert parse_key("graph.adjacency[0][3]") == ["graph", "adjacency", 0, 3]
    study = load_study(data=PERIODIC + "grid: {'followers[1].q0': [[0.0, 0.0]]}\n")
    (case,) = study_cases(study)
    assert case.scenario.followers[1].q0 == [0.0, 0.0]
    assert case.scenario.followers[0].q0 == [-1.1, 1.1]
    study = load_study(data=PERIODIC + "grid: {'followers[*].q0': [[0.0, 0.0]]}\n")
    (case,) = study_cases(study)
    assert all(f.q0 == [0.0, 0.0] for f in case.scenario.followers)


def test_a_grid_is_a_full_factorial():
    cases = study_cases(load_study(data=GRID))
    assert [(c.varied["trigger.sigma"], c.varied["controller.k1"]) for c in cases] == [
        (0.2, 0.9),
        (0.2, 1.8),
        (0.4, 0.9),
        (0.4, 1.8),
    ]
    assert len({c.case_id for c in cases}) == 4
    assert all(c.scenario.t_final == 0.1 and c.scenario.trigger.mode == "periodic" for c in cases)


def test_the_same_seed_gives_the_same_cases():
    a = study_cases(load_study(data=RANDOM))
    b = study_cases(load_study(data=RANDOM))
    c = study_cases(load_study(data=RANDOM.replace("seed: 5", "seed: 6")))
    assert [x.case_id for x in a] == [x.case_id for x in b]
    assert [x.varied for x in a] == [x.varied for x in b]
    assert not {x.case_id for x in a} & {x.case_id for x in c}
    masses = np.array([[f.actual.masses for f in x.scenario.followers] for x in a])
    base = np.array([[1.2, 1.1], [0.9, 1.2], [1.1, 0.9], [1.3, 1.25]])
    assert np.all(masses >= 0.7 * base - 1e-12) and np.all(masses <= 1.3 * base + 1e-12)
    assert len({x.case_id for x in a}) == 4


def test_a_case_id_is_its_scenario():
    (case,) = study_cases(load_study(data=PERIODIC + "grid: {trigger.sigma: [0.3]}\n"))
    assert case.case_id == case_id(case.scenario) and len(case.case_id) == 12
    assert (
        study_cases(load_study(data=PERIODIC + "grid: {trigger.sigma: [0.3]}\n"))[0].case_id
        == case.case_id
    )


@pytest.mark.parametrize(
    "text, message",
    [
        ("grid: {trigger.sigmaa: [0.1]}\n", "grid.trigger.sigmaa: no such scenario key"),
        ("grid: {trigger.sigma: []}\n", "grid.trigger.sigma: expected a non-empty list"),
        (
            "grid: {trigger.sigma: [0.3, 1.5]}\n",
            "case grid point 1 (trigger.sigma = 1.5): trigger.sigma: 1.5 is outside",
        ),
        (
            "grid: {'followers[7].q0': [[0, 0]]}\n",
            "grid.followers[7].q0: index 7 is past the end of followers",
        ),
        ("grid: {trigger.sigma: [0.3, 0.3]}\n", "is the same scenario as grid point 0"),
        ("{}\n", "the study varies nothing"),
        ("grids: {}\n", "grids: unknown key"),
        ("t_final: -1\ngrid: {trigger.sigma: [0.3]}\n", "t_final: must be a finite number > 0"),
        (
            "random: {samples: 2, draws: {'followers[*].actual.masses': "
            "{distribution: normal, mean: 0, std: 0.1, apply: relative}}}\n",
            "random.draws.followers[*].actual.masses: can draw invalid values (no low bound",
        ),
        (
            "random: {samples: 2, draws: {trigger.sigma: "
            "{distribution: uniform, low: 0.1, high: 1.2}}}\n",
            "random.draws.trigger.sigma: can draw invalid values (high 1.2): trigger.sigma",
        ),
        (
            "random: {samples: 2, draws: {trigger.sigma: {low: 0.5, high: 0.1}}}\n",
            "low must be below high",
        ),
        ("random: {samples: 2}\n", "random.draws: samples without a key to draw"),
        (
            "random: {samples: 2, draws: {trigger.mode: {low: 0, high: 1}}}\n",
            "random.draws.trigger.mode: trigger.mode is not a number",
        ),
        ("random: {samples: 2.5, draws: {}}\n", "random.samples: expected an integer"),
        ("base: nowhere.yaml\ngrid: {trigger.sigma: [0.3]}\n", "base: "),
        ("grid: {trigger.sigma: [0.3]}\ngrid: {trigger.a: [1]}\n", "duplicate key 'grid'"),
        ("grid: {observer: [3]}\n", "grid.observer: expected a mapping, got 3"),
        (
            "grid: {observer: [{order: 1, gainz: [20]}]}\n",
            "grid.observer.gainz: unknown key (allowed: kind, order, gains, gain_matrices, period)",
        ),
        ("grid: {followers: [[3]]}\n", "grid.followers[0]: expected a mapping, got 3"),
        ("grid: {observer.order: [1, 2]}\n", "vary the observer as a whole instead"),
        ("grid: {t_final: [0.02, 0.04]}\nt_final: 1\n", "leave the study's t_final out"),
    ],
    ids=lambda x: x[:40] if isinstance(x, str) else x,
)
def test_bad_study_files_are_refused_with_exit_2(text, message, tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert cli.main(["study", str(path), "--output", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "out").exists()


def test_a_grid_study_writes_its_table_and_tradeoff(tmp_path, dask_client):
    out = tmp_path / "grid"
    data = run_study(load_study(data=GRID), out, client=dask_client)
    assert data["complete"] is True and data["num_cases"] == 4 and data["ran_now"] == 4
    assert data["versions"]["drake"] and data["seed"] == 0
    import pandas as pd

    csv = pd.read_csv(out / "runs.csv")
    parquet = pd.read_parquet(out / "runs.parquet")
    assert len(csv) == len(parquet) == 4
    assert list(csv["trigger.sigma"]) == [0.2, 0.2, 0.4, 0.4]
    assert set(csv["ended"]) == {"finished"}
    assert (
        csv["events_total"] == csv[[f"events_follower{i}" for i in range(1, 5)]].sum(axis=1)
    ).all()
    assert (csv["worker"].str.startswith("tcp://127.0.0.1:")).all()
    assert (csv["rms_tracking_error"] > 0).all() and (
        csv["min_inter_event_time"] >= 1e-3 - 1e-12
    ).all()
    assert (out / "tradeoff.png").stat().st_size > 0 and not (out / "distributions.png").exists()
    md = (out / "study.md").read_text()
    assert "## By `trigger.sigma`" in md and "## By `controller.k1`" in md
    for case in csv["case"]:
        summary = json.loads((out / "cases" / case / "summary.json").read_text())
        assert summary["case_id"] == case and summary["complete"] is True
        assert not (out / "cases" / case / "trajectories.npz").exists()  # not kept by default
    assert not list(out.rglob(".*.tmp"))


def test_a_monte_carlo_study_writes_its_distributions(tmp_path, dask_client):
    out = tmp_path / "mc"
    text = RANDOM + "keep: {trajectories: true}\n"
    data = run_study(load_study(data=text), out, client=dask_client)
    assert data["complete"] is True and data["num_cases"] == 4
    import pandas as pd

    df = pd.read_parquet(out / "runs.parquet")
    assert list(df["sample"]) == [0, 1, 2, 3]
    assert "followers[3].actual.masses[1]" in df.columns
    assert (out / "distributions.png").stat().st_size > 0
    assert "reached consensus" in (out / "study.md").read_text()
    for case in df["case"]:
        assert (out / "cases" / case / "trajectories.npz").is_file()


def test_an_interrupted_study_resumes_without_recomputing(tmp_path, dask_client):
    """Ctrl-C after the first case: study.json says incomplete; the same
    study on the same folder runs only the rest and the table is whole."""
    out = tmp_path / "resume"
    study = load_study(data=GRID)
    ended = []

    def stop_after_first(done, total, failed):
        ended.append(done)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(study, out, client=dask_client, jobs=1, on_case=stop_after_first)
    state = json.loads((out / "study.json").read_text())
    assert state["complete"] is False and "interrupted" in state["reason"]
    finished = {
        p.parent.name: p.stat().st_mtime_ns
        for p in (out / "cases").glob("*/summary.json")
        if json.loads(p.read_text())["stop_kind"] == "finished"
    }
    assert len(finished) >= 1
    data = run_study(study, out, client=dask_client)
    assert data["complete"] is True and data["resumed"] == len(finished)
    assert data["ran_now"] == 4 - len(finished)
    for case, mtime in finished.items():  # not recomputed, not rewritten
        assert (out / "cases" / case / "summary.json").stat().st_mtime_ns == mtime
    import pandas as pd

    df = pd.read_csv(out / "runs.csv")
    assert len(df) == 4 and set(df["ended"]) == {"finished"}


@pytest.mark.slow
def test_a_killed_worker_fails_only_its_case(tmp_path, dask_client):
    out = tmp_path / "kill"
    killed = []

    def on_case(done, total, failed):
        pass

    import threading

    def killer():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            processing = dask_client.processing()
            busy = [w for w, keys in processing.items() if keys]
            if len(busy) == 2:
                time.sleep(1.0)
                pid = dask_client.run(os.getpid, workers=[busy[0]])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
            time.sleep(0.1)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    data = run_study(
        load_study(data=PERIODIC + "t_final: 3\ngrid: {trigger.sigma: [0.2, 0.4]}\n"),
        out,
        client=dask_client,
        on_case=on_case,
    )
    thread.join()
    assert len(killed) == 1  # one worker was killed, while both ran a case
    assert data["complete"] is False and data["failed"] == 1
    import pandas as pd

    df = pd.read_csv(out / "runs.csv")
    assert sorted(df["ended"]) == ["failed", "finished"]
    failed = df[df["ended"] == "failed"].iloc[0]
    assert "worker process died" in failed["reason"]
    summary = json.loads((out / "cases" / failed["case"] / "summary.json").read_text())
    assert summary["stop_kind"] == "failed"
    dask_client.wait_for_workers(2, timeout=60)
    again = run_study(
        load_study(data=PERIODIC + "t_final: 3\ngrid: {trigger.sigma: [0.2, 0.4]}\n"),
        out,
        client=dask_client,
    )
    assert again["ran_now"] == 1 and again["failed"] == 0  # the failed case runs again
    assert again["complete"] is True


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_a_real_scheduler_and_worker_through_the_command_line(tmp_path):
    """`dask scheduler` and `dask worker` started as processes on
    127.0.0.1, used through --scheduler, then stopped."""
    dask = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"}
    procs = [
        subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    ]
    try:
        procs.append(
            subprocess.Popen(
                [
                    dask,
                    "worker",
                    address,
                    "--host",
                    "127.0.0.1",
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                ],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        )
        study = tmp_path / "study.yaml"
        study.write_text(PERIODIC + "t_final: 0.05\ngrid: {trigger.sigma: [0.2, 0.4]}\n")
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "drake_el.cli",
                "study",
                str(study),
                "--output",
                str(tmp_path / "out"),
                "--scheduler",
                address,
            ],
            capture_output=True,
            text=True,
            timeout=240,
        )
        assert proc.returncode == 0, proc.stderr
        state = json.loads((tmp_path / "out" / "study.json").read_text())
        assert state["complete"] is True and state["engine"] == address
        assert "retries" not in proc.stderr  # started with allowed-failures 0
        import pandas as pd

        df = pd.read_csv(tmp_path / "out" / "runs.csv")
        assert len(df) == 2 and set(df["ended"]) == {"finished"}
    finally:
        for p in reversed(procs):
            os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


@pytest.mark.slow
def test_ctrl_c_stops_a_study_from_the_command_line(tmp_path):
    """SIGINT to the whole process group (Ctrl-C in a terminal): exit 130
    within seconds, one line, each run in progress kept incomplete."""
    study = tmp_path / "study.yaml"
    study.write_text(PERIODIC + "t_final: 40\ngrid: {trigger.sigma: [0.2, 0.4, 0.6]}\n")
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "drake_el.cli",
            "study",
            str(study),
            "--output",
            str(out),
            "--jobs",
            "2",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 90
        while not (out / "study.json").exists():
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)

        def running():
            return [
                p for p in (out / "cases").glob("*/summary.json") if "run started" in p.read_text()
            ]

        while len(running()) < 2:  # both workers' runs under way
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGINT)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=60)
        assert time.monotonic() - t0 < 15
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    lines = [e for e in err.splitlines() if not e.startswith("study:")]
    assert proc.returncode == 130 and lines == ["drake-el: interrupted"], err
    state = json.loads((out / "study.json").read_text())
    assert state["complete"] is False and "interrupted" in state["reason"]
    kinds = [json.loads(p.read_text())["stop_kind"] for p in (out / "cases").glob("*/summary.json")]
    assert kinds.count("interrupted") == 2, kinds
    assert not list(out.rglob(".*.tmp"))


@pytest.mark.parametrize(
    "name, count, t_final",
    [("sigma_study.yaml", 9, 20.0), ("robustness.yaml", 64, 50.0)],
)
def test_the_example_studies_give_their_cases(name, count, t_final):
    from support import EXAMPLES

    cases = study_cases(load_study(EXAMPLES / name))
    assert len(cases) == count and len({c.case_id for c in cases}) == count
    assert all(
        c.scenario.t_final == t_final and c.scenario.trigger.mode == "periodic" for c in cases
    )


# ------------------------------------------------- what a study says it ran

SHORT = PERIODIC + "t_final: 0.02\ngrid: {trigger.sigma: [0.2, 0.4]}\n"


def test_grid_over_t_final_reaches_each_horizon(tmp_path, dask_client):
    out = tmp_path / "horizons"
    data = run_study(
        load_study(data=PERIODIC + "grid: {t_final: [0.02, 0.04]}\n"), out, client=dask_client
    )
    assert data["complete"] is True
    assert data["t_final"] is None and data["t_final_range"] == [0.02, 0.04]
    import pandas as pd

    df = pd.read_csv(out / "runs.csv")
    np.testing.assert_allclose(df["t_reached"], df["t_final"])
    np.testing.assert_allclose(sorted(df["t_reached"]), [0.02, 0.04])
    for case in df["case"]:
        summary = json.loads((out / "cases" / case / "summary.json").read_text())
        assert summary["t_reached"] == pytest.approx(summary["t_requested"])
    assert "t_final per case, 0.02 to 0.04 s" in (out / "study.md").read_text()


def test_t_final_flag_applies_or_refused(tmp_path, capsys):
    cases = study_cases(load_study(data=SHORT), t_final=0.03)
    assert [c.scenario.t_final for c in cases] == [0.03, 0.03]
    assert not {c.case_id for c in cases} & {c.case_id for c in study_cases(load_study(data=SHORT))}
    for varying in (
        "grid: {t_final: [0.02, 0.04]}\n",
        "random: {samples: 2, draws: {t_final: {low: 0.02, high: 0.04}}}\n",
    ):
        path = tmp_path / "varies.yaml"
        path.write_text(PERIODIC + varying)
        out = tmp_path / "out"
        code = cli.main(["study", str(path), "--output", str(out), "--t-final", "0.07"])
        err = capsys.readouterr().err.strip()
        assert code == 2 and len(err.splitlines()) == 1, err
        assert "t_final" in err and "gives each case its own horizon" in err
        assert not out.exists()


def test_resume_after_tolerance_edit(tmp_path, dask_client):
    """Consensus is recomputed from each case's stored error: a tolerance
    edit changes the table and the cases' summaries without running them."""
    out = tmp_path / "tol"
    strict = run_study(
        load_study(data=SHORT + "consensus_tolerance: 1.0e-9\n"), out, client=dask_client
    )
    assert strict["ran_now"] == 2
    import pandas as pd

    assert not pd.read_csv(out / "runs.csv")["consensus"].any()
    loose = run_study(load_study(data=SHORT + "consensus_tolerance: 50\n"), out, client=dask_client)
    assert loose["ran_now"] == 0 and loose["resumed"] == 2 and loose["complete"] is True
    df = pd.read_csv(out / "runs.csv")
    assert df["consensus"].all() and (df["tracking_error_last_10pct"] < 50).all()
    for case in df["case"]:
        summary = json.loads((out / "cases" / case / "summary.json").read_text())
        assert summary["metrics"]["consensus"] is True and summary["consensus_tolerance"] == 50
    assert (out / "study.md").read_text().count("| 1 of 1 |") == 2  # per sigma: consensus


def test_resume_after_keep_edit(tmp_path, dask_client):
    """A case without a file the edited study keeps runs again."""
    out = tmp_path / "keep"
    one = PERIODIC + "t_final: 0.02\ngrid: {trigger.sigma: [0.2]}\n"
    first = run_study(load_study(data=one), out, client=dask_client)
    assert first["ran_now"] == 1
    kept = one + "keep: {trajectories: true, events: true, figures: true}\n"
    again = run_study(load_study(data=kept), out, client=dask_client)
    assert again["ran_now"] == 1 and again["resumed"] == 0
    names = ("trajectories.npz", "events.csv", "observer.png", "tracking.png", "triggers.png")
    for folder in (out / "cases").iterdir():
        summary = json.loads((folder / "summary.json").read_text())
        assert all((folder / n).is_file() and n in summary["files"] for n in names)
    assert run_study(load_study(data=kept), out, client=dask_client)["ran_now"] == 0


def test_jobs_bound(tmp_path, capsys, monkeypatch):
    from drake_el.runner import checked_jobs, local_workers, max_jobs

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    assert max_jobs() == 8 and checked_jobs(8) == 8
    with pytest.raises(ScenarioError, match=r"jobs: 9 worker processes is more than 8"):
        checked_jobs(9)
    assert checked_jobs(100, local=False) == 100  # a scheduler's cases in flight
    assert local_workers(8, 2) == 2 and local_workers(None, 2) == 2 and local_workers(3, 5) == 3
    path = tmp_path / "s.yaml"
    path.write_text(SHORT)
    for command in (
        ["study", str(path)],
        ["reproduce", "--t-final", "0.02"],
        ["compare", "--t-final", "0.02"],
    ):
        out = tmp_path / command[0]
        code = cli.main([*command, "--output", str(out), "--jobs", "100000"])
        err = capsys.readouterr().err.strip()
        assert (
            code == 2
            and err
            == "drake-el: jobs: 100000 worker processes is more than 8 (4 per core, 2 cores here)"
        ), err
        assert not out.exists()


def _fake_engine(fail: int):
    """run_cases without Dask: the case number ``fail`` loses its worker,
    the others run here."""
    from drake_el.runner import Outcome
    from drake_el.simulate import run

    def run_cases(cases, *, on_outcome, **kwargs):
        for i, case in enumerate(cases):
            if i == fail:
                on_outcome(Outcome(case.key, None, "its worker process died while running it"))
            else:
                on_outcome(
                    Outcome(case.key, run(case.scenario, t_final=case.t_final), None, "here")
                )

    return run_cases


def test_failed_case_marks_study_incomplete(tmp_path, monkeypatch):
    import drake_el.batch as batch  # the skeleton every batch runs its cases through

    out = tmp_path / "failed"
    monkeypatch.setattr(batch, "run_cases", _fake_engine(fail=0))
    data = run_study(load_study(data=SHORT), out)
    assert data["complete"] is False and data["failed"] == 1
    assert "1 of 2 case(s) failed" in data["reason"]
    assert json.loads((out / "study.json").read_text())["complete"] is False
    monkeypatch.setattr(batch, "run_cases", _fake_engine(fail=-1))
    again = run_study(load_study(data=SHORT), out)
    assert again["complete"] is True and again["ran_now"] == 1 and again["failed"] == 0


def test_runs_csv_header_without_cases(tmp_path):
    out = tmp_path / "none"

    def interrupt(todo, done):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(load_study(data=SHORT), out, on_start=interrupt)
    header = (out / "runs.csv").read_text().splitlines()
    assert header[0].startswith(
        "case,grid_point,sample,trigger.sigma,ended,complete,reason,t_reached,events_follower1,"
    )
    assert len(header) == 1 and "consensus" in header[0]
    assert json.loads((out / "study.json").read_text())["complete"] is False


def test_grid_values_may_be_mappings():
    text = PERIODIC + (
        "grid:\n"
        "  observer: [{order: 1, gains: [20]}, {order: 2, gains: [20, 100]}]\n"
        "  'followers[0].actual': [{masses: [1.0, 1.5]}]\n"
    )
    cases = study_cases(load_study(data=text))
    assert [(c.scenario.observer.order, c.scenario.observer.gains) for c in cases] == [
        (1, [20.0]),
        (2, [20.0, 100.0]),
    ]
    base = load_study(data=text).base
    for c in cases:  # merged over the base's sections
        assert c.scenario.observer.period == base.observer.period
        assert c.scenario.followers[0].actual.masses == [1.0, 1.5]
        assert c.scenario.followers[0].actual.lengths == base.followers[0].actual.lengths
        assert c.scenario.followers[1].actual == base.followers[1].actual


@pytest.mark.slow
def test_interrupt_while_the_cluster_starts_ends_within_seconds(tmp_path):
    """Workers that take minutes to start (a preload that sleeps): SIGTERM
    to drake-el ends it within seconds, exit 130, study.json interrupted."""
    preload = tmp_path / "slow_start.py"
    preload.write_text("import time\n\ntime.sleep(120)\n")
    study = tmp_path / "study.yaml"
    study.write_text(SHORT)
    out = tmp_path / "out"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__PRELOAD": json.dumps([str(preload)])}
    command = [sys.executable, "-m", "drake_el.cli", "study", str(study), "--output", str(out)]
    proc = subprocess.Popen(
        [*command, "--jobs", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 90
        while not (out / "study.json").exists():
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        time.sleep(2.0)  # the workers are starting
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    lines = [e for e in err.splitlines() if not e.startswith("study:")]
    assert proc.returncode == 130 and lines == ["drake-el: interrupted"], err
    state = json.loads((out / "study.json").read_text())
    assert state["complete"] is False and "interrupted" in state["reason"]
