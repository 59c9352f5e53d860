"""Dotted scenario keys: ``trigger.sigma``, ``followers[2].q0[1]``,
``followers[*].actual.masses``. The one place that parses them and gets
or sets what they address (used by :func:`drake_el.scenario.replace` and
by studies).

A trigger's ``mode`` is a key too (``trigger.mode``) although each mode is
a dataclass of its own (:data:`drake_el.scenario_types.TriggerConfig`):
setting it replaces the trigger by one of the new mode that keeps the keys
both modes have (sigma, a, c, ...).
"""

import dataclasses
import re

from drake_el.scenario_error import ScenarioError
from drake_el.scenario_types import (
    RENAMED_SIMULATION_KEYS,
    TRIGGER_CLASSES,
    TRIGGER_MODES,
    SimulationConfig,
    TriggerMode,
    trigger_with_mode,
)
from drake_el.text import number

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[(?:\*|\d+)\])*)$")
_INDEX = re.compile(r"\[(\*|\d+)\]")
MODE = "mode"
# The older spellings of simulation keys (Drake's SimulatorConfig names
# them otherwise), taken by scenario.replace for their new names.
OLDER_SPELLINGS = {
    f"simulation.{old}": f"simulation.{new}" for old, new in RENAMED_SIMULATION_KEYS.items()
}


def parse_key(key: str) -> list:
    """``followers[*].actual.masses`` -> ['followers', '*', 'actual',
    'masses']: field names (str), list indices (int) and '*' (every
    entry). ScenarioError for a key that is not of that form."""
    if not isinstance(key, str) or not key:
        raise ScenarioError(f"{key!r}: expected a dotted scenario key")
    steps: list = []
    for part in key.split("."):
        m = _PART.match(part)
        if m is None:
            raise ScenarioError(
                f"{key}: not a scenario key (names joined by '.', with [i] or [*] after a list)"
            )
        steps.append(m.group(1))
        steps += [s if s == "*" else int(s) for s in _INDEX.findall(m.group(2))]
    return steps


def join(path: list) -> str:
    """The dotted key of a path: ['followers', 2, 'q0'] -> followers[2].q0."""
    out = ""
    for step in path:
        out += f"[{step}]" if isinstance(step, int) else (f".{step}" if out else step)
    return out


def is_trigger(obj) -> bool:
    """Whether ``obj`` is a trigger (one of the modes' dataclasses)."""
    return type(obj) in TRIGGER_CLASSES.values()


def key_names(obj) -> list[str]:
    """The keys of a section (a dataclass): its fields, and for a trigger
    ``mode`` first."""
    names = [f.name for f in dataclasses.fields(obj)]
    return [MODE, *names] if is_trigger(obj) else names


def other_mode_refusal(key: str, trigger) -> ScenarioError:
    """The refusal of a key the trigger's mode does not have."""
    return ScenarioError(
        f"{key}: not a key of trigger.mode {trigger.mode} "
        f"(its keys: {', '.join(key_names(trigger))})"
    )


def renamed_refusal(key: str) -> ScenarioError:
    """The refusal of an older spelling of a simulation key (``key``: its
    dotted key, ending in the old name)."""
    head, _, old = key.rpartition(".")
    return ScenarioError(
        f"{key}: renamed {head}.{RENAMED_SIMULATION_KEYS[old]} "
        "(the key of Drake's SimulatorConfig); write that instead"
    )


def _is_other_modes_key(obj, name: str) -> bool:
    return is_trigger(obj) and any(
        name in {f.name for f in dataclasses.fields(cls)} for cls in TRIGGER_CLASSES.values()
    )


def locations(scenario, key: str) -> list[list]:
    """The concrete paths (names and indices) that ``key`` addresses in
    ``scenario``; ScenarioError naming the key when a name is not a
    scenario key (or not one of the trigger's mode), an index is past the
    end, or nothing matches."""
    steps = parse_key(key)
    paths = [[]]
    for step in steps:
        new = []
        for path in paths:
            obj = get(scenario, path)
            if isinstance(step, str) and step != "*":
                if not dataclasses.is_dataclass(obj):
                    raise ScenarioError(f"{key}: {join(path) or 'scenario'} has no key {step!r}")
                names = key_names(obj)
                if step not in names:
                    if _is_other_modes_key(obj, step):
                        raise other_mode_refusal(key, obj)
                    if isinstance(obj, SimulationConfig) and step in RENAMED_SIMULATION_KEYS:
                        raise renamed_refusal(join([*path, step]))
                    where = join(path) or "scenario"
                    raise ScenarioError(
                        f"{key}: no such scenario key ({where} has {', '.join(names)})"
                    )
                new.append([*path, step])
                continue
            if not isinstance(obj, list):
                raise ScenarioError(f"{key}: {join(path)} is not a list")
            if step == "*":
                new += [[*path, i] for i in range(len(obj))]
            elif step >= len(obj):
                raise ScenarioError(
                    f"{key}: index {step} is past the end of {join(path)} "
                    f"({len(obj)} entries in the base)"
                )
            else:
                new.append([*path, step])
        paths = new
    if not paths:
        raise ScenarioError(f"{key}: matches nothing in the base scenario (an empty list)")
    return paths


def get(obj, path: list):
    """The value at ``path`` (names and indices) in ``obj``."""
    for step in path:
        obj = obj[step] if isinstance(step, int) else getattr(obj, step)
    return obj


def trigger_mode(value, key: str = "trigger.mode") -> TriggerMode:
    """``value`` (a mode's name) as a TriggerMode, or ScenarioError naming
    ``key`` and the modes."""
    if isinstance(value, str) and value in TRIGGER_MODES:
        return TriggerMode(value)
    raise ScenarioError(f"{key}: {number(value, None)} is not one of {', '.join(TRIGGER_MODES)}")


def set_value(obj, path: list, value) -> None:
    """Sets the value at ``path`` in ``obj`` (in place). A trigger's
    ``mode`` replaces the trigger (in its parent) by one of that mode with
    the keys the two modes share."""
    parent = get(obj, path[:-1])
    last = path[-1]
    if isinstance(last, int):
        parent[last] = value
    elif last == MODE and is_trigger(parent):
        set_value(obj, path[:-1], trigger_with_mode(parent, trigger_mode(value, join(path))))
    else:
        setattr(parent, last, value)


def mode_keys_first(keys) -> list:
    """``keys`` (dotted) with those that set a trigger's mode first, so that
    the other keys of a change apply to the trigger of the new mode."""
    keys = list(keys)
    return sorted(keys, key=lambda k: not (isinstance(k, str) and k.endswith("." + MODE)))


def type_at(root, path: list):
    """The declared type of the key at ``path`` in ``root`` (a Scenario), an
    optional key's type without its None; at a trigger, the class of the
    trigger ``root`` holds (a trigger's ``mode``: str)."""
    import types
    import typing

    def required(tp):
        args = typing.get_args(tp)
        if typing.get_origin(tp) in (typing.Union, types.UnionType) and type(None) in args:
            (tp,) = [a for a in args if a is not type(None)]
        return tp

    tp, obj = type(root), root
    for step in path:
        if isinstance(step, int):
            (tp,) = typing.get_args(tp)
        elif step == MODE and is_trigger(obj):
            tp = str
        else:
            tp = {f.name: f.type for f in dataclasses.fields(tp)}[step]
        tp = required(tp)
        obj = None if obj is None else _child(obj, step)
        if obj is not None and is_trigger(obj):
            tp = type(obj)
    return tp


def _child(obj, step):
    try:
        return obj[step] if isinstance(step, int) else getattr(obj, step, None)
    except (IndexError, TypeError):
        return None


def get_or_default(root, path: list):
    """The value at ``path`` in ``root``; for a key of a trigger whose mode
    does not have it (``trigger.rate`` of a witness trigger), the key's
    default in the modes that have it."""
    parent = get(root, path[:-1])
    last = path[-1]
    if is_trigger(parent) and isinstance(last, str) and last not in key_names(parent):
        for cls in TRIGGER_CLASSES.values():
            if last in {f.name for f in dataclasses.fields(cls)}:
                return getattr(cls(), last)
    return get(parent, [last])
