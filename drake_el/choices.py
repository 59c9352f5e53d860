"""The scenario's choices where the letter is silent, and its departures
from the letter, in words (for summaries, reports and report.md).

Plain text from a :class:`~drake_el.scenario.Scenario`: no pydrake, and
nothing of the theory report (which quotes it).
"""

from collections.abc import Callable
from dataclasses import dataclass

from drake_el import laws
from drake_el.scenario import (
    LETTER_ACTUAL_MASSES,
    LETTER_DISTURBANCES,
    ArmParameters,
    GraphConfig,
    LeaderConfig,
    Scenario,
    scheduled_graphs,
)
from drake_el.scenario_types import TriggerMode, event_keys
from drake_el.text import number


@dataclass(frozen=True)
class Departure:
    """One place where drake_el chooses what the letter leaves open, or
    departs from it: the one record of it that choices_text, ``drake-el
    check`` (the theory report's ``departures``) and docs/modelling-choices.md
    (its table, :func:`departures_table`) read.

    ``key``: the scenario key (or topic) it concerns; ``letter``: what the
    letter has; ``ours``: what drake_el does (for the docs' table).
    ``clause(scenario, context)``: its words in choices_text (None: not
    there, or not for this scenario); ``sentence(scenario)``: its sentence
    in the report's departures (None: not there, or not for this one).
    ``context`` holds choices_text's ``robot`` and ``trigger_law``."""

    key: str
    letter: str
    ours: str
    clause: Callable[[Scenario, dict], str | None] = lambda s, c: None
    sentence: Callable[[Scenario], str | None] = lambda s: None


def _graph_clause(s: Scenario, context: dict) -> str:
    if s.graph == GraphConfig():
        return (
            "Fig. 2's graph is lost: ours is a ring 1->2->3->4->1 with unit weights, the "
            "leader pinning followers 1 and 3"
        )
    return "the graph is the scenario's (Fig. 2 is lost)"


def _schedule_sentence(s: Scenario) -> str | None:
    if not s.graph.schedule:
        return None
    return (
        f"graph.schedule: the graph switches ({len(scheduled_graphs(s.graph))} "
        "graphs); the letter's graph is fixed. Lemma 1, Theorem 2 and eq. (10)'s "
        "||WH|| are computed for the union of the graphs."
    )


def _arms_clause(s: Scenario, context: dict) -> str:
    files = model_files(s)
    if files:
        return f"the arms are loaded from model files ({', '.join(files)})"
    if context.get("robot") is not None:
        return f"the arms are built by {context['robot']}"
    if arms_are_our_default(s):
        return (
            "the letter gives no arm parameters: ours are planar two-link arms of uniform rods "
            "(nominal 1 kg, 1 m), actual masses (1.2, 1.1), (0.9, 1.2), (1.1, 0.9), (1.3, 1.25)"
        )
    return (
        f"the arms are planar {s.num_joints}-link arms of uniform rods with the "
        "scenario's masses and lengths"
    )


def _disturbance_clause(s: Scenario, context: dict) -> str:
    if [f.disturbance for f in s.followers] == LETTER_DISTURBANCES:
        return "the letter's cos terms are written as sin terms with phase pi/2"
    return "the disturbances are the scenario's, not the letter's"


def _hodo_clause(s: Scenario, context: dict) -> str | None:
    if not s.observer.period > 0:
        return None
    held = (
        ""
        if s.trigger.mode is TriggerMode.CONTINUOUS
        else "; its first step is at t = 0, and the initial sample holds its estimate"
    )
    return (
        f"the HODO is a {number(s.observer.period)} s zero-order hold (forward Euler"
        f"{held}), where the letter's is continuous"
    )


def _hodo_sentence(s: Scenario) -> str | None:
    if not (s.observer.period > 0 and s.observer.kind == "hodo"):
        return None
    return (
        f"observer.period = {number(s.observer.period)} s: the HODO is sampled "
        "(forward Euler), not continuous."
    )


def _switching_clause(s: Scenario, context: dict) -> str:
    if s.controller.switching == "sign":
        return "sign(0) = 0"
    return f"sat(s / {number(s.controller.boundary_layer)}) replaces the letter's sign(s)"


def _switching_sentence(s: Scenario) -> str | None:
    if s.controller.switching != "saturation":
        return None
    return (
        f"controller.switching = saturation: sat(s / {number(s.controller.boundary_layer)}) in "
        "place of sign(s)."
    )


def _mode_clause(s: Scenario, context: dict) -> str | None:
    mode = s.trigger.mode
    if mode is TriggerMode.CONTINUOUS:
        return (
            "trigger.mode = continuous: no event trigger at all (u_i of eq. (11) on the "
            "current values), a baseline outside the letter"
        )
    if mode is TriggerMode.PERIODIC:
        return (
            f"trigger.mode = periodic: h_i is checked every {number(s.trigger.period)} s, "
            "where the letter monitors it continuously"
        )
    if mode is TriggerMode.DYNAMIC:
        return (
            "trigger.mode = dynamic: an event when theta_i h_i >= eta_i (Girard's dynamic "
            "rule, eta_i integrated with the arms), where the letter's is h_i >= 0"
        )
    return None


def _mode_sentence(s: Scenario) -> str | None:
    mode = s.trigger.mode
    if mode is TriggerMode.PERIODIC:
        return (
            f"trigger.mode = periodic: h_i checked every {number(s.trigger.period)} s, "
            "not continuously."
        )
    if mode is TriggerMode.CONTINUOUS:
        return "trigger.mode = continuous: no holding (continuous-communication baseline)."
    if mode is TriggerMode.DYNAMIC:
        return (
            "trigger.mode = dynamic: an event when theta_i h_i >= eta_i (Girard's dynamic "
            "rule), not when h_i >= 0."
        )
    return None


def _trigger_law_clause(s: Scenario, context: dict) -> str | None:
    law = context.get("trigger_law")
    if law is None or s.trigger.mode is TriggerMode.CONTINUOUS:
        return None
    return f"the trigger law is {law}, not eq. (10)"


def _min_interval_clause(s: Scenario, context: dict) -> str | None:
    trg = s.trigger
    if trg.mode is TriggerMode.CONTINUOUS or not trg.min_interval > 0:
        return None
    out = (
        f"min_interval = {number(trg.min_interval)} s (time regularization), "
        "which the letter does not have"
    )
    # Witness events fall between checks, and a min_interval off the check
    # grid ends between checks: either way the blackout lasts until the
    # next check.
    ratio = trg.min_interval / trg.period
    on_grid = abs(ratio - round(ratio)) <= laws.GRID_SLACK * max(1.0, ratio)
    if trg.has_witness or not on_grid:
        out += (
            "; the blackout after an event ends at the first check at or after "
            f"t_k + min_interval, up to trigger.period = {number(trg.period)} s later"
        )
    return out


def _min_interval_sentence(s: Scenario) -> str | None:
    mi = event_keys(s.trigger).min_interval
    if not mi > 0:
        return None
    return (
        f"trigger.min_interval = {number(mi)} s: time regularization (no "
        "event sooner than that after the previous one), not in the letter."
    )


def _network_sentence(s: Scenario) -> str | None:
    net = s.network
    if net is None:
        return None
    delay = (
        f"{number(net.delay)} s"
        if net.delay_max is None
        else f"uniform in [{number(net.delay)}, {number(net.delay_max)}] s"
    )
    return (
        f"network: neighbours' states sampled every {number(net.sample_period)} s "
        f"({net.transmit} transmission), delay {delay}, loss {number(net.loss)}, held "
        "between packets; the letter's network is ideal."
    )


# Every choice and departure of drake_el, in the order choices_text writes
# them (the report's departures: REPORT_ORDER).
DEPARTURES: tuple[Departure, ...] = (
    Departure(
        "graph",
        "Fig. 2 (lost)",
        "a ring 1->2->3->4->1 with unit weights, the leader pinning followers 1 and 3",
        clause=_graph_clause,
    ),
    Departure(
        "graph.schedule",
        "a fixed graph",
        "a switching schedule of graphs, the theorems' conditions checked for their union",
        sentence=_schedule_sentence,
    ),
    Departure(
        "followers[*].nominal, .actual",
        "no arm parameters",
        "planar two-link arms of uniform rods, nominal 1 kg, 1 m; actual masses (1.2, 1.1), "
        "(0.9, 1.2), (1.1, 0.9), (1.3, 1.25)",
        clause=_arms_clause,
    ),
    Departure(
        "leader",
        "q0 = (sin t, cos t)",
        "the same; any sinusoids per joint",
        clause=lambda s, c: (
            None
            if s.leader == LeaderConfig()
            else "the leader is the scenario's, not the letter's (sin t, cos t)"
        ),
    ),
    Departure(
        "followers[*].disturbance",
        "tau*_i with cos terms",
        "the cos terms written as sin terms with phase pi/2",
        clause=_disturbance_clause,
    ),
    Departure(
        "observer.period",
        "a continuous HODO, eq. (5)",
        "a 1 ms zero-order hold (forward Euler); 0 gives the continuous observer",
        clause=_hodo_clause,
        sentence=_hodo_sentence,
    ),
    Departure(
        "observer (initial state)",
        "no initial state",
        "tau-hat(0) = 0 and its derivatives too (z_j(0) = -K_ij v(0))",
        clause=lambda s, c: "tau-hat(0) = 0 and its derivatives too (z_j(0) = -K_ij v(0))",
    ),
    Departure(
        "controller.switching",
        "sign(s), sign(0) not given",
        "sign(0) = 0; or sat(s / boundary_layer)",
        clause=_switching_clause,
        sentence=_switching_sentence,
    ),
    Departure(
        "trigger.mode",
        "h_i monitored continuously",
        "witness (h_i a witness function); or periodic, continuous, dynamic",
        clause=_mode_clause,
        sentence=_mode_sentence,
    ),
    Departure(
        "trigger_law",
        "eq. (10)",
        "eq. (10); or a user's trigger law (run(..., trigger_law=...))",
        clause=_trigger_law_clause,
    ),
    Departure(
        "trigger.min_interval",
        "none (the trigger as written)",
        "1 ms of time regularization; 0 is the letter as written",
        clause=_min_interval_clause,
        sentence=_min_interval_sentence,
    ),
    Departure(
        "trigger.c",
        "0 < c < 1",
        "c = 0 (a constant threshold) allowed as a study variant and flagged",
        sentence=lambda s: (
            "trigger.c = 0: constant threshold, outside 0 < c < 1." if s.trigger.c == 0 else None
        ),
    ),
    Departure(
        "controller.law",
        "the sliding-mode law of eq. (11)",
        "smc; or pd, or an installed law",
        sentence=lambda s: (
            None
            if s.controller.law == "smc"
            else f"controller.law = {s.controller.law}: not the letter's sliding-mode law of "
            "eq. (11)."
        ),
    ),
    Departure(
        "observer.kind",
        "the HODO of eq. (5)",
        "hodo; or none, ideal, or an installed observer",
        sentence=lambda s: (
            None
            if s.observer.kind == "hodo"
            else f"observer.kind = {s.observer.kind}: not the letter's HODO of eq. (5)."
        ),
    ),
    Departure(
        "network",
        "an ideal network",
        "ideal; or sampled, delayed, lossy links",
        sentence=_network_sentence,
    ),
)


def choices_text(
    scenario: Scenario, robot: str | None = None, trigger_law: str | None = None
) -> str:
    """The choices that are ours, not the letter's, in ``scenario`` (for
    summaries and reports): what it takes of our defaults where the letter
    is silent, and its departures from the letter (:data:`DEPARTURES`).
    ``robot`` and ``trigger_law`` name a user's arm_factory and trigger law.

    Args:
        scenario: The scenario.
        robot: The name of a user's arm factory, or None.
        trigger_law: The name of a user's trigger law, or None.

    Returns:
        One paragraph.
    """
    context = {"robot": robot, "trigger_law": trigger_law}
    out = [c for d in DEPARTURES if (c := d.clause(scenario, context)) is not None]
    return "Choices that are ours, not the letter's (see README): " + "; ".join(out) + "."


# The order of the report's departures (the keys of DEPARTURES).
REPORT_ORDER = (
    "trigger.min_interval",
    "trigger.mode",
    "controller.switching",
    "trigger.c",
    "controller.law",
    "observer.kind",
    "observer.period",
    "graph.schedule",
    "network",
)


def departures(scenario: Scenario) -> list[str]:
    """The settings of ``scenario`` that change the letter's scheme itself,
    one sentence each (:data:`DEPARTURES`, in REPORT_ORDER; ``drake-el
    check``)."""
    by_key = {d.key: d for d in DEPARTURES}
    return [t for k in REPORT_ORDER if (t := by_key[k].sentence(scenario)) is not None]


def departures_table() -> str:
    """:data:`DEPARTURES` as the markdown table of docs/modelling-choices.md."""
    rows = ["| key | the letter | drake_el |", "|---|---|---|"]
    rows += [f"| `{d.key}` | {d.letter} | {d.ours} |" for d in DEPARTURES]
    return "\n".join(rows)


def model_files(scenario: Scenario) -> list[str]:
    """The model files of the scenario's arms (``robot.file``), each once,
    in the followers' order; empty for planar arms of rods.

    Args:
        scenario: The scenario.

    Returns:
        The file names as the scenario holds them.
    """
    files = []
    for f in scenario.followers:
        for arm in (f.nominal, f.actual):
            if arm.robot is not None and arm.robot.file not in files:
                files.append(arm.robot.file)
    return files


def arms_are_our_default(scenario: Scenario) -> bool:
    """Whether the scenario's arms are our default planar arms (the
    letter gives none).

    Args:
        scenario: The scenario.

    Returns:
        True for the default arms' nominal and actual parameters.
    """
    return (
        scenario.num_followers == len(LETTER_ACTUAL_MASSES)
        and all(f.nominal == ArmParameters() for f in scenario.followers)
        and [list(f.actual.masses) for f in scenario.followers] == LETTER_ACTUAL_MASSES
        and all(f.actual.lengths == ArmParameters().lengths for f in scenario.followers)
        and all(f.actual.gravity == ArmParameters().gravity for f in scenario.followers)
    )
