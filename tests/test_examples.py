"""Every example script runs briefly."""

import numpy as np
import pytest
from support import EXAMPLES, load_module


def load(name):
    return load_module(EXAMPLES / f"{name}.py")


def test_quickstart(capsys):
    assert load("quickstart").main(["--short"]) == 0
    assert "follower4" in capsys.readouterr().out


def test_trigger_study(tmp_path, capsys):
    assert load("trigger_study").main(["--short", "--output", str(tmp_path), "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    assert "Zeno detection" in out  # the letter as written piles up at once
    assert (tmp_path / "compare.md").is_file() and (tmp_path / "compare.png").is_file()


@pytest.mark.parametrize("script", sorted(p.stem for p in EXAMPLES.glob("*.py")))
def test_every_examples_help_states_its_whole_first_paragraph(script, capsys):
    module = load(script)
    with pytest.raises(SystemExit) as info:
        module.main(["--help"])
    assert info.value.code == 0
    first_paragraph = " ".join(module.__doc__.split("\n\n")[0].split())
    assert first_paragraph.endswith(".")  # a whole sentence, not a cut line
    assert first_paragraph in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize("script", sorted(p.stem for p in EXAMPLES.glob("*.py")))
@pytest.mark.parametrize(
    "flag, value, message",
    [
        ("--t-final", "0", "argument --t-final: must be a finite number > 0, got '0'"),
        ("--t-final", "nan", "argument --t-final: must be a finite number > 0, got 'nan'"),
        ("--t-final", "soon", "argument --t-final: expected a number, got 'soon'"),
    ],
)
def test_every_example_refuses_a_bad_t_final_before_running(
    script, flag, value, message, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)  # trigger_study writes results/trigger_study by default
    with pytest.raises(SystemExit) as info:
        load(script).main([flag, value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.splitlines()[-1].endswith(f"error: {message}")  # argparse: usage, then this
    assert list(tmp_path.iterdir()) == []  # no results folder


def test_trigger_study_refuses_jobs_0(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        load("trigger_study").main(["--short", "--output", str(tmp_path / "out"), "--jobs", "0"])
    assert info.value.code == 2
    assert (
        capsys.readouterr()
        .err.splitlines()[-1]
        .endswith("error: argument --jobs: must be >= 1, got 0")
    )
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("script", sorted(p.stem for p in EXAMPLES.glob("*.py")))
def test_every_example_has_main_and_short_flag(script):
    text = (EXAMPLES / f"{script}.py").read_text()
    assert "def main(" in text and "--short" in text


def test_custom_trigger(capsys):
    module = load("custom_trigger")
    assert module.main(["--short"]) == 0
    out = capsys.readouterr().out
    assert "eq. (10): finished" in out and "floor 0.2: finished" in out
    # A floor above a e^(-ct) from t = 0 changes the events (0.2 only binds
    # after t = 3.2 s, beyond --short's 0.2 s).
    assert module.main(["--short", "--floor", "5"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if "events [" in line]
    events = [line.split("events ")[1].split("]")[0] for line in rows]
    assert len(events) == 2 and events[0] != events[1]


def test_custom_trigger_law_is_eq10_with_a_floored_decay():
    from drake_el import laws

    module = load("custom_trigger")
    p = laws.TriggerParameters(gain=18.0, kappa=0.1, k1=0.9, k2=1.2, sigma=0.3, a=1.0, c=0.5)
    rng = np.random.default_rng(3)
    held, current, s = rng.normal(size=10), rng.normal(size=10), rng.normal(size=2)
    eq10 = laws.trigger_function(held, current, s, 1.0, p)
    # floor below a e^(-ct) = e^-0.5: eq. (10) itself
    np.testing.assert_allclose(module.floored_trigger_law(0.1)(held, current, s, 1.0, p), eq10)
    # floor above it: the threshold's decaying part is the floor
    law = module.floored_trigger_law(0.9)
    np.testing.assert_allclose(law(held, current, s, 1.0, p), eq10 + np.exp(-0.5) - 0.9)
    assert law.__qualname__ == "floored_trigger_law(floor=0.9)"
    with pytest.raises(ValueError, match="floor: must be a finite number >= 0"):
        module.floored_trigger_law(-1.0)


def test_custom_robot(capsys):
    assert load("custom_robot").main(["--short"]) == 0
    out = capsys.readouterr().out
    assert "robot: point_masses; k_m in [0.1716, 5.828]" in out and "follower4" in out


def _yaml_kind(path):
    """'scenario' or 'study': which loader takes the file (exactly one must)."""
    from drake_el.scenario import ScenarioError, load_scenario
    from drake_el.study import load_study

    kinds = []
    for kind, loader in (("scenario", load_scenario), ("study", load_study)):
        try:
            loader(path)
        except ScenarioError:
            continue
        kinds.append(kind)
    assert len(kinds) == 1, f"{path.name}: taken by {kinds or 'neither loader'}"
    return kinds[0]


EXAMPLE_FILES = sorted(EXAMPLES.glob("*.yaml"))
SCENARIO_FILES = [p for p in EXAMPLE_FILES if _yaml_kind(p) == "scenario"]


def test_the_examples_folder_has_scenario_and_study_files():
    # The list below is the folder's: a new scenario file joins it by itself.
    assert {"letter.yaml", "dynamic.yaml"} <= {p.name for p in SCENARIO_FILES}
    assert len(SCENARIO_FILES) < len(EXAMPLE_FILES)  # the study files are left out


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.name)
def test_every_example_scenario_runs_briefly(path):
    """Each shipped scenario file loads, builds and simulates 0.05 s to the
    end, with finite states for every follower it declares."""
    from drake_el.scenario import load_scenario
    from drake_el.simulate import run

    scenario = load_scenario(path)
    result = run(scenario, t_final=0.05)
    assert result.complete and result.stop_kind == "finished", result.reason
    assert result.t_reached == pytest.approx(0.05) and result.t[-1] == pytest.approx(0.05)
    n = scenario.num_followers
    assert result.q.shape[1:] == (n, scenario.num_joints) and len(result.events) == n
    assert np.isfinite(result.q).all() and np.isfinite(result.u).all()
    if scenario.trigger.mode == "continuous":
        assert all(len(e) == 0 for e in result.events)  # nothing is held
    else:
        assert all(np.all((e > 0) & (e <= 0.05)) for e in result.events)
