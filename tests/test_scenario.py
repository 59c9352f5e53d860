"""Scenario loading and validation: every bad value gets a one-line error
that names its key."""

import json
import os
import re
import threading
from pathlib import Path

import numpy as np
import pytest

from drake_el.scenario import (
    ContinuousTrigger,
    FollowerConfig,
    PeriodicTrigger,
    Scenario,
    ScenarioError,
    load_scenario,
    replace,
    trigger_config,
)

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_letter_yaml_equals_the_defaults():
    assert load_scenario(EXAMPLES / "letter.yaml") == Scenario()


def test_letter_yaml_spells_out_every_key():
    """README: examples/letter.yaml spells out every default."""
    import dataclasses
    import typing

    import yaml

    def missing(tp, raw, key):
        if dataclasses.is_dataclass(tp):
            for f in dataclasses.fields(tp):
                sub = f"{key}.{f.name}" if key else f.name
                if f.name not in raw:
                    yield sub
                else:
                    yield from missing(f.type, raw[f.name], sub)
        elif typing.get_origin(tp) is list:
            for i, v in enumerate(raw):
                yield from missing(typing.get_args(tp)[0], v, f"{key}[{i}]")

    raw = yaml.safe_load((EXAMPLES / "letter.yaml").read_text())
    assert list(missing(Scenario, raw, "")) == []


STUDY_FILES = {"sigma_study.yaml", "robustness.yaml", "network_study.yaml"}


@pytest.mark.parametrize(
    "name", sorted(p.name for p in EXAMPLES.glob("*.yaml") if p.name not in STUDY_FILES)
)
def test_shipped_scenarios_load_with_every_value_they_write(name):
    import yaml

    from drake_el.scenario import to_dict

    def leaves(doc, path=()):
        if isinstance(doc, dict):
            for key, value in doc.items():
                yield from leaves(value, (*path, key))
        elif isinstance(doc, list) and doc and isinstance(doc[0], (dict, list)):
            for i, value in enumerate(doc):
                yield from leaves(value, (*path, i))
        else:
            yield path, doc

    written = list(leaves(yaml.safe_load((EXAMPLES / name).read_text()) or {}))
    assert written, name  # every shipped scenario sets something
    loaded = to_dict(load_scenario(EXAMPLES / name))
    for path, value in written:
        got = loaded
        for step in path:
            got = got[step]
        assert got == value, (name, path)


def test_the_shipped_study_files_load():
    from drake_el.study import load_study

    assert {p.name for p in EXAMPLES.glob("*.yaml")} >= STUDY_FILES
    for name in STUDY_FILES:
        load_study(EXAMPLES / name)


def test_the_dynamic_example_runs_the_dynamic_rule():
    from drake_el.simulate import run

    scenario = load_scenario(EXAMPLES / "dynamic.yaml")
    assert scenario.trigger.mode == "dynamic" and scenario.controller.switching == "saturation"
    result = run(scenario, t_final=0.05)
    assert result.complete and result.eta is not None and result.eta.shape[1] == 4
    assert all(len(e) > 0 for e in result.events)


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
        ("observer: {order: 11}", "observer.order: expected an integer in [1, 10], got 11"),
        (
            "observer: {order: " + "1" * 400 + "}",
            "observer.order: expected an integer in [1, 10], got an integer of 400 digits",
        ),
        ("observer: {order: 3, gains: [20.0, 100.0, -50.0]}", "Hurwitz"),
        ("observer: {period: -1}", "observer.period"),
        ("simulation: {accuracy: 0}", "simulation.accuracy"),
        ("simulation: {integration_scheme: euler}", "simulation.integration_scheme: 'euler'"),
        (
            "simulation: {integrator: runge_kutta3}",
            "simulation.integrator: renamed simulation.integration_scheme",
        ),
        ("simulation: {max_step: 0.001}", "simulation.max_step: renamed simulation.max_step_size"),
        ("simulation: {use_error_control: 1}", "simulation.use_error_control: expected true or"),
        (
            "trigger: {mode: continuous, period: 0.002}",
            "trigger.period: not a key of trigger.mode continuous (its keys: mode, sigma, a, c)",
        ),
        (
            "trigger: {mode: periodic, rate: [1.0]}",
            "trigger.rate: not a key of trigger.mode periodic",
        ),
        ("trigger: {mode: often}", "trigger.mode: 'often' is not one of witness, periodic"),
        ("leader: {amplitude: [1.0]}", "leader.frequency: expected 1 values, got 2"),
        (
            "leader: {amplitude: [1, 1, 1, 1, 1, 1, 1, 1]}",
            "leader.amplitude: expected 1 to 7 joints",
        ),
        ("leader: {amplitude: []}", "leader.amplitude: expected 1 to 7 joints, got 0"),
        (
            "observer: {order: 1, gains: [2500]}",
            "observer.gains: the zero-order-hold HODO (forward Euler of eq. (5) every 0.001 s) "
            "is unstable with these gains: spectral radius of I + T A_i = 1.5 >= 1",
        ),
        ("leader: {amplitude: [1.0, 1.0, 1.0]}", "leader.frequency: expected 3 values, got 2"),
        (
            "leader: {amplitude: [1, 1, 1], frequency: [1, 1, 1], phase: [0, 0, 0], "
            "offset: [0, 0, 0]}",
            "followers[0].nominal.masses: expected 3 values (one per joint: leader.amplitude has 3",
        ),
        (
            "followers: [{nominal: {masses: [1, 1, 1], lengths: [1, 1, 1]}}]\n"
            "graph: {adjacency: [[0]], pinning: [1]}",
            "followers[0].nominal.masses: expected 2 values (one per joint: leader.amplitude has 2",
        ),
        (
            "followers: [{actual: {masses: [1, 1, 1], lengths: [1, 1, 1]}}]\n"
            "graph: {adjacency: [[0]], pinning: [1]}",
            "followers[0].actual.masses: expected 2 values",
        ),
        (
            "followers: [{q0: [0, 0, 0]}]\ngraph: {adjacency: [[0]], pinning: [1]}",
            "followers[0].q0: expected 2 values (one per joint: leader.amplitude has 2), got 3",
        ),
        (
            "graph: {adjacency: [[0, 0, 1], [1, 0, 0], [0, 1, 0]], pinning: [1, 0, 0]}",
            "graph.adjacency: expected 4 rows (one per follower: the scenario has 4; a followers "
            "list sets their number), got 3",
        ),
        ("leader: {frequency: [1.0]}", "leader.frequency: expected 2 values"),
        ("trigger: {zeno_events: 1000000000000}", "trigger.zeno_events"),
        ("trigger: {period: 1.0e-12}", "trigger.period"),
        ("observer: {period: 1.0e-300}", "observer.period: 1e-300 is neither 0 nor >= 1e-05"),
        ("simulation: {log_period: 1.0e-9}", "simulation.log_period"),
        ("graph: {pinning: [1.0e-300, 0, 1, 0]}", "graph.pinning[0]: weight 1e-300"),
        (
            "graph: {adjacency: [[0, 0, 0, 1.0e+308], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]}",
            "graph.adjacency[0][3]",
        ),
        (
            "followers: [{nominal: {lengths: [1.0e-200, 1.0e-200]}}]\n"
            "graph: {adjacency: [[0]], pinning: [1]}",
            "followers[0].nominal.lengths[0]",
        ),
        (
            "followers: [{nominal: {masses: [1.0e+300, 1.0e+300]}}]\n"
            "graph: {adjacency: [[0]], pinning: [1]}",
            "followers[0].nominal.masses[0]",
        ),
        (
            "followers: [{actual: {gravity: -9.81}}]\ngraph: {adjacency: [[0]], pinning: [1]}",
            "followers[0].actual.gravity",
        ),
        ("t_final: 0.1\nt_final: 0.2", "duplicate key 't_final'"),
        ("trigger: {a: 1.0, a: 2.0}", "duplicate key 'a'"),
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


@pytest.mark.parametrize("text", ["1_0.5", "1_000.0", "1:30.5"])
def test_floats_yaml_1_2_does_not_read_as_numbers_are_refused(text):
    with pytest.raises(ScenarioError, match="^t_final: expected a number, got "):
        load_scenario(data=f"t_final: {text}")


@pytest.mark.parametrize(
    "text", ["010", "-010", "0017", "1:30", "0b11", "1_000", "0x1_0", "-0x1F", "+0x1F"]
)
def test_integers_yaml_1_1_and_1_2_read_differently_are_refused(text):
    """PyYAML, and so Drake's loader, reads 010 as 8 and 1:30 as 90 (YAML
    1.1); YAML 1.2 reads 010 as 10 and 1:30 as a string."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(data=f"t_final: {text}")
    assert str(info.value) == (
        f"<yaml>: line 1, column 10: {text!r} is an integer that YAML 1.1 and 1.2 read "
        "differently (a leading 0, base 60, 0b, a signed 0x or '_'); write it in plain decimal"
    )


@pytest.mark.parametrize(
    "text, expected",
    [("10", 10.0), ("0x1A", 26.0), ("+12", 12.0), ("07", 7.0), ("007", 7.0), ("+05", 5.0)],
)
def test_integers_both_yaml_versions_read_alike_load(text, expected):
    assert load_scenario(data=f"t_final: {text}").t_final == expected


@pytest.mark.parametrize(
    "text, column", [("? [1, 2]: 1", 3), ("trigger: {? {a: 1}: 2}", 13), ("[1, 2]: 3", 1)]
)
def test_a_list_or_mapping_as_a_key_is_refused(text, column):
    """(PyYAML builds it; the duplicate-key check raised TypeError: unhashable.)"""
    with pytest.raises(ScenarioError) as info:
        load_scenario(data=text)
    assert str(info.value) == (
        f"<yaml>: line 1, column {column}: a list or mapping as a key; keys are names"
    )


def test_aliases_are_refused_before_they_expand():
    """Nested aliases expand a few hundred bytes to millions of values (the
    loader took 46 s and 373 MB on a 1.2 KB file)."""
    k = 100
    s = "[&s {amplitude: 1.0}" + ", *s" * (k - 1) + "]"
    j = "[&j " + s + ", *j" * (k - 1) + "]"
    text = "followers: [&f {disturbance: " + j + "}" + ", *f" * (k - 1) + "]\n"
    with pytest.raises(
        ScenarioError,
        match=r"^<yaml>: line 1, column \d+: an alias \(\*s\) is not accepted; write the values out$",
    ):
        load_scenario(data=text)


@pytest.mark.parametrize(
    "text", ["t_final: " + "[" * 1000 + "]" * 1000, "a: " + "{a: " * 5000 + "1" + "}" * 5000]
)
def test_nesting_too_deep_for_python_is_refused(text):
    with pytest.raises(
        ScenarioError, match="^<yaml>: not a scenario: its lists or mappings nest too deeply$"
    ):
        load_scenario(data=text)


@pytest.mark.parametrize(
    "yaml_text, message",
    [
        (
            "leader: {frequency: [1.0e+100, 1.0]}",
            "leader.frequency[0]: 1e+100 is outside the allowed range [-10000, 10000]",
        ),
        (
            "leader: {amplitude: [1.0, 1.0e+155]}",
            "leader.amplitude[1]: 1e+155 is outside the allowed range [-1e+06, 1e+06]",
        ),
        (
            "leader: {offset: [-2.0e+6, 0.0]}",
            "leader.offset[0]: -2000000.0 is outside the allowed range [-1e+06, 1e+06]",
        ),
        (
            "followers: [{disturbance: [[{amplitude: 1, frequency: 1.0e+110}], []]}, {}, {}, {}]",
            "followers[0].disturbance[0][0].frequency: 1e+110 is outside the allowed range "
            "[-10000, 10000]",
        ),
        (
            "followers: [{}, {disturbance: [[], [{amplitude: -1.0e+7}]]}, {}, {}]",
            "followers[1].disturbance[1][0].amplitude: -10000000.0 is outside the allowed range "
            "[-1e+06, 1e+06]",
        ),
    ],
)
def test_sinusoids_beyond_what_the_theory_report_can_bound_are_refused(yaml_text, message):
    """(They overflowed in the theory report: an internal error, exit 4.)"""
    with pytest.raises(ScenarioError) as info:
        load_scenario(data=yaml_text)
    assert str(info.value) == message


def test_sinusoids_at_their_bounds_load_and_are_reported():
    from drake_el import theory

    s = load_scenario(
        data="leader: {amplitude: [1.0e+6, -1.0e+6], frequency: [1.0e+4, -1.0e+4], "
        "offset: [1.0e+6, 0.0]}\n"
        "followers: [{disturbance: [[{amplitude: 1.0e+6, frequency: 1.0e+4}], []]}, {}, {}, {}]"
    )
    rep = theory.theory_report(s)
    json.dumps(rep, allow_nan=False)
    assert "Assumption 4" in theory.format_report(rep)


@pytest.mark.parametrize(
    "yaml_text, start",
    [
        (
            "t_final: [" + ", ".join(["1.0"] * 20_000) + "]",
            "t_final: expected a number, got [1.0, ",
        ),
        ("trigger: {mode: " + "x" * 100_000 + "}", "trigger.mode: 'xxx"),
        ("leader: {amplitude: " + "z" * 5000 + "}", "leader.amplitude: expected a list, got 'zzz"),
        ("y" * 500 + ": 1", "'yyy"),
    ],
)
def test_a_long_value_is_shortened_in_its_message(yaml_text, start):
    with pytest.raises(ScenarioError) as info:
        load_scenario(data=yaml_text)
    message = str(info.value)
    assert message.startswith(start) and "..." in message
    assert len(message) < 250, message


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="^/nonexistent/scenario.yaml: no such scenario file$"):
        load_scenario("/nonexistent/scenario.yaml")
    (tmp_path / "dangling.yaml").symlink_to(tmp_path / "missing.yaml")
    with pytest.raises(ScenarioError, match="dangling.yaml: no such scenario file$"):
        load_scenario(tmp_path / "dangling.yaml")


def test_a_fifo_is_read_like_a_file(tmp_path):
    # bash's <(echo "t_final: 1") and /dev/stdin are not regular files.
    fifo = tmp_path / "scenario.fifo"
    os.mkfifo(fifo)
    writer = threading.Thread(target=fifo.write_text, args=("t_final: 1\n",), daemon=True)
    writer.start()
    assert load_scenario(fifo).t_final == 1.0
    writer.join(timeout=5)


def test_dev_null_is_the_letter():
    assert load_scenario("/dev/null") == Scenario()


def test_replace_refuses_unknown_keys():
    with pytest.raises(ScenarioError, match="trigger.bogus"):
        replace(Scenario(), **{"trigger.bogus": 1})


def test_a_change_of_trigger_mode_keeps_the_shared_keys_and_refuses_the_others():
    s = replace(Scenario(), **{"trigger.sigma": 0.2, "trigger.min_interval": 0.0})
    periodic = replace(s, **{"trigger.period": 0.002, "trigger.mode": "periodic"})
    assert isinstance(periodic.trigger, PeriodicTrigger) and periodic.trigger.mode == "periodic"
    assert (periodic.trigger.sigma, periodic.trigger.min_interval) == (0.2, 0.0)
    assert periodic.trigger.period == 0.002  # the mode applies first
    continuous = replace(periodic, **{"trigger.mode": "continuous"})
    assert continuous.trigger == ContinuousTrigger(sigma=0.2)
    with pytest.raises(ScenarioError, match="trigger.period: not a key of trigger.mode continuous"):
        replace(continuous, **{"trigger.period": 0.002})
    with pytest.raises(ScenarioError, match="trigger.mode: 'often' is not one of witness"):
        replace(s, **{"trigger.mode": "often"})
    with pytest.raises(ScenarioError, match="trigger.rate: not a key of trigger.mode witness"):
        trigger_config("witness", rate=[2.0])


def test_replace_takes_indexed_keys_and_the_older_simulation_spellings():
    s = replace(Scenario(), **{"followers[2].q0[1]": 0.5, "followers[*].v0[0]": 0.0})
    assert s.followers[2].q0 == [-1.1, 0.5] and [f.v0[0] for f in s.followers] == [0.0] * 4
    older = replace(
        Scenario(), **{"simulation.integrator": "runge_kutta5", "simulation.max_step": 0.01}
    )
    assert (older.simulation.integration_scheme, older.simulation.max_step_size) == (
        "runge_kutta5",
        0.01,
    )


def test_gain_matrices_override_scalars():
    s = load_scenario(
        data="observer: {order: 2, gain_matrices: [[[20, 0], [0, 10]], [[100, 0], [0, 25]]]}"
    )
    from drake_el.scenario import observer_gains

    K = observer_gains(s)
    assert K[0][1, 1] == 10 and K[1][1, 1] == 25


@pytest.mark.parametrize("text", ["", "# only a comment\n", "\n\n"])
def test_an_empty_scenario_is_the_letter(text, tmp_path):
    assert load_scenario(data=text) == Scenario()
    path = tmp_path / "empty.yaml"
    path.write_text(text)
    assert load_scenario(path) == Scenario()


def test_unreadable_scenario_files(tmp_path):
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xff\xfe\x00garbage\x80")
    with pytest.raises(ScenarioError, match="binary.yaml: not a text \\(UTF-8\\) file"):
        load_scenario(binary)
    with pytest.raises(ScenarioError, match="is a directory"):
        load_scenario(tmp_path)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"filename": 123}, "scenario: expected a file name"),
        ({"data": 123}, "data: expected YAML text"),
        ({"filename": "x.yaml", "data": "t_final: 1"}, "not both"),
    ],
)
def test_load_scenario_checks_its_arguments(kwargs, fragment):
    with pytest.raises(ScenarioError, match=fragment):
        load_scenario(**kwargs)


@pytest.mark.parametrize(
    "changes, fragment",
    [
        ({"nonexistent.x": 1}, "nonexistent.x: no such scenario key"),
        ({"followers.0.q0": [0, 0]}, "followers.0.q0: no such scenario key"),
        ({"graph": None}, "graph: expected a GraphConfig, got None"),
        ({"controller": None}, "controller: expected a ControllerConfig"),
        ({"followers": "abcd"}, "followers: expected a list"),
        ({"followers": [None] * 4}, "followers[0]: expected a FollowerConfig"),
        ({"observer.gain_matrices": [[[20, 0], [0, 20]], 5, 5]}, "observer.gain_matrices[1]"),
        (
            {"followers": [FollowerConfig(disturbance=[[1.0], [2.0]])] * 4},
            "followers[0].disturbance[0][0]: expected a Sinusoid",
        ),
        ({"t_final": "abc"}, "t_final: expected a number"),
        ({"t_final": True}, "t_final: expected a number"),
    ],
)
def test_replace_refuses_bad_values_with_their_key(changes, fragment):
    with pytest.raises(ScenarioError, match=re.escape(fragment)):
        replace(Scenario(), **changes)


HUGE = 10**400  # beyond a float: math.isfinite raises OverflowError on it
HUGE_MESSAGE = "must be finite, got an integer of 401 digits (too large for a float)"


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"t_final": HUGE}, f"t_final: {HUGE_MESSAGE}"),
        ({"t_final": -HUGE}, f"t_final: {HUGE_MESSAGE}"),
        ({"controller.k1": HUGE}, f"controller.k1: {HUGE_MESSAGE}"),
        ({"graph.pinning": [HUGE, 0, 1, 0]}, f"graph.pinning[0]: {HUGE_MESSAGE}"),
        ({"leader.offset": [0, HUGE]}, f"leader.offset[1]: {HUGE_MESSAGE}"),
        (
            {"trigger.zeno_events": HUGE},
            "trigger.zeno_events: an integer of 401 digits is outside the allowed range [2, 10000]",
        ),
        ({"followers": HUGE}, "followers: expected a list, got an integer of 401 digits"),
    ],
)
def test_replace_refuses_huge_integers_with_their_key(changes, message):
    with pytest.raises(ScenarioError, match=f"^{re.escape(message)}$"):
        replace(Scenario(), **changes)


@pytest.mark.parametrize(
    "template, message",
    [
        ("t_final: {n}", f"t_final: {HUGE_MESSAGE}"),
        ("t_final: -{n}", f"t_final: {HUGE_MESSAGE}"),
        ("controller: {{k1: {n}}}", f"controller.k1: {HUGE_MESSAGE}"),
        ("graph: {{pinning: [{n}, 0, 1, 0]}}", f"graph.pinning[0]: {HUGE_MESSAGE}"),
        (
            "trigger: {{zeno_events: {n}}}",
            "trigger.zeno_events: an integer of 401 digits is outside the allowed range [2, 10000]",
        ),
        # Beyond Python's int/str conversion limit (4300 digits) PyYAML cannot
        # build the integer at all.
        ("t_final: {n}" + "0" * 5000, "t_final: too large, got an integer of 5401 digits"),
        (
            "trigger: {{zeno_events: {n}" + "0" * 5000 + "}}",
            "trigger.zeno_events: too large, got an integer of 5401 digits",
        ),
    ],
)
def test_yaml_refuses_huge_integers_with_their_key(template, message, tmp_path):
    text = template.format(n=HUGE)
    with pytest.raises(ScenarioError, match=f"^{re.escape(message)}$"):
        load_scenario(data=text)
    path = tmp_path / "huge.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=f"^{re.escape(message)}$"):
        load_scenario(path)


def test_replace_takes_numpy_values_and_tuples():
    s = replace(
        Scenario(),
        **{
            "leader.amplitude": np.array([1.0, 2.0]),
            "leader.offset": (0.5, 0.5),
            "t_final": np.float32(0.5),
            "observer.order": np.int64(2),
            "observer.gains": np.array([20.0, 100.0]),
        },
    )
    assert s.leader.amplitude == [1.0, 2.0] and type(s.leader.amplitude[0]) is float
    assert s.leader.offset == [0.5, 0.5]
    assert s.t_final == 0.5 and type(s.t_final) is float
    assert s.observer.order == 2 and type(s.observer.order) is int


THREE_LINK_FOLLOWER = (
    "leader: {amplitude: [1, 1, 1], frequency: [1, 1, 1], phase: [0, 0, 0], offset: [0, 0, 0]}\n"
    "graph: {adjacency: [[0]], pinning: [1]}\n"
    "followers:\n"
    "  - nominal: {masses: [1, 1, 1], lengths: [1, 1, 1]}\n"
    "    actual: {masses: [1, 1, 1], lengths: [1, 1, 1]}\n"
    "    q0: [0, 0, 0]\n"
    "    v0: [0, 0, 0]\n"
)


def test_a_disturbance_left_out_is_none_on_every_joint():
    scenario = load_scenario(data=THREE_LINK_FOLLOWER)
    assert scenario.followers[0].disturbance == [[], [], []]


@pytest.mark.parametrize("written", ["[[], []]", "[[]]", "[[], [], [], []]"])
def test_a_disturbance_written_out_must_have_one_list_per_joint(written):
    with pytest.raises(
        ScenarioError, match=re.escape("followers[0].disturbance: expected one list")
    ):
        load_scenario(data=THREE_LINK_FOLLOWER + f"    disturbance: {written}\n")


@pytest.mark.parametrize(
    "text, message",
    [
        (
            "trigger: {sigma: [0.3}",
            "<yaml>: not valid YAML: line 1, column 22: expected ',' or ']', but got '}' "
            "(while parsing a flow sequence)",
        ),
        (
            "a: 1\n  b: 2",
            "<yaml>: not valid YAML: line 2, column 4: mapping values are not allowed here",
        ),
    ],
)
def test_a_yaml_syntax_error_is_one_line_with_its_position(text, message):
    with pytest.raises(ScenarioError) as info:
        load_scenario(data=text)
    assert str(info.value) == message


def test_replace_shares_nothing_with_the_values_it_is_given():
    """A followers list passed to replace was shared: changing the result's
    follower changed the caller's scenario."""
    letter = load_scenario()
    s = replace(
        letter,
        **{"followers": letter.followers[:1], "graph.adjacency": [[0.0]], "graph.pinning": [1.0]},
    )
    s.followers[0].nominal.masses[0] = 2.0
    s.followers[0].q0 = [0.0, 0.0]
    assert letter == load_scenario()


@pytest.mark.parametrize(
    "text, message",
    [
        (
            "observer: {order: 1}",
            "observer.gains: expected exactly 1 value (observer.order = 1: one K_ij per order), "
            "got 3; a change of observer.order needs its gains too",
        ),
        (
            "observer: {order: 2, gains: [20.0]}",
            "observer.gains: expected exactly 2 values (observer.order = 2: one K_ij per order), "
            "got 1; a change of observer.order needs its gains too",
        ),
        (
            "observer: {order: 2, gain_matrices: [[[20, 0], [0, 20]]]}",
            "observer.gain_matrices: expected exactly 2 matrices (one per order, "
            "observer.order = 2), got 1; a change of observer.order needs its gain matrices too",
        ),
    ],
)
def test_observer_gains_need_exactly_order_values(text, message):
    """docs/scenario.md said "at least m" gains; validation wants exactly m."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(data=text)
    assert str(info.value) == message
    docs = (EXAMPLES.parent / "docs" / "scenario.md").read_text()
    assert "exactly m (`observer.order`) of them" in docs and "at least m" not in docs


def test_an_order_with_its_gains_is_accepted():
    s = load_scenario(data="observer: {order: 1, gains: [20.0]}")
    assert s.observer.order == 1 and s.observer.gains == [20.0]


def test_max_steps_per_second_left_out_or_null_is_derived():
    """None (the default) means "derived from the scenario"; a number is
    checked as before."""
    assert Scenario().simulation.max_steps_per_second is None
    assert load_scenario(data="simulation: {max_steps_per_second: null}") == Scenario()
    s = load_scenario(data="simulation: {max_steps_per_second: 2e5}")
    assert s.simulation.max_steps_per_second == 2e5
    with pytest.raises(ScenarioError, match=r"^simulation\.max_steps_per_second: 0\.5 is outside"):
        load_scenario(data="simulation: {max_steps_per_second: 0.5}")


# ------------------------------------------------- one validation per command


@pytest.fixture
def checks_run(monkeypatch):
    """How many times validate()'s checks ran (their results memo emptied)."""
    import drake_el.scenario as scenario_module

    monkeypatch.setattr(scenario_module, "_PASSED", {})
    calls = []
    real = scenario_module._check_scenario

    def counted(s):
        calls.append(s)
        return real(s)

    monkeypatch.setattr(scenario_module, "_check_scenario", counted)
    return calls


def test_a_simulate_command_checks_its_scenario_once(checks_run, tmp_path, capsys):
    from drake_el.cli import main

    assert main(["simulate", "--output", str(tmp_path / "r"), "--t-final", "0.01"]) == 0
    assert len(checks_run) == 1


def test_a_scenario_changed_after_it_passed_is_checked_again(checks_run):
    from drake_el.scenario import validate

    s = load_scenario()
    validate(s)
    validate(s)
    assert len(checks_run) == 1
    s.trigger.sigma = -1.0  # changed in place: no longer the scenario that passed
    with pytest.raises(ScenarioError, match="^trigger.sigma: "):
        validate(s)
    assert len(checks_run) == 2
    with pytest.raises(ScenarioError, match="^trigger.sigma: "):
        validate(s)  # a refusal is not remembered


def test_a_model_file_edited_on_disk_is_checked_again(checks_run, tmp_path):
    import shutil

    from drake_el.scenario import validate

    urdf = tmp_path / "arm.urdf"
    shutil.copy(
        Path(__file__).resolve().parent.parent / "examples" / "models" / "two_link.urdf", urdf
    )
    robot = {"file": str(urdf)}
    s = load_scenario(
        data=f"followers: [{{nominal: {{robot: {json.dumps(robot)}}}, "
        f"actual: {{robot: {json.dumps(robot)}}}}}]\n"
        "graph: {adjacency: [[0]], pinning: [1]}\n"
    )
    assert len(checks_run) == 1
    validate(s)
    assert len(checks_run) == 1
    urdf.write_text(urdf.read_text() + "\n")
    os.utime(urdf, ns=(0, 10**18))
    validate(s)
    assert len(checks_run) == 2
