"""simulation.layout: how the followers are laid out in the Diagram.

``per_follower`` (the default, the letter's diagram): each follower its own
MultibodyPlant, HODO and controller. ``team``: one MultibodyPlant holding
every follower as a model instance (``follower<i>``; rods, or each
follower's robot: model file), one LeafSystem for the
team's HODOs and one for its controllers, vectorized over the followers
(drake_el.systems.team; the local differences of eq. (7) from the graph's
edges). ``auto``: team from LAYOUT_CROSSOVER followers on, where the whole team
layout is measured faster (docs/performance.md), when the scenario allows it.
"""

from drake_el.scenario_error import ScenarioError

LAYOUTS = ("per_follower", "team", "auto")

#: ``auto`` picks the ``team`` layout from this many followers on
#: (docs/performance.md, "The crossover (simulation.layout: auto)"):
#: measured on rings of 4, 8 and 16 and the letter, the whole team is no slower at
#: N = 4 (simulation CPU over 0.5 s: periodic 1.00 x, witness 1.06 x; the
#: letter over 10 s 1.28 x and 1.17 x faster) and faster from 8 on
#: (periodic 2.27 x, witness 1.71 x).
LAYOUT_CROSSOVER = 4

TEAM_OBSERVER_KINDS = ("hodo", "none", "ideal")


def team_refusal(scenario) -> str | None:
    """Why the ``team`` layout cannot run ``scenario`` (a phrase), or None."""
    if scenario.network is not None:
        return "does not model a network section (network: null)"
    if scenario.graph.schedule:
        return "does not switch graphs (graph.schedule: [])"
    if scenario.observer.kind not in TEAM_OBSERVER_KINDS:
        return (
            f"has the observer kinds {', '.join(TEAM_OBSERVER_KINDS)} only, "
            f"not {scenario.observer.kind}"
        )
    if scenario.observer.kind == "hodo" and scenario.observer.period == 0:
        return "needs the discrete HODO (observer.period > 0)"
    if len({f.actual.robot is None for f in scenario.followers}) > 1:
        return "needs every actual arm a model file (robot:) or every one of rods (one plant)"
    if len({float(f.actual.gravity) for f in scenario.followers}) > 1:
        return "needs one gravity for every actual arm (one plant)"
    return None


def run_refusal(*, trigger_law=None, arm_factory=None) -> str | None:
    """Why the ``team`` layout cannot take these arguments of a run (a phrase), or None."""
    from drake_el import laws

    if arm_factory is not None:
        return "builds the arms itself (no arm_factory)"
    if isinstance(trigger_law, laws.StatefulTriggerLaw):
        return "takes no StatefulTriggerLaw (trigger.mode: dynamic is supported)"
    return None


def layout_for(scenario, *, trigger_law=None, arm_factory=None) -> str:
    """The layout a run of ``scenario`` uses: "per_follower" or "team"
    (``auto``: team from LAYOUT_CROSSOVER followers on, when nothing refuses
    it). A study's case goes by the same rule."""
    asked = scenario.simulation.layout
    if asked == "per_follower":
        return asked
    why = team_refusal(scenario) or run_refusal(trigger_law=trigger_law, arm_factory=arm_factory)
    if asked == "team":
        if why:
            raise ScenarioError(f"simulation.layout: team {why}; use per_follower (or auto)")
        return "team"
    if why or scenario.num_followers < LAYOUT_CROSSOVER:
        return "per_follower"
    return "team"
