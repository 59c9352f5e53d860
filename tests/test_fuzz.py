"""Property-based fuzzing (hypothesis) of every input a user gives:
scenario documents, study files, command-line flags, ``replace`` and the
LeafSystem constructors. Each input is either taken (and then runs) or
refused with a one-line ScenarioError / ValueError naming what is wrong;
never another exception, a traceback, an exit code 4 or a crash.

The CI sample is fixed and derandomized (FUZZ_EXAMPLES per target, 100 by
default); ``python benchmarks/fuzz.py`` runs many more with a printed seed.
"""

import copy
import dataclasses
import json
import os
import re
from collections import Counter

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from drake_el.scenario import (  # noqa: E402
    Scenario,
    ScenarioError,
    load_scenario,
    replace,
    to_dict,
)

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "100"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize="FUZZ_SEED" not in os.environ,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.function_scoped_fixture,
    ],
    database=None,
)
# What each target saw, by outcome (benchmarks/fuzz.py prints it).
OUTCOMES: dict[str, Counter] = {}


def record(target: str, outcome: str) -> None:
    OUTCOMES.setdefault(target, Counter())[outcome] += 1


LETTER = json.loads(json.dumps(to_dict(load_scenario())))


def paths(doc, prefix=()):
    """Every path (keys and indices) into a plain document."""
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += paths(v, (*prefix, i))
    return out


LETTER_PATHS = paths(LETTER)

# An integer of 5,000 digits, written into the YAML text (Python refuses
# to convert it to a string itself).
HUGE_INT = "__huge_int__"


def _yaml(doc) -> str:
    try:
        text = yaml.safe_dump(doc, allow_unicode=True)
    except (yaml.YAMLError, OverflowError, ValueError):
        text = json.dumps(doc, default=str)
    return text.replace(HUGE_INT, "9" * 5000)


bad_values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 1e-320, 0.0, -0.0, 1e400, HUGE_INT]),
    st.text(max_size=12),
    st.sampled_from(["sign", "witness", "\u00e9\u6f22", "1e-7", "010", "1_000", ".nan"]),
    st.lists(st.floats(allow_nan=True), max_size=6),
    st.lists(st.integers(-3, 3), min_size=0, max_size=3).map(lambda v: [v, v]),
    st.dictionaries(st.text(max_size=6), st.integers(), max_size=3),
    st.just([0.5] * 3000),
    st.just([]),
)


def _set(doc, path, value):
    obj = doc
    for step in path[:-1]:
        obj = obj[step]
    obj[path[-1]] = value


def _delete(doc, path):
    obj = doc
    for step in path[:-1]:
        obj = obj[step]
    del obj[path[-1]]


@st.composite
def scenario_documents(draw):
    """YAML text: the letter's scenario mutated at up to three keys (a
    wrong value, a key removed, an unknown key), or its text damaged."""
    doc = copy.deepcopy(LETTER)
    for _ in range(draw(st.integers(0, 3))):  # 0: the letter itself, damaged or not
        path = draw(st.sampled_from(LETTER_PATHS))
        kind = draw(st.sampled_from(["value", "value", "delete", "extra"]))
        try:
            if kind == "value":
                _set(doc, path, draw(bad_values))
            elif kind == "delete":
                _delete(doc, path)
            else:
                parent = doc
                for step in path[:-1]:
                    parent = parent[step]
                if isinstance(parent, dict):
                    parent[draw(st.text(min_size=1, max_size=8))] = draw(bad_values)
        except (KeyError, IndexError, TypeError):
            pass  # an earlier mutation changed the shape there
    text = _yaml(doc)
    damage = draw(st.sampled_from(["none", "none", "none", "tab", "cut", "dup", "garbage"]))
    if damage == "tab":
        k = draw(st.integers(0, len(text)))
        text = text[:k] + "\t" + text[k:]
    elif damage == "cut":
        text = text[: draw(st.integers(0, len(text)))]
    elif damage == "dup":
        lines = text.splitlines(keepends=True)
        k = draw(st.integers(0, max(0, len(lines) - 1)))
        text = "".join(lines[: k + 1] + lines[k:])
    elif damage == "garbage":
        k = draw(st.integers(0, len(text)))
        text = (
            text[:k]
            + draw(st.sampled_from(["{", "]", ": :", "*a", "&a [1]", "? [1]\n"]))
            + text[k:]
        )
    return text


# Where a scenario refusal says it is: the YAML text, the document as a
# whole, or a key path from one of the scenario's top-level keys (an
# unknown key names itself and lists the allowed ones).
SCENARIO_KEYS = tuple(f.name for f in dataclasses.fields(Scenario))


def names_where(message: str) -> bool:
    if message.startswith(("<yaml>: ", "scenario: ")) or ": unknown key (allowed: " in message:
        return True
    head = message.split(":", 1)[0]
    return re.fullmatch(rf"({'|'.join(SCENARIO_KEYS)})([.\[].*)?", head) is not None


def assert_one_line(error: BaseException) -> None:
    message = str(error)
    assert message and "\n" not in message and "Traceback" not in message, message
    assert len(message) < 2000, message[:200]


@FUZZ
@given(text=scenario_documents())
def test_a_scenario_document_loads_and_runs_or_is_refused_in_one_line(text):
    from drake_el.simulate import run
    from drake_el.theory import format_report, theory_report

    try:
        scenario = load_scenario(data=text)
    except ScenarioError as e:
        assert_one_line(e)
        assert names_where(str(e)), str(e)
        record("scenario", "refused")
        return
    if scenario.num_joints > 3 or scenario.num_followers > 8:
        record("scenario", "loaded")  # the searches of long arms take seconds
        return
    format_report(theory_report(scenario))
    result = run(scenario, t_final=0.002)
    if result.complete:
        assert result.stop_kind == "finished", result.reason
        assert result.t_reached == pytest.approx(0.002) and result.t[-1] == pytest.approx(0.002)
    else:  # a clean stop, with its reason in one line
        assert result.stop_kind in ("zeno", "divergence", "stalled", "error"), result.stop_kind
        assert result.reason and "\n" not in result.reason, result.reason
        assert 0.0 <= result.t_reached <= 0.002 + 1e-12, result.t_reached
    for times in result.events:  # every event inside the simulated interval
        assert all(0.0 < t <= result.t_reached + 1e-12 for t in times), times
    record("scenario", "ran" if result.complete else f"stopped:{result.stop_kind}")


keys = st.sampled_from(
    [
        "trigger.sigma",
        "trigger.mode",
        "followers[*].actual.masses",
        "followers[0].q0",
        "controller.k1",
        "observer.gains",
        "graph.pinning",
        "t_final",
        "nope.key",
        "followers[9].q0",
        "followers[*].disturbance[*][*].phase",
        "trigger",
        "leader.amplitude[0]",
        "[*]",
        "a..b",
        "",
    ]
)


@st.composite
def study_documents(draw):
    doc = {"base": {"trigger": {"mode": "periodic"}}, "t_final": 0.002}
    if draw(st.booleans()):
        values = st.one_of(
            bad_values, st.floats(0.05, 0.95), st.sampled_from(["sign", "saturation"])
        )
        doc["grid"] = {draw(keys): draw(st.lists(values, max_size=3))}
    if draw(st.booleans()):
        dist = draw(
            st.fixed_dictionaries(
                {},
                optional={
                    "distribution": st.sampled_from(["uniform", "normal", "beta", 3]),
                    "low": bad_values,
                    "high": bad_values,
                    "mean": bad_values,
                    "std": bad_values,
                    "apply": st.sampled_from(["value", "relative", "offset", "x"]),
                },
            )
        )
        doc["random"] = {
            "samples": draw(st.one_of(st.integers(-2, 3), bad_values)),
            "seed": draw(st.one_of(st.integers(-1, 10), bad_values)),
            "draws": {draw(keys): dist},
        }
    if draw(st.booleans()):
        doc[draw(st.sampled_from(["keep", "consensus_tolerance", "t_final", "extra"]))] = draw(
            bad_values
        )
    return _yaml(doc)


@FUZZ
@given(text=study_documents())
def test_a_study_file_gives_its_cases_or_is_refused_in_one_line(text):
    from drake_el.study import load_study, study_cases

    try:
        cases = study_cases(load_study(data=text))
    except ScenarioError as e:
        assert_one_line(e)
        record("study", "refused")
        return
    assert cases and len({c.case_id for c in cases}) == len(cases)
    record("study", f"cases:{min(len(cases), 10)}")


flag_values = st.one_of(
    st.sampled_from(["0", "-1", "1e-3", "nan", "inf", "1e400", "", "x", "\u00e9", "3", "0.001"]),
    st.text(max_size=5),
)


@FUZZ
@given(
    command=st.sampled_from(["check", "diagram", "simulate", "study", "replay", "bogus"]),
    flags=st.lists(
        st.tuples(
            st.sampled_from(
                [
                    "--t-final",
                    "--max-depth",
                    "--jobs",
                    "--json",
                    "--no-figures",
                    "--scheduler",
                    "--output",
                    "--meshcat",
                    "-x",
                ]
            ),
            flag_values,
        ),
        max_size=3,
    ),
)
def test_command_line_flags_run_or_exit_2_in_one_line(command, flags, tmp_path_factory, capsys):
    from drake_el import cli

    out = tmp_path_factory.mktemp("cli")
    argv = [command]
    for flag, value in flags:
        if flag == "--output":
            value = str(out / (value.replace("/", "_").replace("\x00", "") or "o"))
        argv += [flag] if flag in ("--json", "--no-figures", "--meshcat") else [flag, value]
    if command == "simulate":
        argv += ["--t-final", "0.002", "--output", str(out / "sim"), "--no-figures"]
    if command == "study":
        argv += ["missing-study.yaml"]
    if command == "replay":
        argv += [str(out / "no-run")]
    code = cli.main(argv)
    err = [
        e
        for e in capsys.readouterr().err.splitlines()
        if not e.startswith(("warning:", "drake-el: Property"))
    ]
    assert code in (0, 1, 2, 3), (argv, code, err)
    if code == 2:
        assert len(err) == 1 and "Traceback" not in err[0], (argv, err)
    record("cli", f"exit {code}")


# Sorted: a set's order follows the string hashes, which change from one
# process to the next, and the derandomized sample must not.
replace_keys = st.sampled_from(
    sorted(
        p
        for p in {".".join(str(s) for s in path if isinstance(s, str)) for path in LETTER_PATHS}
        if p
    )
    + ["nope", "trigger.nope", "followers.actual"]
)


@FUZZ
@given(key=replace_keys, value=bad_values)
def test_replace_returns_a_valid_scenario_or_refuses_in_one_line(key, value, letter):
    try:
        s = replace(letter, **{key: value})
    except ScenarioError as e:
        assert_one_line(e)
        record("replace", "refused")
        return
    # valid: its document loads back as the same scenario
    assert load_scenario(data=_yaml(to_dict(s))) == s
    record("replace", "taken")


def test_the_mutations_reach_both_outcomes():
    """The generators reach both sides: of a fixed sample of their inputs,
    some are taken and some refused (a generator that only makes garbage
    would test the parser alone). It draws its own sample (loading only, no
    run), whatever other tests ran before."""
    seen = {"scenario": Counter(), "replace": Counter()}
    letter = load_scenario()

    @settings(FUZZ, max_examples=60)
    @given(text=scenario_documents(), key=replace_keys, value=bad_values)
    def classify(text, key, value):
        for target, attempt in (
            ("scenario", lambda: load_scenario(data=text)),
            ("replace", lambda: replace(letter, **{key: value})),
        ):
            try:
                attempt()
            except ScenarioError:
                seen[target]["refused"] += 1
            else:
                seen[target]["taken"] += 1

    classify()
    for target, outcomes in seen.items():
        assert outcomes["refused"] > 0 and outcomes["taken"] > 0, (target, dict(outcomes))


@FUZZ
@given(
    which=st.sampled_from(["observer", "controller", "leader", "disturbance", "graph_mux"]),
    argument=st.sampled_from(["first", "second", "third"]),
    value=bad_values,
)
def test_leaf_system_constructors_refuse_bad_arguments_in_one_line(which, argument, value, letter):
    from drake_el.arms import nominal_model
    from drake_el.graph import CommunicationGraph
    from drake_el.scenario import observer_gains
    from drake_el.systems.controller import make_controller
    from drake_el.systems.graph_mux import GraphMux
    from drake_el.systems.observer import make_observer
    from drake_el.systems.sources import ExternalDisturbance, LeaderTrajectory

    model = nominal_model(letter.followers[0].nominal)
    graph = CommunicationGraph(letter.graph.adjacency, letter.graph.pinning)
    makers = {
        "observer": (
            make_observer,
            dict(model=model, gains=observer_gains(letter), period=0.001),
        ),
        "controller": (
            make_controller,
            dict(
                model=model, controller=letter.controller, trigger=letter.trigger, trigger_gain=18.0
            ),
        ),
        "leader": (LeaderTrajectory, dict(config=letter.leader)),
        "disturbance": (ExternalDisturbance, dict(terms=letter.followers[0].disturbance)),
        "graph_mux": (GraphMux, dict(graph=graph, n=2)),
    }
    cls, kwargs = makers[which]
    names = list(kwargs)
    name = names[min(["first", "second", "third"].index(argument), len(names) - 1)]
    kwargs = {**kwargs, name: value}
    try:
        cls(**kwargs)
    except (ValueError, TypeError) as e:  # ScenarioError is a ValueError
        assert_one_line(e)
        assert isinstance(e, ValueError), f"{which}({name}=...): {type(e).__name__}: {e}"
        record("systems", "refused")
        return
    record("systems", "taken")


folder_names = st.one_of(
    st.sampled_from(
        [
            "summary.json",
            "events.csv",
            "trajectories.npz",
            "replay.html",
            "report.md",
            "notes.txt",
            "summary.json.bak",
            ".summary.json.x.tmp",
            "order1",
            "order12",
            "variants",
            "cases",
            "study.json",
            "runs.csv",
            "my data",
            "\u00e9t\u00e9.png",
            ".hidden",
        ]
    ),
    st.text(alphabet="abcdefghij.-_0123456789", min_size=1, max_size=10),
)


@st.composite
def folder_contents(draw):
    """Relative paths of files and folders a user may have put in a results
    folder, some with the names drake_el writes, some inside its run
    subfolders (order<m>/, variants/<key>/), some symbolic links."""
    entries = []
    for _ in range(draw(st.integers(1, 12))):
        depth = draw(st.sampled_from([(), ("order1",), ("variants", "letter"), ("misc",)]))
        kind = draw(st.sampled_from(["file", "file", "folder", "link"]))
        entries.append(((*depth, draw(folder_names)), kind))
    return entries


@FUZZ
@given(entries=folder_contents())
def test_starting_a_run_removes_only_files_drake_el_writes(entries, tmp_path_factory):
    """mark_started cleans a reused folder: whatever else it holds (files of
    other names, folders of our files' names, links, hidden files) stays."""
    from drake_el.results import (
        ONE_RUN,
        PROGRAM_FILES,
        RUN_SUBFOLDER,
        check_output_folder,
        mark_started,
    )

    out = tmp_path_factory.mktemp("folder")
    outside = tmp_path_factory.mktemp("outside") / "target.txt"
    outside.write_text("not ours")
    made = {}
    for parts, kind in entries:
        path = out.joinpath(*parts)
        if (
            path.exists()
            or path.is_symlink()
            or any(p.is_file() or p.is_symlink() for p in [*path.parents][: len(parts) - 1])
        ):
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        if kind == "folder":
            path.mkdir()
        elif kind == "link":
            path.symlink_to(outside)
        else:
            path.write_text("a user's")
        made[path] = kind
    try:  # as every command does: the folder checked, then started
        check_output_folder(out, ONE_RUN)
    except ScenarioError as e:
        assert_one_line(e)
        assert all(p.exists() or p.is_symlink() for p in made)  # refused: left as it was
        record("folders", "refused")
        return
    mark_started(out, "run")

    def ours(path):
        rel = path.relative_to(out)
        parent = rel.parent.as_posix()
        in_run_folder = parent == "." or RUN_SUBFOLDER.fullmatch(parent) is not None
        # drake_el's names, and its temporary files (.<name>.<random>.tmp,
        # left by a killed process)
        name = rel.name
        temporary = any(name.startswith(f".{p}.") and name.endswith(".tmp") for p in PROGRAM_FILES)
        return made[path] == "file" and in_run_folder and (name in PROGRAM_FILES or temporary)

    for path, kind in made.items():
        if ours(path) or (kind == "link" and path.name in PROGRAM_FILES):
            continue  # a file of ours (or a link where ours goes: removed, its target kept)
        assert path.exists() or path.is_symlink(), path
    assert outside.read_text() == "not ours"
    record("folders", "kept")
