"""Every verdict of the theory report can fail: ``failed_conditions``
decides by typed fields (not by message text) and fails closed, and each
family of conditions has an input that makes it fail."""

import copy

import pytest

from drake_el import theory
from drake_el.scenario import load_scenario, replace


@pytest.fixture(scope="module")
def letter():
    return load_scenario()


@pytest.fixture(scope="module")
def letter_report(letter):
    return theory.theory_report(letter)


# -------------------------------------------------------------- Lemma 1

# det H = 1, cond H = 9.9e12: nonsingular, but ill-conditioned.
ILL = ([[0, 0, 0, 1e6], [1e-6, 0, 0, 0], [0, 1e6, 0, 0], [0, 0, 1e-6, 0]], [1e-6, 0, 1e6, 0])
SINGULAR = ([[0, 0, 0], [0, 0, 1], [0, 1, 0]], [1, 0, 0])
# A negative weight: t = H^-1 1 = (-1, 1), so W = diag(-1, 1).
NEGATIVE_T = ([[0, -2], [0, 0]], [3, 1])


def _graph_report(adjacency, pinning) -> dict:
    return {
        "assumption1": theory.assumption1(adjacency, pinning),
        "lemma1": theory.lemma1_report(adjacency, pinning),
    }


@pytest.mark.parametrize(
    "graph, failure, line",
    [
        (ILL, "ill_conditioned", "Lemma 1: H = L + B is ill-conditioned"),
        (SINGULAR, "singular", "Lemma 1: H = L + B is singular"),
    ],
    ids=["ill-conditioned", "singular"],
)
def test_lemma1_failures_are_typed_not_read_from_the_note(graph, failure, line):
    report = _graph_report(*graph)
    assert report["lemma1"]["failure"] == failure
    report["lemma1"]["note"] = "(translated)"  # the verdict must not read the text
    assert any(x.startswith(line) for x in theory.failed_conditions(report))


def test_lemma1_W_not_positive_definite_is_reported():
    report = _graph_report(*NEGATIVE_T)
    lem = report["lemma1"]
    assert lem["failure"] is None and lem["H_nonsingular"] is True
    assert lem["T"] == pytest.approx([-1.0, 1.0])
    assert lem["W_positive_definite"] is False
    assert theory.failed_conditions(report) == ["Lemma 1: W is not positive definite"]


def test_a_sound_lemma1_has_no_failure(letter_report):
    assert letter_report["lemma1"]["failure"] is None
    assert letter_report["lemma1"]["W_positive_definite"] is True


# ------------------------------------------------------ failing closed


SECTIONS = ("assumption1", "lemma1", "assumption2", "theorem1", "theorem2", "trigger_parameters")


@pytest.mark.parametrize("section", SECTIONS)
def test_a_missing_section_of_a_full_report_is_not_judged_as_holding(letter_report, section):
    report = copy.deepcopy(letter_report)
    del report[section]
    failed = theory.failed_conditions(report)
    assert any("not judged" in x for x in failed), failed


@pytest.mark.parametrize(
    "section, key",
    [
        ("assumption1", "holds"),
        ("lemma1", "H_nonsingular"),
        ("lemma1", "failure"),
        ("lemma1", "W_positive_definite"),
        ("lemma1", "R_positive_definite"),
        ("assumption2", "external_holds"),
        ("assumption2", "model_error_failing_followers"),
        ("theorem1", "gain_sets"),
        ("theorem2", "k1"),
        ("theorem2", "k2"),
        ("trigger_parameters", "sigma"),
        ("trigger_parameters", "kappa"),
    ],
)
@pytest.mark.parametrize("how", ["missing", "malformed"])
def test_a_missing_or_malformed_entry_fails_closed(letter_report, section, key, how):
    report = copy.deepcopy(letter_report)
    if how == "missing":
        del report[section][key]
    else:
        report[section][key] = "yes"
    failed = theory.failed_conditions(report)
    assert any(x.startswith(_title(section)) and "not judged" in x for x in failed), failed


def _title(section: str) -> str:
    return {
        "assumption1": "Assumption 1",
        "lemma1": "Lemma 1",
        "assumption2": "Assumption 2",
        "theorem1": "Theorem 1",
        "theorem2": "Theorem 2",
        "trigger_parameters": "Trigger parameters",
    }[section]


@pytest.mark.parametrize("report", [None, [], "report", {}])
def test_no_report_at_all_is_not_judged_as_holding(report):
    assert theory.failed_conditions(report) == [
        "Theory report: missing or malformed, no condition judged"
    ]


def test_a_full_report_that_holds_lists_only_what_fails(letter):
    s = replace(letter, **{"graph.adjacency": [[0, 0, 0, 0]] * 4, "graph.pinning": [1] * 4})
    failed = theory.failed_conditions(theory.theory_report(s))
    assert not any("not judged" in x for x in failed), failed


def test_the_text_says_when_W_is_not_positive_definite(letter_report):
    report = copy.deepcopy(letter_report)
    report.update(_graph_report(*NEGATIVE_T))
    text = theory.format_report(report)
    assert "W = diag(1/t_i) is NOT positive definite" in text
    assert "  - Lemma 1: W is not positive definite" in text
