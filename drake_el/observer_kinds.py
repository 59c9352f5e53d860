"""The observer kinds of ``observer.kind``: the built-in ones and a user's,
installed under the ``drake_el.observers`` entry-point group. This module
only resolves names (nothing is imported from a path written in a scenario
file); drake_el.builder wires each kind into the diagram.

A user's entry point names a factory

    factory(model, observer: ObserverConfig, initial_velocity) -> LeafSystem

whose system has the input ports ``state`` (x_i = [q_i; v_i], 2n) and
``control`` (u_i, n) (either may be left out) and the output port
``disturbance_estimate`` (tau-hat_i, n); ``model`` is the follower's nominal
model (drake_el.arms), ``initial_velocity`` v_i(0).
"""

from drake_el.control_laws import choices_text, installed
from drake_el.scenario_types import OBSERVER_KINDS
from drake_el.text import shown

ENTRY_POINT_GROUP = "drake_el.observers"


def is_known(kind: str) -> bool:
    """Whether ``observer.kind`` = ``kind`` resolves; nothing is imported."""
    return isinstance(kind, str) and (
        kind in OBSERVER_KINDS or kind in installed(ENTRY_POINT_GROUP)
    )


def refusal(kind) -> str:
    """The one-line refusal of an unknown ``observer.kind``."""
    return f"observer.kind: {shown(kind)} is not one of " + choices_text(
        OBSERVER_KINDS, ENTRY_POINT_GROUP
    )


def factory_for(kind: str):
    """The factory an installed entry point gives for ``kind``.

    Raises:
        ValueError: No installed entry point has that name (a ScenarioError).
    """
    from drake_el.scenario_error import ScenarioError

    eps = installed(ENTRY_POINT_GROUP)
    if kind not in eps:
        raise ScenarioError(refusal(kind))
    return eps[kind].load()
