"""Every verdict of the theory report can fail: ``failed_conditions``
decides by typed fields (not by message text) and fails closed, and each
family of conditions has an input that makes it fail."""

import copy

import pytest

from drake_el import theory
from drake_el.scenario import replace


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


# ------------------------------------------- every verdict of `check`

CHAIN_HEAVY = ([[0, 0], [10, 0]], [1, 0])  # R = WH + H^T W indefinite


def _with(report: dict, **sections) -> dict:
    out = copy.deepcopy(report)
    out.update(copy.deepcopy(sections))
    return out


def _gain_set(K: float) -> dict:
    """Theorem 1's entry for the order-1 HODO of gain K I (A = -K I)."""
    s = theory.theorem1_gain_set([[[K, 0.0], [0.0, K]]])
    return {"gain_sets": [dict(s, followers=[1, 2, 3, 4], zoh_period=None)]}


def _disagree(report: dict) -> dict:
    out = copy.deepcopy(report)
    out["property2"]["followers"][0]["k_c_agree"] = False
    return out


def _measured(report: dict, mins) -> dict:
    return theory.add_run_measurements(report, mins, [3] * 4, 1.0)


# (family, holding report, failing report, text of the failure in
# format_report, line of failed_conditions or None where the verdict is
# not a sufficient condition of the letter)
FAMILIES = {
    "assumption1": (
        lambda r: r,
        lambda r: _with(r, **_graph_report(*SINGULAR)),
        "FAILS: the leader cannot reach follower(s) 2, 3.",
        "Assumption 1: the leader cannot reach follower(s) 2, 3",
    ),
    "lemma1-singular": (
        lambda r: r,
        lambda r: _with(r, **_graph_report(*SINGULAR)),
        "Lemma 1: Lemma 1: H = L + B is singular",
        "Lemma 1: H = L + B is singular",
    ),
    "lemma1-R": (
        lambda r: r,
        lambda r: _with(r, **_graph_report(*CHAIN_HEAVY)),
        "(R NOT positive definite)",
        "Lemma 1: R = WH + H^T W is not positive definite",
    ),
    "property2": (
        lambda r: r,
        _disagree,
        "search and closed form DISAGREE",
        None,
    ),
    "assumption2": (
        lambda r: _with(
            r,
            assumption2=dict(
                r["assumption2"],
                external_holds=True,
                holds=True,
                failing_followers=[],
                model_error_failing_followers=[],
            ),
        ),
        lambda r: r,
        "FAILS for the external disturbances of follower(s) 1, 2, 3, 4",
        "Assumption 2: d^m tau*_i/dt^m (m = 3) is a persistent sinusoid",
    ),
    "theorem1-hurwitz": (
        lambda r: _with(r, theorem1=_gain_set(1.0)),
        lambda r: _with(r, theorem1=_gain_set(-1.0)),
        "A_i is NOT Hurwitz",
        "Theorem 1: A_i is not Hurwitz (max Re eigenvalue 1) for follower(s) 1, 2, 3, 4",
    ),
    "theorem1-Q-identity": (
        lambda r: _with(r, theorem1=_gain_set(1.0)),
        lambda r: r,
        "lambda_max(P)^2 = -11.99 (fails)",
        None,  # scale-dependent: Q = alpha I meets it (the text says so)
    ),
    "theorem2-k2": (
        lambda r: r,
        lambda r: _with(r, theorem2=theory.theorem2_bounds(2.0, 1.0, 0.3, 1.0, 1.0, 0.1, 9.0, 1.0)),
        "k2 = 1 vs varphi02 + kappa phi02 = 1.1: FAILS",
        "Theorem 2: k2 = 1 <= 1.1 = varphi02 + kappa phi02",
    ),
    "theorem2-k1": (
        lambda r: _with(r, theorem2=theory.theorem2_bounds(2.0, 1.0, 0.3, 1.0, 1.0, 0.1, 9.0, 2.0)),
        lambda r: r,
        "k1 = 0.9 vs (2 sigma + ||WH||^2) / lambda_min(R) = 7.714: FAILS",
        "Theorem 2: k1 = 0.9 <= 7.714",
    ),
    "theorem3-measured": (
        lambda r: _measured(r, [0.1] * 4),
        lambda r: _measured(r, [0.0, 0.1, 0.1, 0.1]),
        "Not Zeno-free in this run: follower(s) 1 had a zero inter-event time.",
        None,  # a run's measure, not a sufficient condition
    ),
}


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_every_verdict_of_check_can_fail(letter_report, family):
    holding, failing, text, line = FAMILIES[family]
    good, bad = holding(letter_report), failing(letter_report)
    assert text not in theory.format_report(good)
    assert text in theory.format_report(bad)
    if line is not None:
        assert not any(x.startswith(line) for x in theory.failed_conditions(good))
        assert any(x.startswith(line) for x in theory.failed_conditions(bad))
        assert f"  - {line}" in theory.format_report(bad)


@pytest.mark.parametrize(
    "changes, text",
    [
        ({"trigger.c": 0.0}, "c = 0 (outside 0 < c < 1)"),
        ({"controller.switching": "sign"}, "the usual argument does NOT apply (sign switching)"),
    ],
)
def test_trigger_and_theorem3_verdicts_can_fail(letter, changes, text):
    holding = replace(letter, **{"trigger.c": 0.5, "controller.switching": "saturation"})
    assert text not in theory.format_report(theory.theory_report(holding))
    assert text in theory.format_report(theory.theory_report(replace(holding, **changes)))


def test_the_summary_line_of_check_follows_the_failures(letter_report):
    holding = _with(
        letter_report,
        assumption2=dict(
            letter_report["assumption2"],
            external_holds=True,
            holds=True,
            failing_followers=[],
            model_error_failing_followers=[],
        ),
        theorem2=theory.theorem2_bounds(2.0, 1.0, 0.3, 1.0, 1.0, 0.1, 9.0, 2.0),
    )
    assert theory.failed_conditions(holding) == []
    assert "All sufficient conditions that can be judged hold." in theory.format_report(holding)
    assert "Sufficient conditions that fail:" in theory.format_report(letter_report)
