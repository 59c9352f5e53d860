"""The one check of a number drake_el is given: a scenario's value, a run's
``t_final``, a command-line flag, the argument of a LeafSystem built by
hand, a value a user's law returns during a run. Every refusal is one
ScenarioError naming the key (and the allowed range).
"""

import math

import numpy as np

from drake_el.scenario_error import ScenarioError
from drake_el.text import number
from drake_el.yaml_rules import HugeYamlInt

# Real scalars: Python's and NumPy's (not bool).
REAL_TYPES = (int, float, np.integer, np.floating)

# The shortest period of a zero-order hold or a periodic check (trigger.period,
# observer.period if > 0) [s].
MIN_PERIOD = 1.0e-5


def is_real(value) -> bool:
    """Whether ``value`` is one real scalar (Python or NumPy, not a bool)."""
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, REAL_TYPES)


def refuse_huge(key: str, value) -> None:
    """An int too large for a float (math.isfinite and float() raise
    OverflowError on it) is refused as not finite."""
    if isinstance(value, HugeYamlInt):
        raise ScenarioError(f"{key}: too large, got {value!r}")
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            float(value)
        except OverflowError:
            raise ScenarioError(
                f"{key}: must be finite, got {number(value, None)} (too large for a float)"
            ) from None


def finite(key: str, value, *, low=None, high=None, low_open=False, high_open=False) -> float:
    """``value`` as a float when it is a finite real number within the
    bounds (``low`` / ``high``, closed unless ``low_open`` / ``high_open``);
    else ScenarioError naming ``key``: "expected a number", "must be
    finite", or "is outside the allowed range [lo, hi)"."""
    if not is_real(value):
        raise ScenarioError(f"{key}: expected a number, got {number(value, None)}")
    refuse_huge(key, value)
    if not math.isfinite(value):
        raise ScenarioError(f"{key}: must be finite, got {value!r}")
    bad = False
    if low is not None:
        bad |= value <= low if low_open else value < low
    if high is not None:
        bad |= value >= high if high_open else value > high
    if bad:
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        lb = "(" if low_open or low is None else "["
        hb = ")" if high_open or high is None else "]"
        raise ScenarioError(
            f"{key}: {number(value, None)} is outside the allowed range {lb}{lo}, {hi}{hb}"
        )
    return float(value)


def positive(key: str, value) -> float:
    """``value`` as a float when it is a finite number > 0 (:func:`finite`);
    else ScenarioError "{key}: must be a finite number > 0, got ..." (a
    run's ``t_final`` and ``chunk``, a command line's times)."""
    try:
        return finite(key, value, low=0.0, low_open=True)
    except ScenarioError:
        if not is_real(value):
            raise ScenarioError(f"{key}: expected a number, got {value!r}") from None
        try:
            float(value)
        except OverflowError:
            raise ScenarioError(
                f"{key}: must be a finite number > 0, got an integer too large for a float"
            ) from None
        raise ScenarioError(f"{key}: must be a finite number > 0, got {value!r}") from None


def period_or_zero(key: str, value) -> float:
    """0 (continuous) or a zero-order-hold period >= MIN_PERIOD."""
    period = finite(key, value, low=0.0)
    if 0.0 < period < MIN_PERIOD:
        raise ScenarioError(f"{key}: {period!r} is neither 0 nor >= {MIN_PERIOD:g}")
    return period


def finite_or_none(value) -> float | None:
    """``value`` as a float when it is one finite real number (a Python or
    NumPy scalar, or a 0-d array), else None: for the values a user's
    function returns during a run (the caller says what is wrong)."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    try:
        return finite("", value)
    except ScenarioError:
        return None
