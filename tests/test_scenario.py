"""Scenario loading and validation: every bad value gets a one-line error
that names its key."""

from pathlib import Path

import pytest

from drake_el.scenario import Scenario, ScenarioError, load_scenario, replace

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_letter_yaml_equals_the_defaults():
    assert load_scenario(EXAMPLES / "letter.yaml") == Scenario()


@pytest.mark.parametrize("name", ["letter", "saturation", "periodic", "ring8"])
def test_shipped_scenarios_load(name):
    load_scenario(EXAMPLES / f"{name}.yaml")


@pytest.mark.parametrize(
    "yaml_text, key",
    [
        ("t_final: -1", "t_final"),
        ("t_final: .nan", "t_final"),
        ("t_final: abc", "t_final"),
        ("bogus_key: 1", "bogus_key"),
        ("trigger: {sigma: 1.5}", "trigger.sigma"),
        ("trigger: {sigma: 0.0}", "trigger.sigma"),
        ("trigger: {c: 1.0}", "trigger.c"),
        ("trigger: {a: 0}", "trigger.a"),
        ("trigger: {mode: sometimes}", "trigger.mode"),
        ("trigger: {min_interval: -0.001}", "trigger.min_interval"),
        ("trigger: {period: 0}", "trigger.period"),
        ("controller: {k1: -1}", "controller.k1"),
        ("controller: {kappa: .inf}", "controller.kappa"),
        ("controller: {switching: tanh}", "controller.switching"),
        ("observer: {order: 2, gains: [20.0]}", "observer.gains"),
        ("observer: {order: 0}", "observer.order"),
        ("observer: {order: 3, gains: [20.0, 100.0, -50.0]}", "Hurwitz"),
        ("observer: {period: -1}", "observer.period"),
        ("simulation: {accuracy: 0}", "simulation.accuracy"),
        ("simulation: {integrator: euler}", "simulation.integrator"),
        ("leader: {amplitude: [1.0]}", "leader.frequency"),
        ("graph: {pinning: [1, 0, 1]}", "graph"),
        ("graph: {pinning: [0, 0, 0, 0]}", "cannot reach follower(s) 1, 2, 3, 4"),
        ("graph: {adjacency: [[0, 1], [1, 0]]}", "graph.adjacency"),
        (
            "graph: {adjacency: [[1, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]}",
            "self-loop",
        ),
        (
            "graph: {adjacency: [[0, 0, 0, -1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]}",
            "negative weight",
        ),
        ("followers: [{q0: [1.0]}]", "graph.adjacency"),
        (
            "graph: {adjacency: [[0]], pinning: [1]}\nfollowers: [{q0: [1.0]}]",
            "followers[0].q0",
        ),
        (
            "graph: {adjacency: [[0]], pinning: [1]}\nfollowers: [{actual: {masses: [0, 1]}}]",
            "followers[0].actual.masses",
        ),
    ],
)
def test_bad_values_name_their_key(yaml_text, key):
    with pytest.raises(ScenarioError) as info:
        load_scenario(data=yaml_text)
    message = str(info.value)
    assert key in message
    assert "\n" not in message


@pytest.mark.parametrize(
    "text, expected",
    [
        ("1e-7", 1e-7),  # a string for PyYAML (YAML 1.1), a number for Drake
        ("1E-7", 1e-7),
        ("+2.5e-6", 2.5e-6),
        (".5e-6", 5e-7),
        ("1.0e-7", 1e-7),
        ("0.001", 1e-3),
    ],
)
def test_exponent_floats_load_as_numbers(text, expected):
    s = load_scenario(data=f"simulation: {{accuracy: {text}}}")
    assert s.simulation.accuracy == expected


@pytest.mark.parametrize("text", ["'1e-7'", "1e", "e-7", "1e-7x"])
def test_number_lookalikes_are_refused(text):
    with pytest.raises(ScenarioError, match="simulation.accuracy: expected a number"):
        load_scenario(data=f"simulation: {{accuracy: {text}}}")


def test_missing_file():
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario("/nonexistent/scenario.yaml")


def test_replace_refuses_unknown_keys():
    with pytest.raises(ScenarioError, match="trigger.bogus"):
        replace(Scenario(), **{"trigger.bogus": 1})


def test_gain_matrices_override_scalars():
    s = load_scenario(
        data="observer: {order: 2, gain_matrices: [[[20, 0], [0, 10]], [[100, 0], [0, 25]]]}"
    )
    from drake_el.scenario import observer_gains

    K = observer_gains(s)
    assert K[0][1, 1] == 10 and K[1][1, 1] == 25
