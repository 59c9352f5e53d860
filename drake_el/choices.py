"""The scenario's choices where the letter is silent, and its departures
from the letter, in words (for summaries, reports and report.md).

Plain text from a :class:`~drake_el.scenario.Scenario`: no pydrake, and
nothing of the theory report (which quotes it).
"""

from drake_el import laws
from drake_el.scenario import (
    LETTER_ACTUAL_MASSES,
    LETTER_DISTURBANCES,
    ArmParameters,
    GraphConfig,
    LeaderConfig,
    Scenario,
)
from drake_el.scenario_types import TriggerMode
from drake_el.text import number


def choices_text(
    scenario: Scenario, robot: str | None = None, trigger_law: str | None = None
) -> str:
    """The choices that are ours, not the letter's, in ``scenario`` (for
    summaries and reports): what it takes of our defaults where the letter
    is silent, and its departures from the letter. ``robot`` and
    ``trigger_law`` name a user's arm_factory and trigger law.

    Args:
        scenario: The scenario.
        robot: The name of a user's arm factory, or None.
        trigger_law: The name of a user's trigger law, or None.

    Returns:
        One paragraph.
    """
    out = []
    if scenario.graph == GraphConfig():
        out.append(
            "Fig. 2's graph is lost: ours is a ring 1->2->3->4->1 with unit weights, the "
            "leader pinning followers 1 and 3"
        )
    else:
        out.append("the graph is the scenario's (Fig. 2 is lost)")
    files = model_files(scenario)
    if files:
        out.append(f"the arms are loaded from model files ({', '.join(files)})")
    elif robot is not None:
        out.append(f"the arms are built by {robot}")
    elif arms_are_our_default(scenario):
        out.append(
            "the letter gives no arm parameters: ours are planar two-link arms of uniform rods "
            "(nominal 1 kg, 1 m), actual masses (1.2, 1.1), (0.9, 1.2), (1.1, 0.9), (1.3, 1.25)"
        )
    else:
        out.append(
            f"the arms are planar {scenario.num_joints}-link arms of uniform rods with the "
            "scenario's masses and lengths"
        )
    if scenario.leader != LeaderConfig():
        out.append("the leader is the scenario's, not the letter's (sin t, cos t)")
    if [f.disturbance for f in scenario.followers] == LETTER_DISTURBANCES:
        out.append("the letter's cos terms are written as sin terms with phase pi/2")
    else:
        out.append("the disturbances are the scenario's, not the letter's")
    if scenario.observer.period > 0:
        held = (
            ""
            if scenario.trigger.mode is TriggerMode.CONTINUOUS
            else "; its first step is at t = 0, and the initial sample holds its estimate"
        )
        out.append(
            f"the HODO is a {number(scenario.observer.period)} s zero-order hold (forward Euler"
            f"{held}), where the letter's is continuous"
        )
    out.append("tau-hat(0) = 0 and its derivatives too (z_j(0) = -K_ij v(0))")
    if scenario.controller.switching == "sign":
        out.append("sign(0) = 0")
    else:
        out.append(
            f"sat(s / {number(scenario.controller.boundary_layer)}) replaces the letter's sign(s)"
        )
    mode = scenario.trigger.mode
    if mode is TriggerMode.CONTINUOUS:
        out.append(
            "trigger.mode = continuous: no event trigger at all (u_i of eq. (11) on the "
            "current values), a baseline outside the letter"
        )
    else:
        if mode is TriggerMode.PERIODIC:
            out.append(
                f"trigger.mode = periodic: h_i is checked every {number(scenario.trigger.period)} s, "
                "where the letter monitors it continuously"
            )
        if mode is TriggerMode.DYNAMIC:
            out.append(
                "trigger.mode = dynamic: an event when theta_i h_i >= eta_i (Girard's dynamic "
                "rule, eta_i integrated with the arms), where the letter's is h_i >= 0"
            )
        if trigger_law is not None:
            out.append(f"the trigger law is {trigger_law}, not eq. (10)")
        if scenario.trigger.min_interval > 0:
            out.append(
                f"min_interval = {number(scenario.trigger.min_interval)} s (time regularization), "
                "which the letter does not have"
            )
            # Witness events fall between checks, and a min_interval off the
            # check grid ends between checks: either way the blackout lasts
            # until the next check.
            ratio = scenario.trigger.min_interval / scenario.trigger.period
            on_grid = abs(ratio - round(ratio)) <= laws.GRID_SLACK * max(1.0, ratio)
            if scenario.trigger.has_witness or not on_grid:
                out.append(
                    "the blackout after an event ends at the first check at or after "
                    f"t_k + min_interval, up to trigger.period = {number(scenario.trigger.period)} s "
                    "later"
                )
    return "Choices that are ours, not the letter's (see README): " + "; ".join(out) + "."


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
