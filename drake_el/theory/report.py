"""The theory report ("drake-el check"): every section of
:mod:`drake_el.theory` gathered for a :class:`~drake_el.scenario.Scenario`
(:func:`theory_report`), what a run measured (:func:`add_run_measurements`)
and the whole report in words (:func:`format_report`), which ends with the
sufficient conditions that fail (:func:`drake_el.theory.verdicts.failed_conditions`)."""

import copy
from collections.abc import Sequence

from drake_el import arms
from drake_el.choices import arms_are_our_default, choices_text, departures, model_files
from drake_el.files import plain
from drake_el.names import callable_name
from drake_el.scenario import (
    LETTER_DISTURBANCES,
    GraphConfig,
    Scenario,
    scheduled_graphs,
    union_graph,
    validate,
)
from drake_el.scenario_types import StopKind
from drake_el.text import number
from drake_el.theory.assumptions import assumption2_report
from drake_el.theory.common import follower_list, plural
from drake_el.theory.graph_conditions import assumption1, lemma1_report
from drake_el.theory.property2 import property2_report
from drake_el.theory.theorems import (
    leader_bounds,
    theorem1_report,
    theorem2_bounds,
    theorem3_report,
    trigger_parameters_report,
)
from drake_el.theory.verdicts import failed_conditions


def departures_from_letter(scenario: Scenario) -> list[str]:
    """Settings of the scenario that change the letter's scheme itself, one
    sentence each (:func:`drake_el.choices.departures`, whose table is the
    one record of drake_el's departures).

    Args:
        scenario: The scenario (validated).

    Returns:
        One sentence per departure.
    """
    return departures(scenario)


NOT_COVERED = (
    "The letter's theorems cover a fixed graph and an ideal network only: with {what}, "
    "the conditions below are those of the letter's setting, not a guarantee for this one."
)


def switching_section(scenario: Scenario) -> dict | None:
    """Assumption 1 for every graph of the schedule and for their union over
    one cycle (joint connectivity); None without a schedule."""
    g = scenario.graph
    if not g.schedule:
        return None
    graphs = scheduled_graphs(g)
    return {
        "period": float(g.schedule_period),
        "graphs": [{"start": start, "assumption1": assumption1(a, b)} for start, a, b in graphs],
        "union": assumption1(*union_graph(g)),
    }


def not_covered(scenario: Scenario) -> str | None:
    """The sentence that the theorems do not cover a schedule or a network."""
    what = [
        name
        for name, present in (
            ("a switching graph", bool(scenario.graph.schedule)),
            ("a sampled, delayed or lossy network", scenario.network is not None),
        )
        if present
    ]
    return NOT_COVERED.format(what=" and ".join(what)) if what else None


def applicability(scenario: Scenario) -> dict:
    """Which of the letter's results apply to the scenario's parts. The
    letter's theorems are about its sliding-mode law (controller.law smc)
    with its HODO (observer.kind hodo): Theorem 1 needs the HODO (Assumption
    2 is its hypothesis); Theorems 2 and 3 and eq. (10)'s parameter ranges
    need the sliding-mode law and an estimate whose error Theorem 1 bounds
    (the HODO's, or the ideal one's, which is zero).

    Args:
        scenario: The scenario (validated).

    Returns:
        ``controller_law``, ``observer_kind`` and ``not_applicable``: report
        section -> the reason ("controller law pd", "observer none").
    """
    law, kind = scenario.controller.law, scenario.observer.kind
    out = {}
    if kind != "hodo":
        for key in ("assumption2", "theorem1"):
            out[key] = f"observer {kind}"
    reasons = []
    if law != "smc":
        reasons.append(f"controller law {law}")
    if kind not in ("hodo", "ideal"):
        reasons.append(f"observer {kind}")
    if reasons:
        for key in ("theorem2", "trigger_parameters", "theorem3"):
            out[key] = ", ".join(reasons)
    return {"controller_law": law, "observer_kind": kind, "not_applicable": out}


#: Section keys of the report and their titles, for the applicability lines.
SECTION_TITLES = {
    "assumption2": "Assumption 2",
    "theorem1": "Theorem 1",
    "theorem2": "Theorem 2",
    "trigger_parameters": "Trigger parameters (eq. (10))",
    "theorem3": "Theorem 3",
}


def _scenario_section(scenario: Scenario, arm_factory=None) -> dict:
    robot = None if arm_factory is None else callable_name(arm_factory)
    return {
        "num_followers": scenario.num_followers,
        "num_joints": scenario.num_joints,
        "graph_is_our_default": scenario.graph == GraphConfig(),
        "arms_are_our_default": arm_factory is None and arms_are_our_default(scenario),
        "arm_factory": robot,
        "model_files": model_files(scenario),
        "disturbances_are_letter": [f.disturbance for f in scenario.followers]
        == LETTER_DISTURBANCES,
        "choices_note": choices_text(scenario, robot),
    }


def theory_report(scenario: Scenario, arm_factory: arms.ArmFactory | None = None) -> dict:
    """The whole theory report of the letter's conditions for ``scenario``
    (see the module docstring; ``arm_factory`` as for
    :func:`drake_el.builder.build_diagram`): a JSON-serialisable dict with the sections
    ``scenario``, ``assumption1``, ``lemma1``, ``property2``,
    ``assumption2``, ``theorem1``, ``assumption4``, ``theorem2``,
    ``trigger_parameters``, ``theorem3`` (``measured`` None until
    :func:`add_run_measurements`) and ``departures``. Raises ScenarioError
    for a scenario :func:`drake_el.scenario.validate` refuses (the report
    would describe a system drake_el does not build).

    Args:
        scenario: The scenario.
        arm_factory: A user's arm factory (as for
            :func:`drake_el.builder.build_diagram`), or None for the planar arms.

    Returns:
        The report, a JSON-serialisable dict.

    Raises:
        ScenarioError: ``scenario`` is refused.
    """
    validate(scenario)
    adj, pin = scenario.graph.adjacency, scenario.graph.pinning
    if scenario.graph.schedule:  # the union of the schedule's graphs
        adj, pin = union_graph(scenario.graph)
    lem = lemma1_report(adj, pin)
    a4 = leader_bounds(scenario.leader)
    ctl = scenario.controller
    report = {
        "scenario": _scenario_section(scenario, arm_factory),
        "assumption1": assumption1(adj, pin),
        "lemma1": lem,
        "property2": property2_report(scenario, lem["norm_WH"], arm_factory),
        "assumption2": assumption2_report(scenario, arm_factory),
        "theorem1": theorem1_report(scenario),
        "assumption4": a4,
        "theorem2": theorem2_bounds(
            lem["lambda_min_R"],
            lem["norm_WH"],
            float(scenario.trigger.sigma),
            a4["phi02"],
            a4["varphi02"],
            float(ctl.kappa),
            float(ctl.k1),
            float(ctl.k2),
        ),
        "trigger_parameters": trigger_parameters_report(scenario),
        "theorem3": theorem3_report(scenario),
        "departures": departures_from_letter(scenario),
        "switching": switching_section(scenario),
        "not_covered": not_covered(scenario),
        "applicability": applicability(scenario),
    }
    return plain(report)


def add_run_measurements(
    report: dict,
    min_inter_event_times: Sequence[float | None],
    events_per_follower: Sequence[int],
    t_final: float,
    stop: tuple[str, str] | None = None,
) -> dict:
    """A copy of ``report`` whose ``theorem3["measured"]`` holds, per
    follower, the smallest inter-event time (None: fewer than two events)
    and the number of events of a run that ended at ``t_final``, and a
    verdict. The run is Zeno-free in its own sense iff every measured
    minimum is > 0. A positive minimum over a finite run cannot prove the
    absence of Zeno behaviour (Theorem 3's claim), and any
    ``trigger.min_interval`` > 0 enforces a floor by construction.
    ``stop`` = (stop_kind, reason) of a run that stopped early: a run stopped
    by Zeno detection is not Zeno-free, whatever its recorded intervals.

    Args:
        report: A report of :func:`theory_report` (not modified).
        min_inter_event_times: Per follower, its smallest inter-event time,
            or None.
        events_per_follower: Per follower, its number of events.
        t_final: The time the run reached.
        stop: (stop_kind, reason) of a run that stopped early, or None.

    Returns:
        The copy.

    Raises:
        ValueError: The two lists differ in length, or from the report's
            number of followers.
    """
    mins, events = list(min_inter_event_times), list(events_per_follower)
    if len(mins) != len(events):
        raise ValueError(
            f"add_run_measurements: {len(mins)} minimum intervals but {len(events)} event counts"
        )
    N = report.get("scenario", {}).get("num_followers")
    if N is not None and len(mins) != N:
        raise ValueError(f"add_run_measurements: expected {N} followers, got {len(mins)}")
    out = copy.deepcopy(report)
    t3 = out.setdefault("theorem3", {})
    floor = float(t3.get("min_interval") or 0.0)
    rows, zero, at_floor = [], [], []
    for i, (dt, k) in enumerate(zip(mins, events), start=1):
        dt = None if dt is None else float(dt)
        rows.append(
            {
                "follower": i,
                "min_inter_event_time": dt,
                "events": int(k),
                "events_per_second": int(k) / t_final if t_final > 0 else None,
            }
        )
        if dt is not None and dt <= 0:
            zero.append(i)
        if dt is not None and floor > 0 and 0 < dt <= floor * (1 + 1e-6) + 1e-12:
            at_floor.append(i)
    measured_mins = [
        r["min_inter_event_time"] for r in rows if r["min_inter_event_time"] is not None
    ]
    smallest = min(measured_mins, default=None)
    zeno_free = not zero
    stop_kind, stop_reason = stop if stop is not None else (StopKind.FINISHED, "")
    stop_kind = StopKind(stop_kind)  # also when given by its name
    if stop_kind is StopKind.ZENO:
        zeno_free = False
        verdict = f"Not Zeno-free in this run: it stopped by {stop_reason}."
    elif zeno_free and smallest is None:
        zeno_free = None
        verdict = "No follower had two events: no inter-event time to judge."
    elif zeno_free:
        verdict = (
            "Zeno-free in this run's sense: every follower's smallest inter-event time is "
            f"positive (smallest {number(smallest)} s over {number(t_final)} s)."
        )
    else:
        verdict = f"Not Zeno-free in this run: follower(s) {follower_list(zero)} had a zero inter-event time."
    if any(r["min_inter_event_time"] is None for r in rows):
        few = [r["follower"] for r in rows if r["min_inter_event_time"] is None]
        verdict += f" Follower(s) {follower_list(few)} had fewer than two events (no interval)."
    verdict += " A positive minimum over a finite run cannot prove the absence of Zeno behaviour."
    if floor > 0:
        verdict += (
            f" trigger.min_interval = {number(floor)} s enforces inter-event times >= "
            "that floor by construction"
        )
        verdict += (
            f"; follower(s) {follower_list(at_floor)} reached it (their trigger asked to fire sooner)."
            if at_floor
            else "."
        )
    if stop_kind not in (StopKind.FINISHED, StopKind.ZENO):
        verdict += (
            f" The run stopped early ({stop_kind}): the measures cover [0, {number(t_final)}] s."
        )
    t3["measured"] = plain(
        {
            "t_final": float(t_final),
            "stop_kind": stop_kind.value,
            "followers": rows,
            "smallest_inter_event_time": smallest,
            "zeno_free_in_run": zeno_free,
            "at_regularization_floor": at_floor,
            "verdict": verdict,
        }
    )
    return out


def format_report(report: dict) -> str:
    """The whole report in words, a few lines per section, numbers with 4
    significant digits.

    Args:
        report: A report of :func:`theory_report`.

    Returns:
        The text, lines joined by newlines.
    """
    L: list[str] = ["Theory report of the letter's conditions (drake-el check)"]
    sc = report.get("scenario", {})
    if sc:
        L.append(
            f"  {plural(sc['num_followers'], 'follower')}, {plural(sc['num_joints'], 'joint')}; "
            "graph: "
            + (
                "our default reading of Fig. 2"
                if sc["graph_is_our_default"]
                else "from the scenario"
            )
            + "; arms: "
            + (
                "our default choice"
                if sc["arms_are_our_default"]
                else "from the scenario"
                if not sc.get("arm_factory") and not sc.get("model_files")
                else f"built by {sc['arm_factory']}"
                if sc.get("arm_factory")
                else f"model files {', '.join(sc['model_files'])}"
            )
            + "."
        )
        L.append("  " + sc["choices_note"])
    ap = report.get("applicability")
    if ap:
        L.append(f"  Parts: controller law {ap['controller_law']}, observer {ap['observer_kind']}.")
        for key, why in ap["not_applicable"].items():
            L.append(
                f"  {SECTION_TITLES.get(key, key)}: not applicable ({why}); shown for reference."
            )

    a1 = report["assumption1"]
    L += [
        "",
        "Assumption 1 (directed spanning tree rooted at the leader): "
        + (
            "holds."
            if a1["holds"]
            else f"FAILS: the leader cannot reach follower(s) {follower_list(a1['unreachable_followers'])}."
        ),
    ]
    sw = report.get("switching")
    if sw:
        cycle = f"one cycle of {number(sw['period'])} s" if sw["period"] > 0 else "the schedule"
        L[-1] = L[-1].replace("Assumption 1 (", f"Assumption 1 for the union over {cycle} (", 1)
        for k, g in enumerate(sw["graphs"]):
            a = g["assumption1"]
            L.append(
                f"  graph {k + 1} (from t = {number(g['start'])} s): "
                + (
                    "holds."
                    if a["holds"]
                    else "fails alone: the leader cannot reach follower(s) "
                    f"{follower_list(a['unreachable_followers'])}."
                )
            )
        L.append(
            "  jointly connected: "
            + ("yes (the union has a spanning tree)." if sw["union"]["holds"] else "NO.")
        )
    if report.get("not_covered"):
        L.append("  " + report["not_covered"])

    lem = report["lemma1"]
    L.append("")
    if lem["H_nonsingular"] and lem["T"] is not None:
        L.append(
            f"Lemma 1: H = L + B nonsingular; T = H^-1 1 = {number(lem['T'])}; "
            f"W = diag{number(lem['W_diagonal'])}."
        )
        L.append(
            f"  lambda_min(R) = {number(lem['lambda_min_R'])} (R "
            + ("positive definite" if lem["R_positive_definite"] else "NOT positive definite")
            + f"), ||WH|| = {number(lem['norm_WH'])}."
        )
        if not (lem["W_positive_definite"] and lem["R_positive_definite"]):
            L.append("  " + lem["note"])
    else:
        L.append(f"Lemma 1: {lem['note']}")

    p2 = report["property2"]
    L += ["", "Property 2 (nominal models):"]
    for r in p2["followers"]:
        if r["k_m_agree"] is None:  # no closed form: the plant search alone
            L.append(
                f"  follower {r['follower']}: k_m in [{number(r['k_m_lower'])}, "
                f"{number(r['k_m_upper'])}] ({r['k_m_source']}), k_c = {number(r['k_c'])}, "
                f"k_g = {number(r['k_g'])} (plant search, estimates)."
            )
            continue
        L.append(
            f"  follower {r['follower']}: k_m in [{number(r['k_m_lower'])}, "
            f"{number(r['k_m_upper'])}] (closed form; plant search differs by "
            f"{number(r['k_m_search_difference'], 2)}), k_c = {number(r['k_c'])} "
            f"(closed form {number(r['k_c_closed_form'])}), k_g = {number(r['k_g'])} "
            f"(closed form {number(r['k_g_closed_form'])})"
            + (
                ""
                if r["k_m_agree"] and r["k_c_agree"] and r["k_g_agree"]
                else " -- search and closed form DISAGREE"
            )
            + "."
        )
    L.append(
        f"  Used by eq. (10): k_m-lower = {number(p2['k_m_lower'])}, trigger gain ||WH||/k_m = "
        f"{number(p2['trigger_gain'])}."
    )

    a2 = report.get("assumption2")
    if a2:
        L += [
            "",
            f"Assumption 2 (d^m tau_i/dt^m in L2, m = {a2['order_m']}): "
            + (
                "holds for the external disturbances."
                if a2["external_holds"]
                else f"FAILS for the external disturbances of follower(s) "
                f"{follower_list(a2['failing_followers'])} (persistent sinusoids)."
            ),
        ]
        if a2["model_error_failing_followers"]:
            L.append(
                f"  Follower(s) {follower_list(a2['model_error_failing_followers'])} carry a model "
                "error (actual != nominal), persistent along the moving leader: FAILS for the "
                "lumped tau_i too."
            )
        elif a2["model_error_followers"]:
            L.append(
                f"  Follower(s) {follower_list(a2['model_error_followers'])} carry a model error "
                "(actual != nominal); the leader does not move, so it need not persist."
            )
        if not a2["holds"]:
            L.append(
                "  So Theorem 1's 'observer error -> 0' is not guaranteed; expect a small, "
                "not vanishing, error."
            )

    L.append("")
    for s in report["theorem1"]["gain_sets"]:
        eig = ", ".join(
            number(re) if abs(im) < 1e-12 else f"{number(re)}{im:+.4g}j"
            for re, im in s["eigenvalues"]
        )
        flat = [
            K[0][0]
            if all(
                K[i][j] == (K[0][0] if i == j else 0) for i in range(len(K)) for j in range(len(K))
            )
            else K
            for K in s["gains"]
        ]
        L.append(
            f"Theorem 1 (HODO of order {s['order_m']}, gains {number(flat)} x I): A_i "
            + ("is Hurwitz" if s["hurwitz"] else "is NOT Hurwitz")
            + f"; eigenvalues {eig}."
        )
        if s["hurwitz"]:
            L.append(
                f"  Q = I: lambda_max(P) = {number(s['lambda_max_P'])}, lambda_min(Q) - "
                f"lambda_max(P)^2 = {number(s['condition_value_Q_identity'])} ("
                + ("holds" if s["holds_for_Q_identity"] else "fails")
                + ")."
            )
            L.append(
                f"  Q = alpha I: holds iff alpha < {number(s['alpha_max'])}; the condition is "
                "scale-dependent and can always be met by scaling Q down, so it adds "
                "nothing beyond A_i Hurwitz."
            )
            if s.get("zoh_spectral_radius") is not None:
                L.append(
                    f"  Ours, the {number(s['zoh_period'])} s zero-order hold (forward Euler): "
                    f"spectral radius of I + T A_i = {s['zoh_spectral_radius']:.6g} (< 1: stable)."
                )
        else:
            L.append("  " + s["note"])

    a4 = report["assumption4"]
    L += [
        "",
        f"Assumption 4 (leader): phi02 = sup ||x02|| (velocity) = {number(a4['phi02'])}, "
        f"varphi02 = sup ||xdot02|| (acceleration) = {number(a4['varphi02'])}; {a4['method']}: "
        f"{a4['note']}",
    ]

    t2 = report["theorem2"]
    L += [
        "",
        f"Theorem 2 (sigma = {number(t2['sigma'])}, kappa = {number(t2['kappa'])}; sufficient, "
        "not necessary):",
    ]
    for name in ("k1", "k2"):
        r = t2[name]
        if r["bound"] is None:
            L.append(
                f"  {name} = {number(r['value'])}: bound {r['formula']} undefined "
                "(lambda_min(R) <= 0): FAILS."
            )
        else:
            L.append(
                f"  {name} = {number(r['value'])} vs {r['formula']} = {number(r['bound'])}: "
                + ("holds" if r["holds"] else "FAILS")
                + f" (margin {number(r['margin'])})."
            )

    tp = report["trigger_parameters"]
    parts = [
        f"{k} = {number(tp[k]['value'])} "
        + ("(ok)" if tp[k]["holds"] else f"(outside {tp[k]['range']})")
        for k in ("sigma", "a", "c", "kappa")
    ]
    L += ["", "Trigger parameters of eq. (10): " + ", ".join(parts) + "."]
    if "note" in tp.get("c", {}):
        L.append("  " + tp["c"]["note"])
    dyn = tp.get("dynamic")
    if dyn:
        parts = [
            f"{k} = {', '.join(number(v) for v in dyn[k]['value'])} "
            + ("(ok)" if dyn[k]["holds"] else f"(outside {dyn[k]['range']})")
            for k in ("rate", "theta", "eta0")
        ]
        L.append("Dynamic rule (beyond the static one): " + ", ".join(parts) + ".")
        L.append("  " + dyn["note"])

    t3 = report["theorem3"]
    L += [
        "",
        "Theorem 3 (no Zeno behaviour): Assumption 3 "
        + ("holds" if t3["assumption3"]["holds"] else "fails")
        + "; the usual argument "
        + ("applies" if t3["usual_argument_applies"] else "does NOT apply (sign switching)")
        + ".",
    ]
    L.append("  " + t3["note"])
    m = t3.get("measured")
    if m:
        per = "; ".join(
            f"follower {r['follower']}: {r['events']} events, min {number(r['min_inter_event_time'])} s"
            for r in m["followers"]
        )
        L.append(f"  Measured over {number(m['t_final'])} s: {per}.")
        L.append("  " + m["verdict"])
    else:
        L.append("  Measured: not yet (no run).")

    dep = report.get("departures", [])
    if dep:
        L += ["", "Departures from the letter in this scenario:"] + [f"  - {d}" for d in dep]

    failed = failed_conditions(report)
    L += [
        "",
        "Sufficient conditions that fail:"
        if failed
        else "All sufficient conditions that can be judged hold."
        if not (ap and ap["not_applicable"])
        else "All sufficient conditions that can be judged and apply to these parts hold.",
    ]
    L += [f"  - {f}" for f in failed]
    return "\n".join(L)
