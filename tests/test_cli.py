"""The command line and the results folder, on short horizons."""

import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_cli_folders import assert_only_program_files

from drake_el import cli
from drake_el.builder import build_diagram
from drake_el.results import stable_graphviz
from drake_el.scenario import load_scenario
from drake_el.simulate import run

ROOT = Path(__file__).resolve().parent.parent
SUMMARY_KEYS = {
    "complete",
    "t_final",
    "num_followers",
    "events_per_follower",
    "min_inter_event_time",
    "median_inter_event_time",
    "final_position_error",
    "final_velocity_error",
    "rms_observer_error",
    "wall_time_s",
    "checks",
}


def drake_el(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "drake_el.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["simulate", "--output", "x", "--t-final", "-3"], "--t-final"),
        (["simulate", "--output", "x", "--t-final", "nan"], "--t-final"),
        (["simulate", "/nonexistent.yaml", "--output", "x"], "no such scenario file"),
        (["frobnicate"], "invalid choice"),
        (["check", "BAD"], "no such scenario file"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, fragment, capsys):
    code = cli.main(args)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert fragment in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["diagram", "--output", "dd", "--max-depth", "3000000000"],
            "drake-el diagram: argument --max-depth: must be an integer from 0 to 100, "
            "got 3000000000",
        ),
        (
            ["diagram", "--output", "dd", "--max-depth", "-1"],
            "drake-el diagram: argument --max-depth: must be an integer from 0 to 100, got -1",
        ),
        (
            ["diagram", "--output", "dd", "--max-depth", "two"],
            "drake-el diagram: argument --max-depth: expected an integer, got 'two'",
        ),
    ]
    + [
        (
            [command, "--output", "", *horizon],
            f"drake-el {command}: argument --output: expected a folder path, got an empty string",
        )
        for command, horizon in (
            ("simulate", ["--t-final", "0.05"]),
            ("reproduce", ["--t-final", "0.05", "--jobs", "1"]),
            ("diagram", []),
            ("compare", ["--t-final", "0.05", "--jobs", "1"]),
        )
    ],
)
def test_bad_output_or_depth_is_refused_before_any_file(
    args, message, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)  # --output "" would be the current folder
    code = cli.main(args)
    assert code == 2
    assert capsys.readouterr().err.splitlines() == [message]
    assert list(tmp_path.iterdir()) == []  # no folder, no file


def test_every_depth_in_the_range_exports(tmp_path):
    for depth in (0, 100):
        assert (
            cli.main(["diagram", "--output", str(tmp_path / str(depth)), "--max-depth", str(depth)])
            == 0
        )
        assert (tmp_path / str(depth) / "diagram.dot").read_text().startswith("digraph")


def test_bad_yaml_value_from_the_shell(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("trigger: {sigma: 2.0}\n")
    proc = drake_el("simulate", bad, "--output", tmp_path / "out")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert "trigger.sigma" in proc.stderr and "Traceback" not in proc.stderr


def test_simulate_writes_a_consistent_results_folder(tmp_path, monkeypatch):
    import drake_el.builder
    import drake_el.simulate

    built = []  # every diagram built: one, the one simulated, whose export diagram.dot is

    def counted(*args, **kwargs):
        built.append(build_diagram(*args, **kwargs))
        return built[-1]

    monkeypatch.setattr(drake_el.builder, "build_diagram", counted)
    monkeypatch.setattr(drake_el.simulate, "build_diagram", counted)
    out = tmp_path / "run"
    code = cli.main(["simulate", "--output", str(out), "--t-final", "0.2"])
    assert code == 0
    assert len(built) == 1
    assert (out / "diagram.dot").read_text() == stable_graphviz(built[0].diagram, 1)
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["complete"] is True and summary["num_followers"] == 4
    assert summary["t_final"] == pytest.approx(0.2)
    data = np.load(out / "trajectories.npz")
    K = data["t"].shape[0]
    for key in ("q", "v", "u", "tau", "tau_hat"):
        assert data[key].shape == (K, 4, 2)
    assert data["q_leader"].shape == (K, 2)
    with open(out / "events.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sum(summary["events_per_follower"])
    for i in range(4):
        times = [float(r["time"]) for r in rows if r["follower"] == str(i + 1)]
        assert len(times) == summary["events_per_follower"][i]
    for name in ("observer.png", "tracking.png", "triggers.png", "diagram.dot"):
        assert (out / name).stat().st_size > 0
    assert not list(out.glob(".*.tmp"))
    assert "checks" in summary and summary["checks"]["theorem2"]
    assert_only_program_files(out)  # the names mark_started cleans up in a reused folder


def test_zeno_run_exits_3_and_keeps_results(tmp_path):
    scen = tmp_path / "letter_as_written.yaml"
    scen.write_text("trigger: {min_interval: 0.0}\n")
    out = tmp_path / "zeno"
    code = cli.main(["simulate", str(scen), "--output", str(out), "--t-final", "0.5"])
    assert code == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False
    assert "Zeno detection" in summary["reason"]


def test_interrupted_run_is_marked_incomplete():
    def interrupt(t):
        if t >= 0.1:
            raise KeyboardInterrupt

    r = run(load_scenario(), t_final=1.0, progress=interrupt)
    assert not r.complete and r.stop_kind == "interrupted"
    assert 0.09 < r.t_reached < 0.2 and r.t[-1] <= r.t_reached + 1e-12


def test_check_exit_code_and_json(capsys):
    code = cli.main(["check", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 1  # Theorem 2's k1 bound fails for the letter's graph
    assert report["theorem2"]


def test_committed_diagram_export_is_fresh():
    committed = (ROOT / "diagrams" / "diagram.dot").read_text()
    current = stable_graphviz(build_diagram(load_scenario()).diagram, 1)
    assert committed == current, "diagrams/ is stale: run `drake-el diagram --output diagrams`"


def test_diagram_command(tmp_path):
    assert cli.main(["diagram", "--output", str(tmp_path)]) == 0
    text = (tmp_path / "diagram.dot").read_text()
    assert "follower1/controller" in text
    # A run's folder keeps the diagram of its own system.
    run_folder = tmp_path / "run"
    run_folder.mkdir()
    (run_folder / "summary.json").write_text('{"complete": true}')
    (run_folder / "diagram.dot").write_text("its own")
    assert cli.main(["diagram", "--output", str(run_folder)]) == 2
    assert (run_folder / "diagram.dot").read_text() == "its own"


def test_reproduce_short(tmp_path, capsys):
    out = tmp_path / "repro"
    code = cli.main(["reproduce", "--output", str(out), "--t-final", "0.1", "--jobs", "1"])
    assert code == 0
    report = (out / "report.md").read_text()
    assert "| claim of the letter | measured here | verdict |" in report
    # Every table row has exactly four cell borders (no stray | inside cells).
    rows = [line for line in report.splitlines() if line.startswith("| Fig.")]
    assert len(rows) == 3
    for line in rows:
        assert line.replace("\\|", "").count("|") == 4
    assert "Zeno detection" in report
    assert "**Short horizon:** 0.1 s, where the letter simulates 100 s: `--t-final`" in report
    assert "finitely many triggers in [0, 0.1 s]" in report
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is True
    assert set(summary["stop_kinds"]) == {"1", "2", "3"}
    # The probe of the trigger as written follows --t-final too.
    assert summary["zeno_probe"]["t_requested"] == 0.1
    assert "(the probe's 1 s shortened to the runs' horizon, 0.1 s)" in report
    for name in ("observer.png", "tracking.png", "triggers.png"):
        assert (out / name).stat().st_size > 0
    for order in (1, 2, 3):
        assert (out / f"order{order}" / "events.csv").is_file()
    assert_only_program_files(out)


def test_a_failure_while_writing_marks_the_folder_incomplete(tmp_path, monkeypatch, capsys):
    from drake_el import plots

    def broken(result):
        raise RuntimeError("figure backend exploded")

    monkeypatch.setattr(plots, "tracking_figure", broken)
    out = tmp_path / "broken"
    code = cli.main(["simulate", "--output", str(out), "--t-final", "0.05"])
    assert code == 4
    errors = [e for e in capsys.readouterr().err.splitlines() if not e.startswith("warning:")]
    assert errors == ["drake-el: internal error: RuntimeError: figure backend exploded"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and "figure backend exploded" in summary["reason"]
    assert not list(out.glob(".*.tmp"))


@pytest.mark.parametrize("alias", [False, True])
@pytest.mark.parametrize("gains", ["[20.0]", "[20.0, 100.0]"])
def test_reproduce_with_too_few_gains_is_bad_input(tmp_path, capsys, gains, alias):
    scen = tmp_path / "few.yaml"
    order = gains.count(",") + 1
    scen.write_text(f"observer: {{order: {order}, gains: {gains}}}\n")
    given = ["--scenario", str(scen)] if alias else [str(scen)]  # the alias, or positionally
    code = cli.main(["reproduce", *given, "--output", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith("drake-el: observer.gains:") and len(err.splitlines()) == 1
    assert f"needs at least 3, got {order}" in err  # the highest order's need
    assert not (tmp_path / "o").exists()  # refused before any file is written


def test_short_horizon_note_names_its_reason():
    import copy

    from drake_el.claims import _short_horizon_note

    class R:  # the fields the note reads
        def __init__(self, t_reached, complete, t_final, reason="finished"):
            self.t_reached, self.complete, self.reason = t_reached, complete, reason
            self.scenario = copy.deepcopy(load_scenario())
            self.scenario.t_final = t_final

    assert _short_horizon_note(R(100.0, True, 100.0)) == []
    assert "`--t-final` asked for it" in _short_horizon_note(R(0.3, True, 100.0))[1]
    assert "the scenario's t_final is 60 s" in _short_horizon_note(R(60.0, True, 60.0))[1]
    stopped = _short_horizon_note(R(2.0, False, 100.0, "Zeno detection: x"))[1]
    assert "the run stopped early (Zeno detection: x)" in stopped and "--t-final" not in stopped


# ------------------------------------------------------------ the parser itself

SCENARIO_COMMANDS = ("simulate", "reproduce", "compare", "diagram", "check")


def _commands_action():
    import argparse

    parser = cli.build_parser()
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return action


def subcommands() -> dict:
    """{name: subparser} of drake-el's commands."""
    return _commands_action().choices


def summaries() -> dict:
    """{name: the one-line help in drake-el -h's list of commands}."""
    return {a.dest: a.help for a in _commands_action()._choices_actions}


@pytest.mark.parametrize("command", SCENARIO_COMMANDS)
def test_every_command_takes_the_scenario_as_its_positional_argument(command):
    extra = [] if command == "check" else ["--output", "o"]
    args = cli.build_parser().parse_args([command, "mine.yaml", *extra])
    assert args.scenario == "mine.yaml"
    assert cli.build_parser().parse_args([command, *extra]).scenario is None
    assert "[SCENARIO.yaml]" in subcommands()[command].format_usage()


@pytest.mark.parametrize(
    "given, positional, alias",
    [
        (["mine.yaml"], "mine.yaml", None),
        (["--scenario", "mine.yaml"], None, "mine.yaml"),
        ([], None, None),
    ],
)
def test_reproduce_takes_the_scenario_positionally_or_by_its_alias(given, positional, alias):
    args = cli.build_parser().parse_args(["reproduce", *given, "--output", "o"])
    assert (args.scenario, args.scenario_alias) == (positional, alias)


@pytest.mark.parametrize("given", [["--scenario", "/nowhere.yaml"], ["/nowhere.yaml"]])
def test_reproduce_reads_the_scenario_either_way(given, tmp_path, capsys):
    code = cli.main(["reproduce", *given, "--output", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "no such scenario file" in err and "/nowhere.yaml" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "order", [["a.yaml", "--scenario", "b.yaml"], ["--scenario", "b.yaml", "a.yaml"]]
)
def test_reproduce_refuses_the_scenario_given_twice(order, tmp_path, capsys):
    code = cli.main(["reproduce", *order, "--output", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith("drake-el reproduce: argument ")
    assert "not allowed with argument" in err
    assert not (tmp_path / "o").exists()


def test_version_names_drake_el_and_drake_without_loading_pydrake():
    from importlib import metadata

    import drake_el

    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys\nfrom drake_el import cli\ntry:\n    cli.main(['--version'])\n"
            "except SystemExit as e:\n    print(e.code, 'pydrake' in sys.modules)",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = proc.stdout.splitlines()
    assert lines == [
        f"drake-el {drake_el.__version__} (drake {metadata.version('drake')})",
        "0 False",
    ]
    assert proc.stderr == ""


def test_version_from_the_shell():
    proc = drake_el("--version")
    assert proc.returncode == 0 and proc.stdout.startswith("drake-el 0.")
    assert "(drake 1." in proc.stdout


@pytest.mark.parametrize("name", sorted(subcommands()))
def test_each_command_says_what_it_does_and_writes_without_the_readme(name):
    sp = subcommands()[name]
    text = sp.format_help()
    assert "README" not in text
    # The one-line summary (the list of commands) is an imperative verb
    # phrase, as is the description's first sentence.
    summary = summaries()[name]
    first = summary.split()[0]
    assert first == first.lower() and not first.endswith("s"), summary
    assert sp.description.startswith(first.capitalize() + " "), sp.description
    # What it writes: files named in its description (check writes none).
    if name == "check":
        assert "writes no file" in sp.description
    else:
        assert "Writes " in sp.description or " writes " in sp.description
        assert re.search(r"\w+\.(md|json|dot|html|csv)", sp.description), sp.description
    assert "exit codes:" in text


def test_top_level_help_stands_without_the_readme():
    text = cli.build_parser().format_help()
    assert "README" not in text and "--version" in text and "exit codes:" in text
    for name in subcommands():
        assert name in text
