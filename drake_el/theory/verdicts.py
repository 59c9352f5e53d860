"""Which sufficient conditions of the letter fail in a theory report
(:func:`failed_conditions`), decided on the report's typed entries (flags,
numbers, :class:`drake_el.graph.Lemma1Failure`), never on its text, and
failing closed: an entry that is missing or malformed is "not judged",
never "holds"."""

from drake_el import graph
from drake_el.text import number
from drake_el.theory.common import follower_list


class _Unjudged(Exception):
    """An entry of the report that a verdict needs is missing or malformed."""


def _entry(section, key: str, *kinds: type):
    """``section[key]``, which must be an instance of ``kinds`` (a bool is
    not taken for a number); raises _Unjudged otherwise."""
    if not isinstance(section, dict) or key not in section:
        raise _Unjudged(key)
    value = section[key]
    if isinstance(value, bool) and bool not in kinds:
        raise _Unjudged(key)
    if not isinstance(value, kinds):
        raise _Unjudged(key)
    return value


def _flag(section, key: str) -> bool:
    return _entry(section, key, bool)


def _followers(section, key: str) -> list[int]:
    value = _entry(section, key, list)
    if not all(isinstance(i, int) and not isinstance(i, bool) for i in value):
        raise _Unjudged(key)
    return value


_NUMBER = (int, float)


def _assumption1_failures(a1) -> list[str]:
    if _flag(a1, "holds"):
        return []
    return [
        "Assumption 1: the leader cannot reach follower(s) "
        f"{follower_list(_followers(a1, 'unreachable_followers'))}"
    ]


def _lemma1_failures(lem) -> list[str]:
    failure = _entry(lem, "failure", str, type(None))
    nonsingular = _flag(lem, "H_nonsingular")
    if failure is not None:
        kind = graph.Lemma1Failure(failure)  # ValueError: not one of them
        if kind is graph.Lemma1Failure.ILL_CONDITIONED:
            cond = _entry(lem, "condition_number", *_NUMBER)
            return [
                f"Lemma 1: H = L + B is ill-conditioned (condition number {number(cond, 2)} "
                f"> {number(graph.MAX_CONDITION)})"
            ]
        if kind is graph.Lemma1Failure.T_HAS_ZERO_ENTRY:
            return ["Lemma 1: T = H^-1 1 has a zero entry (W = diag(1/t_i) is undefined)"]
        return ["Lemma 1: H = L + B is singular"]
    if not nonsingular:
        return ["Lemma 1: H = L + B is singular"]
    if not _flag(lem, "W_positive_definite"):
        return ["Lemma 1: W is not positive definite"]
    if not _flag(lem, "R_positive_definite"):
        return [
            "Lemma 1: R = WH + H^T W is not positive definite "
            f"(lambda_min(R) = {number(_entry(lem, 'lambda_min_R', *_NUMBER))})"
        ]
    return []


def _assumption2_failures(a2) -> list[str]:
    out = []
    failing = _followers(a2, "failing_followers")
    model = _followers(a2, "model_error_failing_followers")
    if not _flag(a2, "external_holds"):
        out.append(
            f"Assumption 2: d^m tau*_i/dt^m (m = {_entry(a2, 'order_m', int)}) is a persistent "
            f"sinusoid, not in L2, for follower(s) {follower_list(failing)}"
        )
    only_model = [i for i in model if i not in failing]
    if only_model:
        out.append(
            f"Assumption 2: the model error (actual != nominal) of follower(s) "
            f"{follower_list(only_model)} is persistent along the moving leader: its m-th "
            "derivative is not in L2"
        )
    return out


def _theorem1_failures(t1) -> list[str]:
    sets = _entry(t1, "gain_sets", list)
    if not sets:
        raise _Unjudged("gain_sets")
    out = []
    for s in sets:
        if not _flag(s, "hurwitz"):
            eig = _entry(s, "eigenvalues", list)
            out.append(
                f"Theorem 1: A_i is not Hurwitz (max Re eigenvalue "
                f"{number(max(e[0] for e in eig))}) for follower(s) "
                f"{follower_list(_followers(s, 'followers'))}"
            )
    return out


def _theorem2_failures(t2) -> list[str]:
    out = []
    k1 = _entry(t2, "k1", dict)
    k2 = _entry(t2, "k2", dict)
    if not _flag(k1, "holds"):
        bound = _entry(k1, "bound", *_NUMBER, type(None))
        if bound is None:
            out.append(
                "Theorem 2: no k1 satisfies k1 > (2 sigma + ||WH||^2)/lambda_min(R) "
                "since lambda_min(R) <= 0"
            )
        else:
            out.append(
                f"Theorem 2: k1 = {number(_entry(k1, 'value', *_NUMBER))} <= {number(bound)} = "
                "(2 sigma + ||WH||^2)/lambda_min(R)"
            )
    if not _flag(k2, "holds"):
        out.append(
            f"Theorem 2: k2 = {number(_entry(k2, 'value', *_NUMBER))} <= "
            f"{number(_entry(k2, 'bound', *_NUMBER))} = varphi02 + kappa phi02"
        )
    return out


def _trigger_failures(tp) -> list[str]:
    out = []
    for name in ("sigma", "a", "c", "kappa"):
        row = _entry(tp, name, dict)
        if not _flag(row, "holds"):
            out.append(
                f"Trigger parameters: {name} = {number(_entry(row, 'value', *_NUMBER))} is "
                f"outside {_entry(row, 'range', str)}"
            )
    if "dynamic" in tp:
        dyn = _entry(tp, "dynamic", dict)
        for name in ("rate", "theta", "eta0"):
            row = _entry(dyn, name, dict)
            if not _flag(row, "holds"):
                out.append(
                    f"Trigger parameters: dynamic rule {name} is outside "
                    f"{_entry(row, 'range', str)}"
                )
    return out


#: The report's sections that hold sufficient conditions: (key, title, judge).
#: Theorem 3 is not among them: its one hypothesis (Assumption 3) holds;
#: what a run shows about its claim is in theorem3["measured"].
CONDITION_SECTIONS = (
    ("assumption1", "Assumption 1", _assumption1_failures),
    ("lemma1", "Lemma 1", _lemma1_failures),
    ("assumption2", "Assumption 2", _assumption2_failures),
    ("theorem1", "Theorem 1", _theorem1_failures),
    ("theorem2", "Theorem 2", _theorem2_failures),
    ("trigger_parameters", "Trigger parameters", _trigger_failures),
)

#: failed_conditions' one line for something that is no theory report.
NO_REPORT = "Theory report: missing or malformed, no condition judged"


def failed_conditions(report: dict) -> list[str]:
    """One short line per sufficient condition of the letter that fails in
    ``report`` (empty when all hold). It fails closed: a condition whose
    entry is missing or malformed is listed as not judged.

    Args:
        report: A report of :func:`theory_report` (its ``scenario`` section
            marks it as whole: then every section of CONDITION_SECTIONS must
            be there), or a dict of some of its sections (those are judged).
            Sections its ``applicability`` lists as not applicable to the
            scenario's parts are not judged.

    Returns:
        The lines, in the report's order; NO_REPORT alone when ``report``
        is not a dict or holds none of the sections.
    """
    if not isinstance(report, dict) or not any(k in report for k, _, _ in CONDITION_SECTIONS):
        return [NO_REPORT]
    whole = "scenario" in report
    skipped = report.get("applicability", {})
    skipped = skipped.get("not_applicable", {}) if isinstance(skipped, dict) else {}
    out = []
    for key, title, judge in CONDITION_SECTIONS:
        if key in skipped:  # the letter's result is not about these parts
            continue
        if key not in report:
            if whole:
                out.append(f"{title}: not judged (missing from the report)")
            continue
        try:
            out += judge(report[key])
        except (_Unjudged, KeyError, IndexError, TypeError, ValueError):
            out.append(f"{title}: not judged (a missing or malformed entry in the report)")
    return out
