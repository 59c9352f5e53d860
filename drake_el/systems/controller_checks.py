"""The checks around what a user gives the controller: a trigger law in
place of eq. (10), a stateful trigger law, the dynamic rule's constants.

A law is called on read-only views of its arrays and wrapped so that an
exception, or a value that is not a finite number (or not of its size),
stops the run with a :class:`drake_el.errors.TriggerLawError` naming the
follower, the law and the time.
"""

import dataclasses
import numbers

import numpy as np

from drake_el import control_laws, laws, number_check
from drake_el.errors import ControlLawError, TriggerLawError
from drake_el.keys import is_trigger
from drake_el.names import callable_name, check_call_signature
from drake_el.scenario import (
    DYNAMIC_BOUNDS,
    SWITCHING_KINDS,
    TRIGGER_CLASSES,
    ControllerConfig,
    ScenarioError,
    TriggerConfig,
    dynamic_parameters,
)
from drake_el.scenario_types import TriggerMode, event_keys
from drake_el.systems.arguments import shown


def read_only(array: np.ndarray) -> np.ndarray:
    """A read-only view of ``array``."""
    view = array.view()
    view.flags.writeable = False
    return view


# Trigger laws of drake_el itself: called as they are (no wrapper).
BUILT_IN_TRIGGER_LAWS = (laws.trigger_function, control_laws.relative_trigger_function)


def checked_trigger_law(law, label: str) -> laws.TriggerLaw:
    """Eq. (10) itself when ``law`` is None, a built-in law as it is;
    otherwise ``law`` called on read-only views of its arrays (it cannot
    change the sample), and wrapped so that an exception or a value that is
    not a finite number stops the run with a :class:`TriggerLawError`
    naming the follower, the law and the time."""
    if law is None:
        return laws.trigger_function
    if any(law is b for b in BUILT_IN_TRIGGER_LAWS):
        return law
    if not callable(law):
        raise ScenarioError(
            f"trigger_law: expected a function h(held, current, s, t, params), got {shown(law)}"
        )
    check_call_signature(law, 5, "trigger_law", "h(held, current, s, t, params)")
    name = callable_name(law)

    def checked(held, current, s, t, params):
        try:
            h = law(read_only(held), read_only(current), read_only(s), t, params)
        except Exception as e:
            msg = " ".join(str(e).split())
            raise TriggerLawError(
                f"{label}: the trigger law {name} raised {type(e).__name__} at t = {t:.6g} s: {msg}"
            ) from e
        value = finite_value(h)
        if value is None:
            raise TriggerLawError(
                f"{label}: the trigger law {name} returned {shown(h)} at t = {t:.6g} s; "
                "expected a finite number"
            )
        return value

    return checked


finite_value = number_check.finite_or_none  # a law's h: one finite real number, else None


def checked_stateful_law(law: laws.StatefulTriggerLaw, label: str) -> laws.StatefulTriggerLaw:
    """``law`` with its size and initial value checked, and its functions
    wrapped as :func:`checked_trigger_law` wraps a law (read-only arrays;
    an exception or a value of the wrong shape, or not finite, stops the
    run with a :class:`TriggerLawError`)."""
    size = law.size
    if isinstance(size, bool) or not isinstance(size, numbers.Integral) or not 1 <= size <= 1000:
        raise ScenarioError(
            f"trigger_law.size: expected an integer in [1, 1000], got {shown(size)}"
        )
    try:
        initial = np.array(law.initial, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        initial = None
    if initial is None or initial.size != size or not np.all(np.isfinite(initial)):
        raise ScenarioError(
            f"trigger_law.initial: expected {size} finite numbers, got {shown(law.initial)}"
        )
    for name in ("derivative", "event"):
        fn = getattr(law, name)
        if not callable(fn):
            raise ScenarioError(f"trigger_law.{name}: expected a function, got {shown(fn)}")
        check_call_signature(
            fn, 6, f"trigger_law.{name}", f"{name}(held, current, s, t, params, x)"
        )

    def wrapped(name, fn, convert):
        shown_name = callable_name(fn)

        def call(held, current, s, t, params, x):
            try:
                out = fn(read_only(held), read_only(current), read_only(s), t, params, read_only(x))
            except Exception as e:
                msg = " ".join(str(e).split())
                raise TriggerLawError(
                    f"{label}: the trigger law's {name} {shown_name} raised "
                    f"{type(e).__name__} at t = {t:.6g} s: {msg}"
                ) from e
            value = convert(out)
            if value is None:
                raise TriggerLawError(
                    f"{label}: the trigger law's {name} {shown_name} returned {shown(out)} at "
                    f"t = {t:.6g} s; expected {'a finite number' if name == 'event' else f'{size} finite numbers'}"
                )
            return value

        return call

    def as_rates(out):
        try:
            dx = np.array(out, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            return None
        return dx if dx.size == size and np.all(np.isfinite(dx)) else None

    return laws.StatefulTriggerLaw(
        size=int(size),
        initial=initial,
        derivative=wrapped("derivative", law.derivative, as_rates),
        event=wrapped("event", law.event, finite_value),
    )


def checked_dynamic(
    trigger: TriggerConfig, dynamic: laws.DynamicTriggerParameters | None
) -> laws.DynamicTriggerParameters | None:
    """The dynamic rule's constants in dynamic mode (None otherwise)."""
    if trigger.mode is not TriggerMode.DYNAMIC:
        if dynamic is not None:
            raise ScenarioError(
                f"dynamic: trigger.mode is {trigger.mode}, not dynamic: the constants of the "
                "dynamic rule would have no effect"
            )
        return None
    if dynamic is None:
        sizes = {len(getattr(trigger, name)) for name in DYNAMIC_BOUNDS}
        if sizes != {1}:
            raise ScenarioError(
                "dynamic: trigger.rate, theta, eta0 give one value per follower: pass this "
                "follower's (drake_el.scenario.dynamic_parameters)"
            )
        return dynamic_parameters(trigger, 0)
    if not isinstance(dynamic, laws.DynamicTriggerParameters):
        raise ScenarioError(
            f"dynamic: expected a laws.DynamicTriggerParameters, got {shown(dynamic)}"
        )
    for name, bounds in DYNAMIC_BOUNDS.items():
        value = getattr(dynamic, name)
        try:
            number_check.finite(f"dynamic.{name}", value, **bounds)
        except ScenarioError:
            raise ScenarioError(
                f"dynamic.{name}: {shown(value)} is outside the allowed range"
            ) from None
    return dynamic


def checked_settings(controller: ControllerConfig, trigger: TriggerConfig) -> None:
    """The controller's and the trigger's settings, briefly, for a
    controller built by hand (a scenario's are validated with it): their
    types, every number finite (:mod:`drake_el.number_check`), the sizes
    the controller's state needs (the trigger's period, boundary layer and
    Zeno window > 0, zeno_events >= 2, the dynamic lists not empty). The
    ranges the letter asks for (0 < sigma < 1, ...) are the scenario's."""
    if not isinstance(controller, ControllerConfig):
        raise ScenarioError(f"controller: expected a ControllerConfig, got {shown(controller)}")
    if not is_trigger(trigger):
        classes = ", ".join(cls.__name__ for cls in TRIGGER_CLASSES.values())
        raise ScenarioError(f"trigger: expected one of {classes}, got {shown(trigger)}")
    for section, obj in (("controller", controller), ("trigger", trigger)):
        for f in dataclasses.fields(obj):
            key, value = f"{section}.{f.name}", getattr(obj, f.name)
            if f.type is float:
                number_check.finite(key, value)
            elif f.type is int and (isinstance(value, bool) or not isinstance(value, int)):
                raise ScenarioError(f"{key}: expected an integer, got {shown(value)}")
            elif f.type is str and not isinstance(value, str):
                raise ScenarioError(f"{key}: expected a string, got {shown(value)}")
            elif f.type == list[float]:
                if not isinstance(value, (list, tuple, np.ndarray)) or len(value) == 0:
                    raise ScenarioError(f"{key}: expected a list of numbers, got {shown(value)}")
                for i, v in enumerate(value):
                    number_check.finite(f"{key}[{i}]", v)
    if controller.switching not in SWITCHING_KINDS:
        raise ScenarioError(
            f"controller.switching: {shown(controller.switching)} is not one of "
            + ", ".join(SWITCHING_KINDS)
        )
    number_check.finite(
        "controller.boundary_layer", controller.boundary_layer, low=0.0, low_open=True
    )
    if trigger.mode is TriggerMode.CONTINUOUS:
        return
    events = event_keys(trigger)
    number_check.finite("trigger.period", events.period, low=0.0, low_open=True)
    number_check.finite("trigger.min_interval", events.min_interval, low=0.0)
    number_check.finite("trigger.zeno_window", events.zeno_window, low=0.0, low_open=True)
    if events.zeno_events < 2:
        raise ScenarioError(f"trigger.zeno_events: expected 2 or more, got {events.zeno_events}")


# drake_el's own control laws: used as they are (no wrapper).
BUILT_IN_CONTROL_LAWS = (control_laws.SlidingModeLaw, control_laws.PDConsensusLaw)
MAX_TERMS = 100_000


def checked_control_law(
    law, controller: ControllerConfig, n: int, label: str
) -> tuple[control_laws.ControlLaw, tuple[int, int]]:
    """(the control law, its sizes for ``n`` joints): the law
    ``controller.law`` names when ``law`` is None; a built-in law as it is;
    a user's law with its sizes checked and its ``terms`` and ``control``
    wrapped so that an exception, or arrays of the wrong size or not
    finite, stop the run with a :class:`ControlLawError` naming the
    follower, the law and the time."""
    if law is None:
        law = control_laws.law_for(controller)
    for attr in ("sizes", "terms", "control", "trigger_law"):
        if not callable(getattr(law, attr, None)):
            raise ScenarioError(
                f"control_law: {shown(law)} has no method {attr} (see "
                "drake_el.control_laws.ControlLaw)"
            )
    try:
        sizes = tuple(law.sizes(n))
    except Exception as e:  # a user's code: any error is a refusal
        raise ScenarioError(f"control_law.sizes({n}) raised {type(e).__name__}: {e}") from None
    ok = len(sizes) == 2 and all(
        isinstance(k, numbers.Integral) and not isinstance(k, bool) for k in sizes
    )
    if not ok or not (1 <= sizes[0] <= MAX_TERMS and 0 <= sizes[1] <= MAX_TERMS):
        raise ScenarioError(
            f"control_law.sizes({n}): expected (terms in [1, {MAX_TERMS}], signal in "
            f"[0, {MAX_TERMS}]), got {shown(sizes)}"
        )
    sizes = (int(sizes[0]), int(sizes[1]))
    if type(law) in BUILT_IN_CONTROL_LAWS:
        return law, sizes
    return _WrappedLaw(law, sizes, n, label), sizes


class _WrappedLaw(control_laws.ControlLaw):
    """A user's control law with its results checked (see
    :func:`checked_control_law`)."""

    def __init__(self, law, sizes: tuple[int, int], n: int, label: str):
        self._law, self._sizes, self._n, self._label = law, sizes, n, label
        self.name = control_laws.law_name(law)
        self.needs_current = bool(getattr(law, "needs_current", False))

    def sizes(self, n: int) -> tuple[int, int]:
        return self._sizes

    def trigger_law(self):
        return self._law.trigger_law()

    def _fail(self, what: str, detail: str):
        raise ControlLawError(f"{self._label}: the control law {self.name}'s {what} {detail}")

    def _array(self, what: str, value, size: int) -> np.ndarray:
        try:
            out = np.array(value, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            out = None
        if out is None or out.size != size or not np.all(np.isfinite(out)):
            self._fail(what, f"returned {shown(value)}; expected {size} finite numbers")
        return out

    def terms(self, info):
        try:
            got = self._law.terms(info)
            terms, s = got
        except ControlLawError:
            raise
        except Exception as e:
            self._fail("terms", f"raised {type(e).__name__}: {' '.join(str(e).split())}")
        return (
            self._array("terms", terms, self._sizes[0]),
            self._array("terms (signal s)", s, self._sizes[1]),
        )

    def control(self, held, current):
        try:
            u = self._law.control(read_only(held), read_only(current))
        except Exception as e:
            self._fail("control", f"raised {type(e).__name__}: {' '.join(str(e).split())}")
        return self._array("control", u, self._n)


def checked_arguments(
    *,
    controller: ControllerConfig,
    trigger: TriggerConfig,
    trigger_gain: float,
    label: str,
    trigger_law,
    unrestricted_update_at_every_check: bool,
    fast_path: bool,
    dynamic: laws.DynamicTriggerParameters | None,
    control_law=None,
    num_joints: int = 2,
) -> tuple:
    """The controller's arguments checked (see
    EventTriggeredSlidingModeController.__init__), in one place.

    Returns:
        (the stateful law, checked, or None; the trigger law, checked: the
        control law's own (eq. (10) for the letter's) when none is given or
        the law is stateful; the dynamic rule's constants in dynamic mode,
        else None; the control law, checked; its sizes).

    Raises:
        ValueError: An argument is refused (a ScenarioError, itself a
            ValueError, for all but ``trigger_gain``).
    """
    checked_settings(controller, trigger)  # briefly: a scenario's were validated
    try:
        number_check.positive("trigger_gain", trigger_gain)
    except ScenarioError:
        raise ValueError(
            f"trigger_gain: ||WH|| / k_m must be finite and > 0, got {shown(trigger_gain)}"
        ) from None
    if not isinstance(label, str) or not label:  # as arguments.checked_name
        raise ScenarioError(f"label: expected a non-empty string, got {shown(label)}")
    if not isinstance(fast_path, bool):
        raise ScenarioError(f"fast_path: expected True or False, got {shown(fast_path)}")
    if not isinstance(unrestricted_update_at_every_check, bool):
        raise ScenarioError(
            "unrestricted_update_at_every_check: expected True or False, "
            f"got {shown(unrestricted_update_at_every_check)}"
        )
    if trigger_law is not None and trigger.mode is TriggerMode.CONTINUOUS:
        raise ScenarioError(
            "trigger_law: trigger.mode is continuous (nothing is held, no event): "
            "a trigger law would have no effect"
        )
    stateful = None
    if isinstance(trigger_law, laws.StatefulTriggerLaw):
        if trigger.mode is not TriggerMode.WITNESS and trigger.mode is not TriggerMode.PERIODIC:
            raise ScenarioError(
                f"trigger_law: a StatefulTriggerLaw needs trigger.mode witness or periodic, "
                f"not {trigger.mode}"
            )
        stateful = checked_stateful_law(trigger_law, label)
        trigger_law = None
    law, sizes = checked_control_law(control_law, controller, num_joints, label)
    if trigger_law is None:
        trigger_law = law.trigger_law()
    if trigger_law is laws.trigger_function and sizes[0] != 5 * num_joints:
        raise ScenarioError(
            f"trigger_law: eq. (10) weighs the five terms of eq. (9) (5 x {num_joints}); "
            f"the control law {control_laws.law_name(law)} holds {sizes[0]}: use the "
            "relative trigger (drake_el.control_laws.relative_trigger_function) or your own"
        )
    return (
        stateful,
        checked_trigger_law(trigger_law, label),
        checked_dynamic(trigger, dynamic),
        law,
        sizes,
    )
