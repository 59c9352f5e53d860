"""Control laws of one follower as parts: the letter's sliding-mode law of
eq. (11), a PD (computed-torque) consensus law, and the protocol a user's
law follows. Plain NumPy; no pydrake here.

A control law in event-triggered form has two halves:

- :meth:`ControlLaw.terms`: the terms sampled at an event t_k from the
  follower's local information (:class:`LocalInformation`: q_i, v_i, the
  local differences x_i1r, x_i2r of eq. (7), tau-hat_i and the nominal
  model's M-hat_i(q) and C-hat_i v + G-hat_i), with a signal s that the
  trigger's threshold scales with (s_i of eq. (8) for the letter's law);
- :meth:`ControlLaw.control`: u_i from the held terms (and, for a law with
  ``needs_current``, the current ones).

The trigger law compares the held terms with the current ones (see
:data:`drake_el.laws.TriggerLaw`), so any trigger law pairs with any control
law; :meth:`ControlLaw.trigger_law` names the one a law uses by default.
"""

import math
from dataclasses import dataclass
from importlib import metadata

import numpy as np

from drake_el import laws
from drake_el.text import shown

#: The entry-point group a user's control law is installed under.
ENTRY_POINT_GROUP = "drake_el.control_laws"


@dataclass(frozen=True)
class LocalInformation:
    """What follower i knows at time t: q_i, v_i (each (n,)), the local
    differences x_i1r, x_i2r of eq. (7) (each (n,)), tau-hat_i (n,), and its
    nominal model at (q_i, v_i): ``M`` = M-hat_i(q) (n x n) and ``bias`` =
    C-hat_i(q, v) v + G-hat_i(q) (n,), so that g_i^-1 f_i = -bias."""

    q: np.ndarray
    v: np.ndarray
    x1r: np.ndarray
    x2r: np.ndarray
    tau_hat: np.ndarray
    M: np.ndarray
    bias: np.ndarray


def relative_trigger_function(
    held: np.ndarray, current: np.ndarray, s: np.ndarray, t: float, p: laws.TriggerParameters
) -> float:
    """A relative trigger for any control law: the held terms against the
    current ones, with a threshold of eq. (10)'s shape,

        h_i(t) = ||held - current|| - sigma ||s|| - a e^{-c t},

    an event where it reaches 0 (``p`` gives sigma, a, c; its gain, kappa,
    k1, k2 are not used).

    Args:
        held: The terms held since t_k.
        current: The same terms now.
        s: The law's signal now (see :meth:`ControlLaw.terms`).
        t: The time.
        p: The trigger's constants.

    Returns:
        h_i(t).
    """
    e = (held - current).tolist()
    return math.hypot(*e) - p.sigma * math.hypot(*s.tolist()) - laws.decay_term(t, p)


class ControlLaw:
    """The protocol of a control law (subclass it, or give an object the
    same attributes). One object serves every follower: it must keep no
    state of its own (witness isolation evaluates the terms at times out of
    order); everything is a function of the arguments.

    Attributes:
        name: The law's name, in messages and results.
        needs_current: False (the default): u_i = control(held, held) is
            computed once per event and held (zero-order hold). True:
            u_i = control(held, current) is evaluated whenever the plant
            needs it (the law mixes held and current values).
    """

    name: str = "control law"
    needs_current: bool = False

    def sizes(self, n: int) -> tuple[int, int]:
        """(the number of held terms, the size of the signal s) for ``n``
        joints."""
        raise NotImplementedError

    def terms(self, info: LocalInformation) -> tuple[np.ndarray, np.ndarray]:
        """(the terms to hold, the signal s) at this instant."""
        raise NotImplementedError

    def control(self, held: np.ndarray, current: np.ndarray) -> np.ndarray:
        """u_i (n,) from the held terms (and the current ones if
        ``needs_current``)."""
        raise NotImplementedError

    def trigger_law(self) -> laws.TriggerLaw:
        """The trigger law used when none is given: the relative trigger."""
        return relative_trigger_function


class SlidingModeLaw(ControlLaw):
    """The letter's distributed sliding-mode law, eqs. (8), (9), (11):
    s_i = x_i2r + kappa x_i1r, the held terms [g^-1 x_i2, g^-1 s_i,
    g^-1 sign(s_i), g^-1 f_i, g^-1 tau-hat_i] (laws.HELD_TERMS), and
    u_i = g^-1(t_k)(-kappa x_i2 - k1 s_i - k2 sign(s_i) - f_i - tau-hat_i)(t_k).
    Its trigger is eq. (10) (laws.trigger_function)."""

    name = "smc"

    def __init__(
        self, kappa: float, k1: float, k2: float, switching: str = "sign", boundary_layer=0.05
    ):
        self.kappa, self.k1, self.k2 = float(kappa), float(k1), float(k2)
        self.switching, self.boundary_layer = switching, float(boundary_layer)
        self._gain: dict[int, np.ndarray] = {}

    def sizes(self, n: int) -> tuple[int, int]:
        return 5 * n, n

    def terms(self, info: LocalInformation) -> tuple[np.ndarray, np.ndarray]:
        s = laws.sliding_surface(info.x1r, info.x2r, self.kappa)
        switch = laws.switching_term(s, self.switching, self.boundary_layer)
        return laws.held_terms(info.M, info.v, s, switch, info.bias, info.tau_hat), s

    def gain_matrix(self, n: int) -> np.ndarray:
        """U of :func:`drake_el.laws.control_gain_matrix` (u_i = U @ held)."""
        if n not in self._gain:
            self._gain[n] = laws.control_gain_matrix(self.kappa, self.k1, self.k2, n)
        return self._gain[n]

    def control(self, held: np.ndarray, current: np.ndarray) -> np.ndarray:
        return self.gain_matrix(held.shape[0] // 5) @ held

    def trigger_law(self) -> laws.TriggerLaw:
        return laws.trigger_function


class PDConsensusLaw(ControlLaw):
    """A distributed PD (computed-torque) consensus law with no switching
    term, in event-triggered form:

        u_i = g^-1(t_k)(-kp x_i1r - kd x_i2r - f_i - tau-hat_i)(t_k),

    held terms [g^-1 (kp x_i1r + kd x_i2r), g^-1 f_i, g^-1 tau-hat_i] and
    u_i = -(sum of the three); the signal s is kp x_i1r + kd x_i2r. Its
    trigger is :func:`relative_trigger_function`."""

    name = "pd"

    def __init__(self, kp: float, kd: float):
        self.kp, self.kd = float(kp), float(kd)

    def sizes(self, n: int) -> tuple[int, int]:
        return 3 * n, n

    def terms(self, info: LocalInformation) -> tuple[np.ndarray, np.ndarray]:
        s = self.kp * info.x1r + self.kd * info.x2r
        terms = np.array((s, info.bias, info.tau_hat)) @ info.M.T
        terms[1] = -info.bias
        return terms.reshape(-1), s

    def control(self, held: np.ndarray, current: np.ndarray) -> np.ndarray:
        return -held.reshape(3, -1).sum(axis=0)


def _smc(controller) -> SlidingModeLaw:
    return SlidingModeLaw(
        controller.kappa,
        controller.k1,
        controller.k2,
        controller.switching,
        controller.boundary_layer,
    )


def _pd(controller) -> PDConsensusLaw:
    return PDConsensusLaw(controller.kp, controller.kd)


#: The built-in laws of ``controller.law``: name -> builder from the
#: scenario's ControllerConfig.
BUILT_IN = {"smc": _smc, "pd": _pd}


def installed(group: str = ENTRY_POINT_GROUP) -> dict[str, metadata.EntryPoint]:
    """The installed entry points of ``group``, by the names a scenario may
    give: each one's name and its value ("package.module:name")."""
    out = {}
    for ep in metadata.entry_points(group=group):
        out.setdefault(ep.name, ep)
        out.setdefault(ep.value, ep)
    return out


def choices_text(built_in, group: str) -> str:
    """The names a key accepts, in words, for a refusal."""
    names = sorted({ep.name for ep in installed(group).values()})
    return f"{', '.join(built_in)} (built in), or an installed {group} entry point: " + (
        ", ".join(names) if names else "none installed"
    )


def is_known(name: str) -> bool:
    """Whether ``controller.law`` = ``name`` resolves (a built-in law or an
    installed entry point); nothing is imported."""
    return isinstance(name, str) and (name in BUILT_IN or name in installed())


def law_for(controller) -> ControlLaw:
    """The control law a ControllerConfig names: a built-in law with its
    gains, or the object an installed entry point gives (a ControlLaw, or a
    class or function that, called with the ControllerConfig, returns one).

    Raises:
        ValueError: The name resolves to nothing (a ScenarioError).
    """
    from drake_el.scenario_error import ScenarioError

    name = controller.law
    if name in BUILT_IN:
        return BUILT_IN[name](controller)
    eps = installed()
    if name not in eps:
        raise ScenarioError(
            f"controller.law: {shown(name)} is not one of "
            + choices_text(BUILT_IN, ENTRY_POINT_GROUP)
        )
    obj = eps[name].load()
    if isinstance(obj, type) or (callable(obj) and not hasattr(obj, "terms")):
        obj = obj(controller)
    return obj


def law_name(law) -> str:
    """A law's name for results: its ``name`` attribute, else its type."""
    name = getattr(law, "name", None)
    return name if isinstance(name, str) and name else type(law).__qualname__
