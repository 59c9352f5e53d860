"""A study file -> its cases: a full-factorial grid and Monte Carlo draws
over a base scenario, each case with a stable id.

A study file is YAML, read with the scenario files' rules::

    base: letter.yaml            # a scenario file (relative to this file), or a mapping
    t_final: 20.0                # default: the base's
    grid:                        # full factorial; values replace the base's
      trigger.sigma: [0.1, 0.3, 0.6]
      followers[*].actual.masses: [[1.0, 1.0], [1.5, 1.5]]
    random:                      # Monte Carlo draws (every grid point gets the same draws)
      samples: 64
      seed: 1
      draws:
        followers[*].actual.masses: {distribution: uniform, low: -0.3, high: 0.3, apply: relative}
        followers[*].disturbance[*][*].phase: {distribution: uniform, low: 0.0, high: 6.2832}
        followers[*].q0: {distribution: normal, mean: 0.0, std: 0.1, apply: offset}
    keep: {trajectories: false, events: false, figures: false}
    consensus_tolerance: 0.05    # rad: max |q_i - q_0| over the last 10 % of a run

A key is a dotted scenario key; ``[i]`` picks one entry of a list and
``[*]`` every entry. A draw on a list of numbers draws each entry on its
own. ``apply``: ``value`` (the draw is the value), ``relative`` (base x
(1 + draw)) or ``offset`` (base + draw). Library code: no printing.

Note: this module must not use ``from __future__ import annotations``:
``drake_el.scenario.from_yaml`` reads the field types at run time.
"""

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_el.files import plain
from drake_el.keys import get as _get
from drake_el.keys import is_trigger, locations, parse_key, type_at
from drake_el.keys import join as _join
from drake_el.keys import set_value as _set
from drake_el.scenario import (
    Scenario,
    ScenarioError,
    check_yaml_structure,
    from_yaml,
    load_scenario,
    read_text_file,
    read_yaml,
    to_dict,
    validate,
)
from drake_el.scenario_types import TRIGGER_MODES, TriggerConfig, TriggerMode, trigger_with_mode
from drake_el.text import shown

DISTRIBUTIONS = ("uniform", "normal")
APPLY_KINDS = ("value", "relative", "offset")
MAX_CASES = 100_000
MAX_SAMPLES = 100_000
# A truncated normal must keep at least this much probability between its
# bounds (rejection sampling draws about 1 / mass candidates per value).
MIN_TRUNCATED_MASS = 1e-3
# An unbounded side of a distribution is probed at this value: any value a
# normal can draw lies between it and the mean.
UNBOUNDED_PROBE = 1e300


@dataclass
class Distribution:
    """One Monte Carlo draw: ``uniform`` on [low, high], or ``normal``
    (mean, std), truncated to [low, high] where those are given; ``apply``
    says how the draw becomes the value (``value``, ``relative``: base x
    (1 + draw), ``offset``: base + draw)."""

    distribution: str = "uniform"
    apply: str = "value"
    low: float | None = None
    high: float | None = None
    mean: float = 0.0
    std: float = 1.0


@dataclass
class RandomDraws:
    """``samples`` draws of every key of ``draws`` from ``seed``."""

    samples: int = 0
    seed: int = 0
    draws: dict[str, Distribution] = field(default_factory=dict)


@dataclass
class Keep:
    """What each case's folder holds beyond its summary.json."""

    trajectories: bool = False
    events: bool = False
    figures: bool = False


@dataclass
class StudySettings:
    """The study file's keys but ``base`` and ``grid`` (read on their own:
    a scenario, and values of any type)."""

    t_final: float | None = None
    random: RandomDraws = field(default_factory=RandomDraws)
    keep: Keep = field(default_factory=Keep)
    consensus_tolerance: float = 0.05


STUDY_KEYS = ("base", "grid", *(f.name for f in dataclasses.fields(StudySettings)))


@dataclass
class Study:
    """A loaded study: its base scenario, grid and settings. ``source``
    is the study as plain data (for study.json)."""

    base: Scenario
    grid: dict
    settings: StudySettings
    source: dict


@dataclass
class StudyCase:
    """One generated case: its stable ``case_id``, the scenario, and the
    values it varies (key -> value; a sample's draws under their concrete
    keys)."""

    case_id: str
    scenario: Scenario
    varied: dict
    grid_point: int
    sample: int | None


# ------------------------------------------------------------------ keys


# ------------------------------------------------------------------ loading


def load_study(filename=None, *, data: str | None = None) -> Study:
    """Reads and checks a study file (or YAML text ``data``; a relative
    ``base`` file is then relative to the current folder). Every case is
    generated and validated later, by :func:`study_cases`."""

    if (filename is None) == (data is None):
        raise ScenarioError("load_study: give a study file or YAML data")
    if filename is not None:
        if not isinstance(filename, (str, os.PathLike)):
            raise ScenarioError(f"study: expected a file name, got {type(filename).__name__}")
        where = str(filename)
        data = read_text_file(filename, "study")
        folder = Path(filename).parent
    else:
        if not isinstance(data, str):
            raise ScenarioError(f"data: expected YAML text (str), got {type(data).__name__}")
        where, folder = "<study>", Path.cwd()
    raw = read_yaml(where, data)
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: expected a mapping of {', '.join(STUDY_KEYS)}")
    for k in raw:
        if k not in STUDY_KEYS:
            raise ScenarioError(f"{where}: {k}: unknown key (allowed: {', '.join(STUDY_KEYS)})")
    base = _load_base(raw.get("base"), folder, where)
    grid = _checked_grid(raw.get("grid", {}), where)
    rest = {k: v for k, v in raw.items() if k not in ("base", "grid")}
    try:
        check_yaml_structure(StudySettings, rest, "", from_yaml=True)  # types, dotted keys
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from None
    settings = from_yaml(StudySettings, rest)  # the document read once
    _check_settings(settings, where)
    if not grid and settings.random.samples == 0:
        raise ScenarioError(f"{where}: grid and random: the study varies nothing (give either)")
    return Study(base=base, grid=grid, settings=settings, source=plain(raw))


def _load_base(base, folder: Path, where: str) -> Scenario:
    if base is None:
        return load_scenario()
    if isinstance(base, str):
        path = Path(base)
        path = path if path.is_absolute() else folder / path
        try:
            return load_scenario(path)
        except ScenarioError as e:
            raise ScenarioError(f"{where}: base: {e}") from None
    if isinstance(base, dict):
        try:
            # Model files of an inline base are relative to the study file.
            return load_scenario(data=json.dumps(base), folder=folder)
        except ScenarioError as e:
            raise ScenarioError(f"{where}: base: {str(e).removeprefix('<yaml>: ')}") from None
    raise ScenarioError(f"{where}: base: expected a scenario file name or a mapping")


def _checked_grid(grid, where: str) -> dict:
    if not isinstance(grid, dict):
        raise ScenarioError(f"{where}: grid: expected a mapping of scenario keys to lists")
    for key, values in grid.items():
        parse_key(key)
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"{where}: grid.{key}: expected a non-empty list of values")
    return grid


def _check_settings(settings: StudySettings, where: str) -> None:
    t = settings.t_final
    if t is not None and not (math.isfinite(t) and t > 0):
        raise ScenarioError(f"{where}: t_final: must be a finite number > 0, got {t!r}")
    tol = settings.consensus_tolerance
    if not (math.isfinite(tol) and tol > 0):
        raise ScenarioError(f"{where}: consensus_tolerance: must be finite and > 0, got {tol!r}")
    rnd = settings.random
    if not 0 <= rnd.samples <= MAX_SAMPLES:
        raise ScenarioError(f"{where}: random.samples: {rnd.samples} is outside [0, {MAX_SAMPLES}]")
    if rnd.seed < 0:
        raise ScenarioError(f"{where}: random.seed: expected an integer >= 0, got {rnd.seed}")
    if rnd.samples and not rnd.draws:
        raise ScenarioError(f"{where}: random.draws: samples without a key to draw")
    if rnd.draws and not rnd.samples:
        raise ScenarioError(f"{where}: random.samples: draws need samples >= 1")
    for key, dist in rnd.draws.items():
        parse_key(key)
        _check_distribution(dist, f"{where}: random.draws.{key}")


def _check_distribution(d: Distribution, key: str) -> None:
    if d.distribution not in DISTRIBUTIONS:
        raise ScenarioError(
            f"{key}.distribution: {d.distribution!r} is not one of {', '.join(DISTRIBUTIONS)}"
        )
    if d.apply not in APPLY_KINDS:
        raise ScenarioError(f"{key}.apply: {d.apply!r} is not one of {', '.join(APPLY_KINDS)}")
    for name in ("low", "high", "mean", "std"):
        v = getattr(d, name)
        if v is not None and not math.isfinite(v):
            raise ScenarioError(f"{key}.{name}: must be finite, got {v!r}")
    if d.distribution == "uniform":
        if d.low is None or d.high is None:
            raise ScenarioError(f"{key}: a uniform distribution needs low and high")
        if not d.low < d.high:
            raise ScenarioError(f"{key}: low must be below high, got [{d.low!r}, {d.high!r}]")
        return
    if not d.std > 0:
        raise ScenarioError(f"{key}.std: must be > 0, got {d.std!r}")
    lo = -math.inf if d.low is None else d.low
    hi = math.inf if d.high is None else d.high
    if not lo < hi:
        raise ScenarioError(f"{key}: low must be below high, got [{d.low!r}, {d.high!r}]")
    if _normal_mass(d.mean, d.std, lo, hi) < MIN_TRUNCATED_MASS:
        raise ScenarioError(
            f"{key}: [low, high] holds less than {MIN_TRUNCATED_MASS:g} of the normal's "
            "probability; move the bounds towards the mean"
        )


def _normal_mass(mean: float, std: float, lo: float, hi: float) -> float:
    def cdf(x: float) -> float:
        return 0.5 * (1.0 + math.erf((x - mean) / (std * math.sqrt(2.0))))

    return cdf(hi) - cdf(lo)


# ------------------------------------------------------------------- cases


def _merged(base, value):
    """``value`` (plain data) over ``base`` (plain data): a mapping's keys
    replace the base mapping's, recursively; anything else replaces."""
    if isinstance(base, dict) and isinstance(value, dict):
        out = dict(base)
        for k, v in value.items():
            out[k] = _merged(base.get(k), v)
        return out
    return copy.deepcopy(value)


def _holds_sections(tp) -> bool:
    """Whether values of type ``tp`` hold scenario sections (dataclasses)."""
    import typing

    if dataclasses.is_dataclass(tp):
        return True
    return any(_holds_sections(a) for a in typing.get_args(tp))


def _holds_instances(value) -> bool:
    if dataclasses.is_dataclass(value):
        return True
    if isinstance(value, dict):
        return any(_holds_instances(v) for v in value.values())
    return isinstance(value, list) and any(_holds_instances(v) for v in value)


def typed_value(base, tp, value, key: str, where: str = ""):
    """A grid value as the scenario holds it at a key of type ``tp`` whose
    base value is ``base``: a mapping for a section (``observer: {order:
    1, gains: [20]}``, ``followers[0].actual: {masses: [1, 1]}``) is merged
    over the base's section, its keys checked against the section's; a
    list of mappings (``followers``, sinusoids) gives entries of their own
    (the section's defaults under the mapping's keys), as a scenario file
    does. Values of other keys, and sections given as dataclasses, are
    taken as they are (validation checks them).
    ScenarioError, in the scenario's keys (``key`` the value's, after
    ``where``), for a mapping that does not fit."""
    if not _holds_sections(tp) or _holds_instances(value):
        return copy.deepcopy(value)
    if is_trigger(base) and isinstance(value, dict):  # its mode may change
        tp = TriggerConfig
        if isinstance(value.get("mode"), str) and value["mode"] in TRIGGER_MODES:
            base = trigger_with_mode(base, TriggerMode(value["mode"]))
        value = _merged(to_dict(base), value)
    elif (
        dataclasses.is_dataclass(tp) and isinstance(value, dict) and dataclasses.is_dataclass(base)
    ):
        value = _merged(plain(dataclasses.asdict(base)), value)
    try:
        check_yaml_structure(tp, value, key, from_yaml=True)
    except ScenarioError as e:
        raise ScenarioError(f"{where}{e}") from None
    return from_yaml(tp, value)


def case_id(scenario: Scenario) -> str:
    """A stable id of a case: 12 hex digits of the SHA-256 of its scenario
    (every key, t_final included; optional keys left out when unset) as
    canonical JSON. The same scenario gives the same id on every machine
    and run."""
    text = json.dumps(
        _without_none(plain(to_dict(scenario))), sort_keys=True, separators=(",", ":")
    )
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _without_none(data):
    """``data`` without the mapping entries that are None (optional keys
    left out), so that a new optional scenario key keeps every id."""
    if isinstance(data, dict):
        return {k: _without_none(v) for k, v in data.items() if v is not None}
    if isinstance(data, list):
        return [_without_none(v) for v in data]
    return data


def _draw(d: Distribution, rng: np.random.Generator, count: int) -> np.ndarray:
    if d.distribution == "uniform":
        return rng.uniform(d.low, d.high, size=count)
    lo = -math.inf if d.low is None else d.low
    hi = math.inf if d.high is None else d.high
    out = np.empty(0)
    while out.size < count:  # rejection: the bounds keep >= MIN_TRUNCATED_MASS
        x = rng.normal(d.mean, d.std, size=2 * count)
        out = np.concatenate((out, x[(x >= lo) & (x <= hi)]))
    return out[:count]


def _applied(d: Distribution, base, draw):
    if d.apply == "relative":
        return base * (1.0 + draw)
    if d.apply == "offset":
        return base + draw
    return draw


def _number_slots(scenario: Scenario, key: str) -> list[tuple[list, float]]:
    """The numbers ``key`` addresses: (concrete path, base value) each; a
    list of numbers counts entry by entry."""
    slots = []
    for path in locations(scenario, key):
        value = _get(scenario, path)
        if isinstance(value, list):
            items = [([*path, i], v) for i, v in enumerate(value)]
        else:
            items = [(path, value)]
        for p, v in items:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ScenarioError(f"random.draws.{key}: {_join(p)} is not a number")
            slots.append((p, float(v)))
    if not slots:
        raise ScenarioError(f"random.draws.{key}: addresses no number in the base scenario")
    return slots


def _probe_support(base: Scenario, key: str, d: Distribution, slots) -> None:
    """Refuses a distribution that can draw a value the scenario refuses:
    each end of its support (an unbounded side at +-UNBOUNDED_PROBE) is
    put in every slot of ``key`` and the scenario validated."""
    ends = {
        "low": -UNBOUNDED_PROBE if d.low is None else d.low,
        "high": UNBOUNDED_PROBE if d.high is None else d.high,
    }
    for side, end in ends.items():
        s = copy.deepcopy(base)
        for path, value in slots:
            with np.errstate(over="ignore"):
                _set(s, path, float(_applied(d, value, end)))
        try:
            validate(s)
        except ScenarioError as e:
            bound = (
                f"{side} {end:g}"
                if getattr(d, side) is not None
                else f"no {side} bound (a normal can draw any value)"
            )
            raise ScenarioError(
                f"random.draws.{key}: can draw invalid values ({bound}): {e}"
            ) from None


def varies_t_final(study: Study) -> str | None:
    """The study key that varies ``t_final`` (``grid.t_final`` or
    ``random.draws.t_final``), or None when every case has one horizon."""
    for where, keys in (("grid", study.grid), ("random.draws", study.settings.random.draws)):
        for key in keys:
            if parse_key(key) == ["t_final"]:
                return f"{where}.{key}"
    return None


def study_cases(study: Study, t_final: float | None = None) -> list[StudyCase]:
    """Every case of ``study``: each grid point (the base alone without a
    grid) with each random sample (none without draws), at ``t_final``
    (default: the study's, else the base's; a grid or draws over
    ``t_final`` give each case its own, and then ``t_final`` is refused).
    Every case is validated; ScenarioError names the key and the case.
    Deterministic: the same study and seed give the same cases and ids."""
    base = copy.deepcopy(study.base)
    varying = varies_t_final(study)
    if varying is not None and t_final is not None:
        raise ScenarioError(
            f"t_final: {varying} gives each case its own horizon; one for every case "
            "(--t-final) is refused: leave it out"
        )
    if varying is not None and study.settings.t_final is not None:
        raise ScenarioError(
            f"t_final: {varying} gives each case its own horizon; leave the study's t_final out"
        )
    horizon = t_final if t_final is not None else study.settings.t_final
    if horizon is not None:
        base.t_final = float(horizon)
    grid_keys = list(study.grid)
    for key in grid_keys:
        try:
            locations(base, key)
        except ScenarioError as e:
            raise ScenarioError(f"grid.{e}") from None
    sizes = [len(study.grid[k]) for k in grid_keys]
    rnd = study.settings.random
    total = math.prod(sizes) * max(1, rnd.samples)
    if total > MAX_CASES:
        raise ScenarioError(f"grid and random: {total} cases, more than {MAX_CASES}")
    draws = _raw_draws(base, rnd)

    cases, seen = [], {}
    for g, values in enumerate(itertools.product(*(study.grid[k] for k in grid_keys))):
        point = copy.deepcopy(base)
        varied = dict(zip(grid_keys, values))
        label = ", ".join(f"{k} = {shown(v)}" for k, v in varied.items())
        for key, value in varied.items():
            for path in locations(point, key):
                _set(
                    point,
                    path,
                    typed_value(
                        _get(point, path),
                        type_at(point, path),
                        value,
                        f"grid.{_join(path)}",
                        f"case grid point {g} ({label}): ",
                    ),
                )
        try:
            _validated(point, f"grid point {g}" + (f" ({label})" if label else ""))
        except ScenarioError as e:
            if "observer.order" in grid_keys and "observer.gains" in str(e):
                raise ScenarioError(
                    f"{e}; vary the observer as a whole instead, e.g. grid: "
                    "{observer: [{order: 1, gains: [20]}, {order: 2, gains: [20, 100]}]}"
                ) from None
            raise
        slots = {}
        for key, d in rnd.draws.items() if draws else ():
            slots[key] = _number_slots(point, key)
            _probe_support(point, key, d, slots[key])
        for sample, sample_draws in enumerate(draws) if draws else [(None, {})]:
            s = copy.deepcopy(point)
            row = dict(varied)
            for key, x in sample_draws.items():
                d = rnd.draws[key]
                if len(x) != len(slots[key]):
                    raise ScenarioError(
                        f"random.draws.{key}: grid point {g} ({label}) has "
                        f"{len(slots[key])} numbers there, the base {len(x)}"
                    )
                for (path, value), xi in zip(slots[key], x):
                    v = float(_applied(d, value, xi))
                    _set(s, path, v)
                    row[_join(path)] = v
            where = f"grid point {g}" + ("" if sample is None else f", sample {sample}")
            if sample is not None:
                _validated(s, where + (f" ({label})" if label else ""))
            cid = case_id(s)
            if cid in seen:
                raise ScenarioError(
                    f"grid: {where} is the same scenario as {seen[cid]} (a value given twice)"
                )
            seen[cid] = where
            cases.append(StudyCase(cid, s, row, g, sample))
    return cases


def _validated(s: Scenario, where: str) -> None:
    try:
        validate(s)
    except ScenarioError as e:
        raise ScenarioError(f"case {where}: {e}") from None


def _raw_draws(base: Scenario, rnd: RandomDraws) -> list[dict]:
    """Per sample, {key: the draws of its numbers}, in the file's order,
    from one generator seeded with ``rnd.seed``: every grid point gets the
    same draws (common random numbers), applied to its own values."""
    if not rnd.samples:
        return []
    counts = {key: len(_number_slots(base, key)) for key in rnd.draws}
    rng = np.random.default_rng(rnd.seed)
    return [
        {key: _draw(d, rng, counts[key]) for key, d in rnd.draws.items()}
        for _ in range(rnd.samples)
    ]


__all__ = [
    "Distribution",
    "Keep",
    "RandomDraws",
    "Study",
    "StudyCase",
    "StudySettings",
    "case_id",
    "load_study",
    "typed_value",
    "varies_t_final",
    "locations",
    "parse_key",
    "study_cases",
]
