"""A run folder runs again: its scenario.yaml loads back to an equal
scenario (every shipped example, and scenarios hypothesis generates, model
files included), and `drake-el simulate RUN_DIR/scenario.yaml` gives the
same events and trajectories, bit for bit; compare, reproduce and a study
that keeps figures run a team of robots from model files."""

import json
from pathlib import Path

import numpy as np
import pytest

from drake_el.results import SCENARIO_FILE, read_run
from drake_el.scenario import (
    ArmParameters,
    FollowerConfig,
    RobotFile,
    Scenario,
    ScenarioError,
    dump_scenario,
    load_scenario,
    replace,
    scenario_document,
)

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
ACROBOT = "package://drake/examples/acrobot/Acrobot.urdf"
TWO_LINK = str(EXAMPLES / "models" / "two_link.urdf")
# The shipped scenario files (the others are study files: they have a base).
SCENARIO_EXAMPLES = sorted(
    p.name for p in EXAMPLES.glob("*.yaml") if "base:" not in p.read_text(encoding="utf-8")
)


def test_the_shipped_scenario_examples_are_found():
    assert {"letter.yaml", "acrobot_team.yaml", "three_link.yaml"} <= set(SCENARIO_EXAMPLES)
    assert "sigma_study.yaml" not in SCENARIO_EXAMPLES


@pytest.mark.parametrize("name", SCENARIO_EXAMPLES)
def test_every_shipped_example_loads_back_from_its_dump(name, tmp_path):
    scenario = load_scenario(EXAMPLES / name)
    path = tmp_path / "sub" / SCENARIO_FILE
    path.parent.mkdir()
    text = dump_scenario(scenario, path)
    assert path.read_text(encoding="utf-8") == text
    again = load_scenario(path)  # from another folder: its paths are absolute
    assert again == scenario
    assert dump_scenario(again) == text


def test_a_model_file_arm_is_written_without_masses_and_lengths():
    scenario = load_scenario(EXAMPLES / "acrobot_team.yaml")
    document = scenario_document(scenario)
    for follower in document["followers"]:
        for which in ("nominal", "actual"):
            assert set(follower[which]) == {"gravity", "robot"}
    rods = scenario_document(load_scenario())["followers"][0]["nominal"]
    assert set(rods) == {"masses", "lengths", "gravity"}  # no robot: null is left out


def test_an_invalid_scenario_is_not_dumped():
    bad = load_scenario()
    bad.t_final = -1.0
    with pytest.raises(ScenarioError, match="t_final"):
        dump_scenario(bad)


# ------------------------------------------------- hypothesis: the round trip

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@st.composite
def arms(draw, robot_file):
    """An actual and a nominal arm: rods, or the same model file twice."""
    gravity = draw(st.floats(0.0, 20.0))
    if robot_file is None:
        masses = draw(st.lists(st.floats(0.1, 10.0), min_size=2, max_size=2))
        lengths = draw(st.lists(st.floats(0.1, 3.0), min_size=2, max_size=2))
        nominal = ArmParameters(masses=masses, lengths=lengths, gravity=gravity)
        actual = ArmParameters(
            masses=draw(st.lists(st.floats(0.1, 10.0), min_size=2, max_size=2)),
            lengths=list(lengths),
            gravity=gravity,
        )
        return nominal, actual
    actuate = "all" if robot_file == ACROBOT else draw(st.sampled_from(["all", "as_in_file"]))
    nominal = ArmParameters(gravity=gravity, robot=RobotFile(file=robot_file, actuate=actuate))
    scale = draw(st.floats(0.5, 2.0))
    actual = ArmParameters(
        gravity=gravity, robot=RobotFile(file=robot_file, actuate=actuate, mass_scale=scale)
    )
    return nominal, actual


@st.composite
def scenarios(draw):
    n = draw(st.integers(1, 4))
    followers = []
    for _ in range(n):
        nominal, actual = draw(arms(draw(st.sampled_from([None, ACROBOT, TWO_LINK]))))
        joint = st.lists(
            st.builds(
                dict,
                amplitude=st.floats(-2.0, 2.0),
                frequency=st.floats(0.0, 5.0),
                phase=st.floats(-7.0, 7.0),
            ),
            max_size=2,
        )
        followers.append(
            FollowerConfig(
                nominal=nominal,
                actual=actual,
                q0=draw(st.lists(st.floats(-3.0, 3.0), min_size=2, max_size=2)),
                v0=draw(st.lists(st.floats(-3.0, 3.0), min_size=2, max_size=2)),
                disturbance=[[], []],
            )
        )
        from drake_el.scenario import Sinusoid

        followers[-1].disturbance = [[Sinusoid(**term) for term in draw(joint)] for _ in range(2)]
    # A chain that the leader pins at its head: Assumption 1 holds.
    adjacency = [[1.0 if j == i - 1 else 0.0 for j in range(n)] for i in range(n)]
    pinning = [1.0] + [0.0] * (n - 1)
    base = Scenario()
    changes = {
        "t_final": draw(st.floats(0.01, 1000.0)),
        "followers": followers,
        "graph.adjacency": adjacency,
        "graph.pinning": pinning,
        "controller.kappa": draw(st.floats(0.01, 10.0)),
        "controller.switching": draw(st.sampled_from(["sign", "saturation"])),
        "trigger.mode": (
            mode := draw(st.sampled_from(["witness", "periodic", "continuous", "dynamic"]))
        ),
        "trigger.sigma": draw(st.floats(0.01, 0.99)),
        "simulation.integration_scheme": draw(st.sampled_from(["runge_kutta3", "runge_kutta5"])),
        "simulation.log_period": draw(st.floats(1e-3, 0.1)),
        "leader.phase": draw(st.lists(st.floats(-7.0, 7.0), min_size=2, max_size=2)),
    }
    if mode != "continuous":  # the keys of the modes with events
        changes["trigger.min_interval"] = draw(st.floats(0.0, 0.01))
    if mode == "dynamic":
        changes["trigger.rate"] = draw(st.lists(st.floats(0.1, 5.0), min_size=1, max_size=1))
    return replace(base, **changes)


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(scenarios())
def test_generated_scenarios_load_back_equal_from_their_dump(scenario):
    text = dump_scenario(scenario)
    again = load_scenario(data=text, folder="/nonexistent-folder")  # the paths are absolute
    assert again == scenario
    assert dump_scenario(again) == text


# ------------------------------------------------------------ run it again


def assert_same_run(first: Path, second: Path) -> None:
    """The same events (byte for byte) and the same trajectories (bit for bit)."""
    assert (first / "events.csv").read_bytes() == (second / "events.csv").read_bytes()
    with np.load(first / "trajectories.npz") as a, np.load(second / "trajectories.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for key in a.files:
            assert np.array_equal(a[key], b[key]), key
            assert a[key].size > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["letter.yaml", "acrobot_team.yaml"])
def test_simulate_scenario_yaml_of_a_run_folder_runs_it_again(name, tmp_path, run_cli):
    first, second = tmp_path / "first", tmp_path / "second"
    code, _, err = run_cli(
        "simulate", EXAMPLES / name, "--output", first, "--t-final", 0.2, "--no-figures"
    )
    assert code == 0, err
    code, out, err = run_cli("replay", first)  # a folder of every robot replays
    assert code == 0 and out[0] == f"wrote {first / 'replay.html'}", err
    if name == "acrobot_team.yaml":
        assert out[1:] == [
            f"replay: followers 1, 2, 3, 4: drawn from the visual geometry of {ACROBOT}"
        ]
    recorded = load_scenario(first / SCENARIO_FILE)
    assert recorded == replace(load_scenario(EXAMPLES / name), t_final=0.2)  # --t-final kept
    assert read_run(first).scenario == recorded
    code, _, err = run_cli("simulate", first / SCENARIO_FILE, "--output", second, "--no-figures")
    assert code == 0, err
    assert_same_run(first, second)
    assert json.loads((second / "summary.json").read_text())["t_requested"] == 0.2


@pytest.mark.slow
def test_a_study_case_folder_runs_again(tmp_path, run_cli):
    study = tmp_path / "study.yaml"
    study.write_text(
        f"base: {EXAMPLES / 'letter.yaml'}\nt_final: 0.15\n"
        "random:\n  samples: 1\n  seed: 3\n  draws:\n"
        "    followers[*].q0: {distribution: normal, mean: 0.0, std: 0.2, apply: offset}\n"
        "keep: {trajectories: true, events: true}\n"
    )
    code, _, err = run_cli("study", study, "--output", tmp_path / "s", "--jobs", 1)
    assert code == 0, err
    (case,) = (tmp_path / "s" / "cases").iterdir()
    drawn = load_scenario(case / SCENARIO_FILE)
    assert drawn.t_final == 0.15 and drawn.followers[0].q0 != load_scenario().followers[0].q0
    code, _, err = run_cli(
        "simulate", case / SCENARIO_FILE, "--output", tmp_path / "again", "--no-figures"
    )
    assert code == 0, err
    assert_same_run(case, tmp_path / "again")


# ------------------------------------------- every command with every robot


@pytest.mark.slow
def test_compare_reproduce_and_a_study_with_figures_run_the_acrobot_team(
    tmp_path, run_cli, dask_client
):
    """Two of compare's variants and reproduce's order 1 (its probe of the
    trigger as written stalls within 2000 steps: the costly part), from
    Python on the shared cluster; the study through the command line."""
    from drake_el.compare import VARIANTS, compare
    from drake_el.reproduce import reproduce

    team = load_scenario(EXAMPLES / "acrobot_team.yaml")
    variants = [v for v in VARIANTS if v.key in ("periodic", "regularized")]
    data = compare(
        tmp_path / "c", team, t_final=0.05, variants=variants, figure=True, client=dask_client
    )
    assert data["complete"] and (tmp_path / "c" / "compare.png").is_file()
    for v in variants:
        folder = tmp_path / "c" / "variants" / v.key
        assert (folder / "replay.html").is_file()
        assert load_scenario(folder / SCENARIO_FILE).t_final == 0.05

    data = reproduce(tmp_path / "r", base=team, t_final=0.05, orders=(1,), client=dask_client)
    assert "claims" in data and (tmp_path / "r" / "report.md").is_file()
    folder = tmp_path / "r" / "order1"
    assert (folder / "replay.html").is_file()
    assert load_scenario(folder / SCENARIO_FILE).observer.order == 1

    study = tmp_path / "study.yaml"
    study.write_text(
        f"base: {EXAMPLES / 'acrobot_team.yaml'}\nt_final: 0.05\n"
        "grid: {trigger.mode: [periodic]}\n"
        "keep: {trajectories: true, events: true, figures: true}\n"
    )
    code, out, err = run_cli("study", study, "--output", tmp_path / "s", "--jobs", 1)
    assert code == 0, err
    (case,) = (tmp_path / "s" / "cases").iterdir()
    summary = json.loads((case / "summary.json").read_text())
    assert {"scenario.yaml", "replay.html", "tracking.png"} <= set(summary["files"])
    assert summary["replay"] == [
        f"replay: followers 1, 2, 3, 4: drawn from the visual geometry of {ACROBOT}"
    ]
