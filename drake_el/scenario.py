"""Scenario: every setting of a run, as typed dataclasses loaded from YAML.

The defaults are the letter's simulation (Sec. "Simulation"), completed with
the choices recorded in the README where the letter is silent (Fig. 2's
graph, the arms' parameters). :func:`validate` is the one place where values
are checked; it raises :class:`ScenarioError` with a one-line message naming
the offending key and the allowed range.

Note: this module must not use ``from __future__ import annotations``:
:func:`from_yaml` reads the field types at run time.
"""

import copy
import dataclasses
import os
from pathlib import Path

import numpy as np
import yaml

from drake_el import keys, number_check
from drake_el.network_laws import MAX_OUTBOX, outbox_size
from drake_el.scenario_error import ScenarioError  # defined apart: robot_files raises it too
from drake_el.scenario_types import (  # noqa: F401 (the dataclasses, re-exported)
    HALF_PI,
    INTEGRATORS,
    LETTER_ACTUAL_MASSES,
    LETTER_DISTURBANCES,
    RENAMED_SIMULATION_KEYS,
    ROBOT_ACTUATIONS,
    SWITCHING_KINDS,
    TRANSMIT_MODES,
    TRIGGER_CLASSES,
    TRIGGER_MODES,
    ArmParameters,
    ContinuousTrigger,
    ControllerConfig,
    DynamicTrigger,
    FollowerConfig,
    GraphConfig,
    GraphPhase,
    LeaderConfig,
    NetworkConfig,
    ObserverConfig,
    PeriodicTrigger,
    RobotFile,
    Scenario,
    SimulationConfig,
    Sinusoid,
    StopKind,
    TriggerConfig,
    TriggerMode,
    WitnessTrigger,
    letter_followers,
    trigger_keys,
    trigger_with_mode,
)
from drake_el.text import number
from drake_el.yaml_rules import HugeYamlInt, parse, read_text_file  # noqa: F401 (read_text_file re-exported)

# ---------------------------------------------------------------- validation


# The one number check (drake_el.number_check), under the names this
# module's validators use.
_finite = number_check.finite
_refuse_huge = number_check.refuse_huge


def _vector(key: str, values, size: int | None = None, **bounds) -> np.ndarray:
    if not isinstance(values, (list, tuple, np.ndarray)):
        raise ScenarioError(f"{key}: expected a list of numbers, got {number(values, None)}")
    if size is not None and len(values) != size:
        raise ScenarioError(f"{key}: expected {size} values, got {len(values)}")
    return np.array([_finite(f"{key}[{i}]", v, **bounds) for i, v in enumerate(values)])


def _choice(key: str, value, allowed) -> str:
    if value not in allowed:
        raise ScenarioError(f"{key}: {number(value, None)} is not one of {', '.join(allowed)}")
    return value


# Ranges drake_el is built and tested for. Wider values are refused, not
# simulated: they make M-hat ill-conditioned or the run far too long.
MASS_RANGE = (1.0e-4, 1.0e4)  # kg
LENGTH_RANGE = (1.0e-3, 1.0e3)  # m
GRAVITY_RANGE = (0.0, 1.0e3)  # m/s^2
WEIGHT_RANGE = (1.0e-6, 1.0e6)  # a non-zero a_ij or b_i
MIN_PERIOD = number_check.MIN_PERIOD  # s: trigger.period, observer.period (if > 0)
MIN_LOG_PERIOD = 1.0e-4  # s
MASS_SCALE_RANGE = (1.0e-3, 1.0e3)  # robot.mass_scale
MAX_ZENO_EVENTS = 10_000
MAX_OBSERVER_ORDER = 10
# Followers of a scenario: Lemma 1's algebra is dense (eigen-decompositions
# of N x N matrices), and each follower is a MultibodyPlant of its own.
MAX_FOLLOWERS = 1024  # the letter's HODO has m = 1..3
# Joints per arm (the letter's arms have 2; 7 admits a 7-joint robot arm
# through arm_factory). Property 2's search grows about 1.6-2x per joint:
# 15 s per distinct nominal arm of 6 joints, 18-25 s of 7, 40 s of 8.
JOINTS_RANGE = (1, 7)
# Sinusoids of the leader and of tau*: |amplitude| and |offset| up to 1e6
# (rad; N m), |frequency| up to 1e4 rad/s (beyond what a 1 ms sample sees).
# The theory report's bounds raise them to powers up to the observer's
# order + 2: wider values overflowed.
SIGNAL_MAX = 1.0e6
FREQUENCY_MAX = 1.0e4  # rad/s


def _check_structure(tp, value, key: str, *, from_yaml: bool = False) -> None:
    """``value`` has the declared type ``tp`` (dataclasses, lists, numbers,
    strings), recursively, so that the range checks never meet a wrong type
    (a section set to None, a list of floats for sinusoids...). With
    ``from_yaml`` a dataclass is a mapping of its fields (the raw YAML), and
    unknown keys are refused."""
    import types
    import typing

    name = key or "scenario"
    if tp == TriggerConfig:
        _check_trigger_structure(value, key, from_yaml)
    elif dataclasses.is_dataclass(tp):
        fields = {f.name: f.type for f in dataclasses.fields(tp)}
        if from_yaml:
            if not isinstance(value, dict):
                raise ScenarioError(f"{name}: expected a mapping, got {number(value, None)}")
            items = value.items()
        elif isinstance(value, tp):
            items = ((k, getattr(value, k)) for k in fields)
        else:
            raise ScenarioError(f"{name}: expected a {tp.__name__}, got {number(value, None)}")
        for k, v in items:
            k_text = str(k) if len(str(k)) <= 80 else number(str(k), None)
            sub = f"{key}.{k_text}" if key else k_text
            if k not in fields:
                if tp is SimulationConfig and k in RENAMED_SIMULATION_KEYS:
                    raise keys.renamed_refusal(sub)
                raise ScenarioError(f"{sub}: unknown key (allowed: {', '.join(fields)})")
            _check_structure(fields[k], v, sub, from_yaml=from_yaml)
    elif typing.get_origin(tp) in (typing.Union, types.UnionType):  # Optional[X]
        if value is not None:
            (inner,) = [a for a in typing.get_args(tp) if a is not type(None)]
            _check_structure(inner, value, key, from_yaml=from_yaml)
    elif typing.get_origin(tp) is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{name}: expected a mapping, got {number(value, None)}")
        _, item = typing.get_args(tp)
        for k, v in value.items():
            if not isinstance(k, str):
                raise ScenarioError(f"{name}: expected names as keys, got {number(k, None)}")
            _check_structure(item, v, f"{key}.{k}" if key else k, from_yaml=from_yaml)
    elif tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{name}: expected true or false, got {number(value, None)}")
    elif typing.get_origin(tp) is list:
        if not isinstance(value, list):
            raise ScenarioError(f"{name}: expected a list, got {number(value, None)}")
        (item,) = typing.get_args(tp)
        if item is float and all(type(v) is float for v in value):
            return  # every item passes the float branch below (a graph's rows: N^2 items)
        for i, v in enumerate(value):
            _check_structure(item, v, f"{key}[{i}]", from_yaml=from_yaml)
    elif tp is float:
        _refuse_huge(name, value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{name}: expected a number, got {number(value, None)}")
    elif tp is int:
        if isinstance(value, HugeYamlInt):
            _refuse_huge(name, value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{name}: expected an integer, got {number(value, None)}")
    elif tp is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{name}: expected a string, got {number(value, None)}")


check_yaml_structure = _check_structure  # for the other YAML files (study files)


def _check_trigger_structure(value, key: str, from_yaml: bool) -> None:
    """A trigger: one of the modes' dataclasses, or from YAML a mapping
    whose ``mode`` (default witness) chooses the keys it may have."""
    name = key or "trigger"
    if not from_yaml:
        if not keys.is_trigger(value):
            classes = ", ".join(cls.__name__ for cls in TRIGGER_CLASSES.values())
            raise ScenarioError(f"{name}: expected one of {classes}, got {number(value, None)}")
        _check_structure(type(value), value, key)
        return
    if not isinstance(value, dict):
        raise ScenarioError(f"{name}: expected a mapping, got {number(value, None)}")
    mode = value.get("mode", TriggerMode.WITNESS.value)
    if not isinstance(mode, str):
        raise ScenarioError(f"{name}.mode: expected a string, got {number(mode, None)}")
    cls = TRIGGER_CLASSES[keys.trigger_mode(mode, f"{name}.mode")]
    rest = {k: v for k, v in value.items() if k != "mode"}
    for k in rest:
        if k in trigger_keys(cls.mode):
            continue
        if any(k in trigger_keys(m) for m in TriggerMode):
            raise keys.other_mode_refusal(f"{name}.{k}", cls())
        k_text = str(k) if len(str(k)) <= 80 else number(str(k), None)
        raise ScenarioError(
            f"{name}.{k_text}: unknown key (allowed: {', '.join(trigger_keys(cls.mode))})"
        )
    _check_structure(cls, rest, key, from_yaml=True)


def _weight(key: str, value) -> float:
    """A graph weight: 0 (no edge) or in WEIGHT_RANGE."""
    value = _finite(key, value)
    lo, hi = WEIGHT_RANGE
    if value != 0.0 and not (lo <= value <= hi):
        what = "negative weight" if value < 0 else "weight"
        raise ScenarioError(f"{key}: {what} {number(value, None)} (allowed: 0 or [{lo:g}, {hi:g}])")
    return value


def validate_num_joints(key: str, count: int) -> int:
    """``count`` joints, within JOINTS_RANGE (the arms, the leader, tau*)."""
    lo, hi = JOINTS_RANGE
    if not lo <= count <= hi:
        raise ScenarioError(f"{key}: expected {lo} to {hi} joints, got {count}")
    return count


def validate_arm(
    arm: ArmParameters, key: str = "arm", num_joints: int | None = None, why: str = ""
) -> ArmParameters:
    """Checks one arm's parameters (one mass and one length per link, as many
    links as ``num_joints`` when given, within JOINTS_RANGE; values in
    MASS_RANGE, LENGTH_RANGE, GRAVITY_RANGE); returns it or raises
    ScenarioError."""
    _check_structure(ArmParameters, arm, key)
    lo, hi = GRAVITY_RANGE
    if arm.robot is not None:
        _finite(f"{key}.gravity", arm.gravity, low=lo, high=hi)
        validate_robot(arm.robot, arm.gravity, f"{key}.robot", num_joints, why)
        return arm
    if num_joints is None:
        n = validate_num_joints(f"{key}.masses", len(arm.masses))
    else:
        n = num_joints
        for name in ("masses", "lengths"):
            got = len(getattr(arm, name))
            if got != n:
                raise ScenarioError(f"{key}.{name}: expected {n} values{why}, got {got}")
    lo, hi = MASS_RANGE
    _vector(f"{key}.masses", arm.masses, n, low=lo, high=hi)
    lo, hi = LENGTH_RANGE
    _vector(f"{key}.lengths", arm.lengths, n, low=lo, high=hi)
    lo, hi = GRAVITY_RANGE
    _finite(f"{key}.gravity", arm.gravity, low=lo, high=hi)
    return arm


def validate_robot(
    robot: RobotFile, gravity: float, key: str = "robot", num_joints: int | None = None, why=""
) -> int:
    """Checks a model-file robot: its keys' values, then the plant the file
    gives (:func:`drake_el.robot_files.load_robot`: loaded once per version
    of the file), with ``num_joints`` joints when given; returns its number
    of joints or raises ScenarioError."""
    from drake_el import robot_files  # local: it loads pydrake

    _check_structure(RobotFile, robot, key)
    _choice(f"{key}.actuate", robot.actuate, ROBOT_ACTUATIONS)
    lo, hi = MASS_SCALE_RANGE
    _finite(f"{key}.mass_scale", robot.mass_scale, low=lo, high=hi)
    n = validate_num_joints(f"{key}.file", robot_files.robot_num_joints(robot, gravity, key))
    if num_joints is not None and n != num_joints:
        raise ScenarioError(f"{key}.file: {robot.file} has {n} joints; expected {num_joints}" + why)
    return n


def validate_leader(lead: LeaderConfig, key: str = "leader") -> LeaderConfig:
    """Checks the leader's sinusoids: one finite value per joint in each
    list; the length of ``amplitude`` is the number of joints of every arm
    (within JOINTS_RANGE)."""
    _check_structure(LeaderConfig, lead, key)
    n = validate_num_joints(f"{key}.amplitude", len(lead.amplitude))
    for name, bound in (
        ("amplitude", SIGNAL_MAX),
        ("frequency", FREQUENCY_MAX),
        ("phase", None),
        ("offset", SIGNAL_MAX),
    ):
        bounds = {} if bound is None else {"low": -bound, "high": bound}
        _vector(f"{key}.{name}", getattr(lead, name), n, **bounds)
    return lead


def validate_disturbance(terms: list, n: int, key: str = "disturbance") -> list:
    """Checks one follower's tau*: one list of finite sinusoids per joint."""
    _check_structure(list[list[Sinusoid]], terms, key)
    if len(terms) != n:
        raise ScenarioError(f"{key}: expected one list of sinusoids per joint ({n})")
    for j, joint in enumerate(terms):
        for k, term in enumerate(joint):
            tk = f"{key}[{j}][{k}]"
            _finite(f"{tk}.amplitude", term.amplitude, low=-SIGNAL_MAX, high=SIGNAL_MAX)
            _finite(f"{tk}.frequency", term.frequency, low=-FREQUENCY_MAX, high=FREQUENCY_MAX)
            _finite(f"{tk}.phase", term.phase)
    return terms


def validate_controller(ctl: ControllerConfig, key: str = "controller") -> ControllerConfig:
    """Checks the law's name (a built-in law or an installed entry point)
    and the gains of eqs. (8), (11) and of the PD law: kappa, k1, k2,
    boundary_layer, kp, kd > 0."""
    from drake_el import control_laws

    _check_structure(ControllerConfig, ctl, key)
    if not control_laws.is_known(ctl.law):
        raise ScenarioError(
            f"{key}.law: {number(ctl.law, None)} is not one of "
            + control_laws.choices_text(control_laws.BUILT_IN, control_laws.ENTRY_POINT_GROUP)
        )
    _finite(f"{key}.kappa", ctl.kappa, low=0.0, low_open=True)
    _finite(f"{key}.k1", ctl.k1, low=0.0, low_open=True)
    _finite(f"{key}.k2", ctl.k2, low=0.0, low_open=True)
    _choice(f"{key}.switching", ctl.switching, SWITCHING_KINDS)
    _finite(f"{key}.boundary_layer", ctl.boundary_layer, low=0.0, low_open=True)
    _finite(f"{key}.kp", ctl.kp, low=0.0, low_open=True)
    _finite(f"{key}.kd", ctl.kd, low=0.0, low_open=True)
    return ctl


def validate_trigger(trg: TriggerConfig, key: str = "trigger") -> TriggerConfig:
    """Checks the trigger of eq. (10) and the settings of its mode."""
    _check_structure(TriggerConfig, trg, key)
    _finite(f"{key}.sigma", trg.sigma, low=0.0, high=1.0, low_open=True, high_open=True)
    _finite(f"{key}.a", trg.a, low=0.0, low_open=True)
    # c = 0 (a constant threshold) lies outside the letter (0 < c < 1) but is
    # allowed as a study variant; drake_el.theory reports it.
    _finite(f"{key}.c", trg.c, low=0.0, high=1.0, high_open=True)
    if trg.mode is TriggerMode.CONTINUOUS:
        return trg
    _finite(f"{key}.min_interval", trg.min_interval, low=0.0)
    _finite(f"{key}.period", trg.period, low=MIN_PERIOD)
    if not 2 <= trg.zeno_events <= MAX_ZENO_EVENTS:
        raise ScenarioError(
            f"{key}.zeno_events: {number(trg.zeno_events, None)} is outside the allowed range "
            f"[2, {MAX_ZENO_EVENTS}]"
        )
    _finite(f"{key}.zeno_window", trg.zeno_window, low=0.0, low_open=True)
    if trg.mode is not TriggerMode.DYNAMIC:
        return trg
    for name, bounds in DYNAMIC_BOUNDS.items():
        values = getattr(trg, name)
        if not values:
            raise ScenarioError(f"{key}.{name}: expected 1 value or one per follower, got none")
        _vector(f"{key}.{name}", values, **bounds)
    return trg


# The dynamic rule's constants (DynamicTrigger.rate, theta, eta0).
DYNAMIC_BOUNDS = {
    "rate": {"low": 0.0, "low_open": True},
    "theta": {"low": 0.0, "low_open": True},
    "eta0": {"low": 0.0},
}


def validate_dynamic_sizes(trg: TriggerConfig, num_followers: int, key: str = "trigger") -> None:
    """In dynamic mode, each of ``rate``, ``theta``, ``eta0`` has 1 value or
    ``num_followers``."""
    if trg.mode is not TriggerMode.DYNAMIC:
        return
    for name in DYNAMIC_BOUNDS:
        got = len(getattr(trg, name))
        if got not in (1, num_followers):
            raise ScenarioError(
                f"{key}.{name}: expected 1 value or one per follower ({num_followers}), got {got}"
            )


def dynamic_parameters(trg: DynamicTrigger, i: int):
    """Follower ``i``'s (0-based) constants of the dynamic rule, as
    :class:`drake_el.laws.DynamicTriggerParameters`."""
    from drake_el.laws import DynamicTriggerParameters

    def pick(values):
        return float(values[0] if len(values) == 1 else values[i])

    return DynamicTriggerParameters(rate=pick(trg.rate), theta=pick(trg.theta), eta0=pick(trg.eta0))


def validate_observer_period(period, key: str = "observer.period") -> float:
    """0 (continuous) or a zero-order-hold period >= MIN_PERIOD."""
    return number_check.period_or_zero(key, period)


def validate_graph(adjacency, pinning, key: str = "graph") -> None:
    """Each weight 0 or in WEIGHT_RANGE; Assumption 1 and a well-conditioned
    H = L + B (graph.CommunicationGraph and its Lemma 1)."""
    from drake_el import graph as graph_math  # local: graph imports nothing of ours

    lo, hi = WEIGHT_RANGE
    for i, row in enumerate(adjacency):
        if isinstance(row, list) and all(type(a) is float for a in row):
            a = np.array(row)
            if np.all((a == 0.0) | ((lo <= a) & (a <= hi))):
                continue  # every _weight of the row passes (N^2 calls at N = 1024)
        for j, a in enumerate(row):
            _weight(f"{key}.adjacency[{i}][{j}]", a)
    for i, b in enumerate(pinning):
        _weight(f"{key}.pinning[{i}]", b)
    try:
        graph_math.CommunicationGraph(adjacency, pinning).lemma1()
    except graph_math.GraphError as e:
        raise ScenarioError(f"{key}: {e}") from None


# Fingerprints of the scenarios validate() has passed (most recent last).
_PASSED: dict[bytes, None] = {}
_PASSED_KEPT = 64


def _fingerprint(scenario: Scenario) -> bytes | None:
    """What a scenario's checks depend on: its every value, and the size and
    time of change of each model file it names (a file edited on disk is
    checked again). None when the scenario cannot be pickled (it holds
    something no scenario file could give: the checks then refuse it)."""
    import hashlib
    import pickle

    try:
        data = pickle.dumps(scenario, protocol=5)
    except Exception:
        return None
    digest = hashlib.sha256(data)
    for fol in scenario.followers if isinstance(scenario.followers, list) else []:
        for arm in (getattr(fol, "nominal", None), getattr(fol, "actual", None)):
            robot = getattr(arm, "robot", None)
            path = getattr(robot, "file", None)
            if isinstance(path, str) and os.path.isfile(path):
                st = os.stat(path)
                digest.update(f"{path}\0{st.st_size}\0{st.st_mtime_ns}".encode())
    return digest.digest()


def validate(scenario: Scenario) -> Scenario:
    """Checks every value of ``scenario``; returns it unchanged or raises
    :class:`ScenarioError` with a one-line message naming the key.

    A scenario equal to one that passed before (every value, and its model
    files unchanged on disk) passes at once: each command checks its
    scenario once, at its boundary (load_scenario, replace, run, the
    command line), and the functions it then calls (build_diagram, the
    theory report, the results' writers) take it as checked."""
    if not isinstance(scenario, Scenario):
        raise ScenarioError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
    key = _fingerprint(scenario)
    if key is not None and key in _PASSED:
        return scenario
    _check_scenario(scenario)
    if key is not None:
        _PASSED[key] = None
        while len(_PASSED) > _PASSED_KEPT:
            del _PASSED[next(iter(_PASSED))]
    return scenario


def with_end(scenario: Scenario, t_final: float) -> Scenario:
    """A copy of ``scenario``, which validate() has passed, ending at
    ``t_final`` (a finite number > 0): the only value that changes is the
    one checked here, so the copy passes validate() at once (the scenario a
    run was asked to reach, written to its folder)."""
    t_final = number_check.positive("t_final", t_final)
    out = dataclasses.replace(scenario, t_final=t_final)
    key = _fingerprint(out)
    if key is not None and _fingerprint(scenario) in _PASSED:
        _PASSED[key] = None
    return out


def _check_scenario(scenario: Scenario) -> None:
    """validate()'s checks, every one, every time."""
    _check_structure(Scenario, scenario, "")
    _finite("t_final", scenario.t_final, low=0.0, low_open=True)

    validate_leader(scenario.leader)
    n = scenario.num_joints  # the leader's joints: every arm must have as many

    N = len(scenario.followers)
    if not 1 <= N <= MAX_FOLLOWERS:
        raise ScenarioError(
            f"followers: expected 1 to {MAX_FOLLOWERS} followers, got {N} (the graph algebra "
            "is dense: N x N matrices)"
        )
    adjacency = scenario.graph.adjacency
    if len(adjacency) != N:
        raise ScenarioError(
            f"graph.adjacency: expected {N} rows (one per follower: the scenario has {N}; "
            f"a followers list sets their number), got {len(adjacency)}"
        )
    if scenario.graph.schedule or scenario.graph.schedule_period:
        validate_schedule(scenario.graph, N)
    else:
        validate_graph(adjacency, scenario.graph.pinning)

    for i, fol in enumerate(scenario.followers):
        key = f"followers[{i}]"
        why = f" (one per joint: leader.amplitude has {n}, the letter's default 2)"
        validate_arm(fol.nominal, f"{key}.nominal", n, why)
        validate_arm(fol.actual, f"{key}.actual", n, why)
        for has, lacks in (("nominal", "actual"), ("actual", "nominal")):
            if getattr(fol, has).robot is not None and getattr(fol, lacks).robot is None:
                raise ScenarioError(
                    f"{key}.{lacks}.robot: missing, while {key}.{has}.robot names a model "
                    f"file: name the {lacks} robot's file too (the same file, with mass_scale "
                    "for a heavier arm)"
                )
        for name in ("q0", "v0"):
            values = getattr(fol, name)
            if isinstance(values, list) and len(values) != n:
                raise ScenarioError(
                    f"{key}.{name}: expected {n} values (one per joint: leader.amplitude has "
                    f"{n}), got {len(values)}"
                )
            _vector(f"{key}.{name}", values, n)
        validate_disturbance(fol.disturbance, n, f"{key}.disturbance")

    obs = scenario.observer
    from drake_el import observer_kinds

    if not observer_kinds.is_known(obs.kind):
        raise ScenarioError(observer_kinds.refusal(obs.kind))
    if not 1 <= obs.order <= MAX_OBSERVER_ORDER:
        raise ScenarioError(
            f"observer.order: expected an integer in [1, {MAX_OBSERVER_ORDER}], "
            f"got {number(obs.order, None)}"
        )
    if obs.gain_matrices:
        if len(obs.gain_matrices) != obs.order:
            raise ScenarioError(
                f"observer.gain_matrices: expected exactly {obs.order} matrices (one per "
                f"order, observer.order = {obs.order}), got {len(obs.gain_matrices)}; a change "
                "of observer.order needs its gain matrices too"
            )
        for j, mat in enumerate(obs.gain_matrices):
            if len(mat) != n:
                raise ScenarioError(f"observer.gain_matrices[{j}]: expected {n} rows")
            for r, row in enumerate(mat):
                _vector(f"observer.gain_matrices[{j}][{r}]", row, n)
    else:
        if isinstance(obs.gains, (list, tuple, np.ndarray)) and len(obs.gains) != obs.order:
            raise ScenarioError(
                f"observer.gains: expected exactly {obs.order} "
                f"value{'s' if obs.order != 1 else ''} (observer.order = {obs.order}: one "
                f"K_ij per order), got {len(obs.gains)}; a change of observer.order needs "
                "its gains too"
            )
        _vector("observer.gains", obs.gains, obs.order)
    validate_observer_period(obs.period)
    from drake_el import observer_laws

    try:
        observer_laws.checked_observer_gains(observer_gains(scenario), n, obs.period)
    except ValueError as e:
        raise ScenarioError(f"observer.{e}") from None

    validate_controller(scenario.controller)
    validate_trigger(scenario.trigger)
    validate_dynamic_sizes(scenario.trigger, N)

    sim = scenario.simulation
    _choice("simulation.integration_scheme", sim.integration_scheme, INTEGRATORS)
    _finite("simulation.max_step_size", sim.max_step_size, low=0.0, low_open=True)
    _finite("simulation.accuracy", sim.accuracy, low=0.0, high=0.1, low_open=True)
    _finite("simulation.log_period", sim.log_period, low=MIN_LOG_PERIOD)
    _finite("simulation.divergence_bound", sim.divergence_bound, low=0.0, low_open=True)
    if sim.max_steps_per_second is not None:  # None: derived from the scenario
        _finite("simulation.max_steps_per_second", sim.max_steps_per_second, low=1.0)
    if scenario.network is not None:
        validate_network(scenario.network, scenario.trigger.mode, trigger=scenario.trigger)
    from drake_el import layouts

    _choice("simulation.layout", sim.layout, layouts.LAYOUTS)
    if sim.layout == "team":
        why = layouts.team_refusal(scenario)
        if why:
            raise ScenarioError(f"simulation.layout: team {why}; use per_follower (or auto)")


def _graph_weights(adjacency, pinning, N: int, key: str) -> None:
    """An N x N adjacency and N pinning gains, each weight 0 or in WEIGHT_RANGE."""
    if len(adjacency) != N or any(len(row) != N for row in adjacency):
        raise ScenarioError(
            f"{key}.adjacency: expected {N} rows of {N} values (one per follower), "
            f"got {len(adjacency)} rows of {sorted({len(row) for row in adjacency})} values"
        )
    if len(pinning) != N:
        raise ScenarioError(
            f"{key}.pinning: expected {N} values (one per follower), got {len(pinning)}"
        )
    lo, hi = WEIGHT_RANGE
    for i, row in enumerate(adjacency):
        if isinstance(row, list) and all(type(a) is float for a in row):
            a = np.array(row)
            if np.all((a == 0.0) | ((lo <= a) & (a <= hi))):
                continue  # every _weight of the row passes (N^2 calls at N = 1024)
        for j, a in enumerate(row):
            _weight(f"{key}.adjacency[{i}][{j}]", a)
    for i, b in enumerate(pinning):
        _weight(f"{key}.pinning[{i}]", b)


def scheduled_graphs(graph: GraphConfig) -> list[tuple[float, list, list]]:
    """The graphs a schedule goes through, as (start, adjacency, pinning) in
    time order: the base graph first when the first phase starts after 0
    (a schedule that does not repeat). Without a schedule: the base graph."""
    phases = [(float(p.start), p.adjacency, p.pinning) for p in graph.schedule]
    if not phases or (graph.schedule_period == 0 and phases[0][0] > 0):
        phases.insert(0, (0.0, graph.adjacency, graph.pinning))
    return phases


def union_graph(graph: GraphConfig) -> tuple[list[list[float]], list[float]]:
    """The union of the scheduled graphs (largest weight of each edge)."""
    phases = scheduled_graphs(graph)
    adjacency = np.max([np.array(a, dtype=float) for _, a, _ in phases], axis=0)
    pinning = np.max([np.array(b, dtype=float) for _, _, b in phases], axis=0)
    return adjacency.tolist(), pinning.tolist()


def validate_schedule(graph: GraphConfig, N: int, key: str = "graph") -> None:
    """A switching schedule: phases in time order, each graph N x N with
    weights 0 or in WEIGHT_RANGE; Assumption 1 of the union of the graphs of
    one cycle (joint connectivity), not of each graph."""
    period = _finite(f"{key}.schedule_period", graph.schedule_period, low=0.0)
    if period > 0 and not graph.schedule:
        raise ScenarioError(f"{key}.schedule_period: {period:g} needs a graph.schedule to repeat")
    _graph_weights(graph.adjacency, graph.pinning, N, key)
    previous = None
    for k, phase in enumerate(graph.schedule):
        sub = f"{key}.schedule[{k}]"
        start = _finite(f"{sub}.start", phase.start, low=0.0)
        if previous is not None and start <= previous:
            raise ScenarioError(
                f"{sub}.start: {start:g} is not after the previous phase's start {previous:g} "
                "(phases in time order)"
            )
        if period > 0 and k == 0 and start != 0.0:
            raise ScenarioError(f"{sub}.start: a repeating schedule starts at 0, got {start:g}")
        if period > 0 and start >= period:
            raise ScenarioError(
                f"{sub}.start: {start:g} is not within the cycle [0, {period:g}) "
                "(graph.schedule_period)"
            )
        previous = start
        _graph_weights(phase.adjacency, phase.pinning, N, sub)
    from drake_el import graph as graph_math

    adjacency, pinning = union_graph(graph)
    try:
        graph_math.CommunicationGraph(adjacency, pinning).lemma1()
    except graph_math.GraphError as e:
        raise ScenarioError(
            f"{key}.schedule: the union of its graphs over one cycle: {e}"
        ) from None


def validate_network(
    net: NetworkConfig, trigger_mode: TriggerMode, key: str = "network", trigger=None
) -> NetworkConfig:
    """sample_period >= MIN_PERIOD; transmit periodic or events (events:
    trigger events, at most MAX_OUTBOX of them per sample_period under
    ``trigger``, see :func:`drake_el.network_laws.outbox_size`); delays
    >= 0 (delay_max >= delay); loss in [0, 1]; seed >= 0."""
    _finite(f"{key}.sample_period", net.sample_period, low=MIN_PERIOD)
    _choice(f"{key}.transmit", net.transmit, TRANSMIT_MODES)
    if net.transmit == "events" and trigger_mode is TriggerMode.CONTINUOUS:
        raise ScenarioError(
            f"{key}.transmit: events needs trigger events; trigger.mode continuous has none"
        )
    if net.transmit == "events" and trigger is not None:
        most = outbox_size(
            net.sample_period,
            trigger_mode is TriggerMode.PERIODIC,
            trigger.min_interval,
            trigger.period,
            trigger.zeno_events,
            trigger.zeno_window,
        )
        if most > MAX_OUTBOX:
            raise ScenarioError(
                f"{key}.transmit: events keeps at most {MAX_OUTBOX} events of a follower "
                f"between two samples; this trigger allows {most} within sample_period "
                f"{float(net.sample_period):g} s (raise trigger.min_interval or lower "
                "network.sample_period)"
            )
    delay = _finite(f"{key}.delay", net.delay, low=0.0)
    if net.delay_max is not None:
        _finite(f"{key}.delay_max", net.delay_max, low=delay)
    _finite(f"{key}.loss", net.loss, low=0.0, high=1.0)
    if not 0 <= net.seed < 2**63:
        raise ScenarioError(f"{key}.seed: expected an integer in [0, 2^63), got {net.seed!r}")
    return net


def observer_gains(scenario: Scenario) -> list[np.ndarray]:
    """The HODO gains K_i1..K_im of eq. (5) as n x n matrices."""
    n = scenario.num_joints
    obs = scenario.observer
    if obs.gain_matrices:
        return [np.array(m, dtype=float) for m in obs.gain_matrices]
    return [float(k) * np.eye(n) for k in obs.gains]


# ------------------------------------------------------------------ loading


def load_scenario(
    filename: str | Path | None = None,
    *,
    data: str | None = None,
    folder: str | Path | None = None,
    older: bool = False,
) -> Scenario:
    """Reads a scenario from a YAML file (or YAML text ``data``) over the
    letter's defaults, and validates it. ``filename=None`` and no data gives
    the letter's scenario.

    Model files (``followers[i].nominal.robot.file``, ``.actual.robot.file``)
    given as relative paths are made absolute: relative to the scenario
    file's folder, or for YAML text to ``folder`` (default: the current
    folder).

    Args:
        filename: The scenario file, or None.
        data: YAML text instead of a file, or None.
        folder: Where the relative model-file paths of ``data`` start.
        older: The scenario.yaml of a run folder, maybe written by an older
            drake_el: the keys it wrote that have since changed are mapped
            (:func:`upgrade_document`).

    Returns:
        The validated Scenario.

    Raises:
        ScenarioError: a value is refused (one line naming the key).
    """
    if filename is None and data is None:
        return validate(Scenario())
    if filename is not None and data is not None:
        raise ScenarioError("load_scenario: give a file name or YAML data, not both")
    if filename is not None and folder is not None:
        raise ScenarioError("load_scenario: folder is for YAML data; a file's own folder is used")
    if filename is not None:
        if not isinstance(filename, (str, os.PathLike)):
            raise ScenarioError(
                f"scenario: expected a file name (str or path), got {type(filename).__name__}"
            )
        where = str(filename)
        folder = Path(filename).absolute().parent
        data = read_text_file(filename, "scenario")
    else:
        where = "<yaml>"
        if not isinstance(data, str):
            raise ScenarioError(f"data: expected YAML text (str), got {type(data).__name__}")
    raw = read_yaml(where, data, None if older else Scenario)
    if older and raw is not None:
        raw = upgrade_document(raw)
        read_yaml_structure(where, raw, Scenario)
    if raw is None:  # empty, or comments only
        return validate(Scenario())
    scenario = from_yaml(Scenario, raw, Scenario())
    # A followers list given in YAML replaces the letter's; a disturbance
    # left out of an entry means "none" on each joint (the dataclass's
    # default has two joints). One written out is taken as written.
    for fol, entry in zip(scenario.followers, raw.get("followers") or []):
        if "disturbance" not in entry:
            fol.disturbance = [[] for _ in range(scenario.num_joints)]
    base = Path.cwd() if folder is None else Path(folder).absolute()
    for i, (fol, entry) in enumerate(zip(scenario.followers, raw.get("followers") or [])):
        for which in ("nominal", "actual"):
            arm_entry = entry.get(which) or {}
            if arm_entry.get("robot") is None:
                continue
            for name in ("masses", "lengths"):
                if name in arm_entry:
                    raise ScenarioError(
                        f"followers[{i}].{which}.{name}: not used with robot (the model file "
                        "gives the links); remove it"
                    )
            robot = getattr(fol, which).robot
            if robot is not None and robot.file and not robot.file.startswith("package://"):
                robot.file = str(base / Path(robot.file).expanduser())
    return validate(scenario)


def upgrade_document(raw):
    """A scenario document an older drake_el wrote (a run folder's
    scenario.yaml, summary.json's ``scenario``) in today's keys: a trigger
    wrote every mode's keys (those of its mode are kept); ``simulation``
    had ``integrator`` and ``max_step`` (now ``integration_scheme`` and
    ``max_step_size``, Drake's SimulatorConfig's keys)."""
    if not isinstance(raw, dict):
        return raw
    raw = copy.deepcopy(raw)
    trigger = raw.get("trigger")
    if isinstance(trigger, dict):
        mode = trigger.get("mode", TriggerMode.WITNESS.value)
        if isinstance(mode, str) and TRIGGER_MODES.count(mode):
            known = {k for m in TriggerMode for k in trigger_keys(m)}
            mine = trigger_keys(TriggerMode(mode))
            raw["trigger"] = {k: v for k, v in trigger.items() if k in mine or k not in known}
    simulation = raw.get("simulation")
    if isinstance(simulation, dict):
        raw["simulation"] = {RENAMED_SIMULATION_KEYS.get(k, k): v for k, v in simulation.items()}
    return raw


def read_yaml_structure(where: str, raw, schema) -> None:
    """Refuses a wrong type or an unknown key of the raw document ``raw``
    with its dotted key (``where`` names the file)."""
    try:
        _check_structure(schema, raw, "", from_yaml=True)
    except RecursionError:
        raise ScenarioError(
            f"{where}: not a scenario: its lists or mappings nest too deeply"
        ) from None


def read_yaml(where: str, text: str, schema=None):
    """The raw YAML document of ``text`` (None when it is empty), read with
    the scenario files' rules (:func:`drake_el.yaml_rules.parse`). With
    ``schema`` (a dataclass), a wrong type or an unknown key is refused with
    its dotted key (yaml_load_typed's messages lack it). ``where`` names the
    file in the ScenarioError."""
    raw = parse(where, text)
    if raw is None or schema is None:
        return raw
    read_yaml_structure(where, raw, schema)
    return raw


def from_yaml(tp, raw, default=None):
    """The typed value of ``raw`` (a YAML document's data, already checked
    with :func:`read_yaml` against ``tp``) over ``default``: a mapping sets
    the keys it gives of the section (the others keep ``default``'s), a
    list replaces the list (its entries from their sections' defaults), an
    integer of a float key is a float; a trigger's ``mode`` chooses its
    dataclass (keeping ``default``'s keys the two modes share). What
    pydrake's ``yaml_load_typed`` does, on the document read once."""
    import types
    import typing

    if tp == TriggerConfig:
        mode = TriggerMode(raw.get("mode", TriggerMode.WITNESS.value))
        base = trigger_with_mode(default, mode) if default is not None else TRIGGER_CLASSES[mode]()
        return from_yaml(type(base), {k: v for k, v in raw.items() if k != "mode"}, base)
    if dataclasses.is_dataclass(tp):
        obj = copy.deepcopy(default) if isinstance(default, tp) else tp()
        fields = {f.name: f.type for f in dataclasses.fields(tp)}
        for k, v in raw.items():
            setattr(obj, k, from_yaml(fields[k], v, getattr(obj, k)))
        return obj
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):  # Optional[X]
        if raw is None:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return from_yaml(inner, raw, default)
    if origin is list:
        return [from_yaml(args[0], v) for v in raw]
    if origin is dict:
        out = dict(default or {})
        out.update({k: from_yaml(args[1], v, out.get(k)) for k, v in raw.items()})
        return out
    if tp is float:
        return float(raw)
    return copy.deepcopy(raw)


def trigger_config(mode: str = TriggerMode.WITNESS.value, **values) -> TriggerConfig:
    """The trigger of ``mode`` (``witness``, ``periodic``, ``continuous``,
    ``dynamic``) with ``keys`` over its defaults, e.g.
    ``trigger_config("periodic", period=0.002)``: a key that mode does not
    have is refused (one line naming it and the mode)."""
    cls = TRIGGER_CLASSES[keys.trigger_mode(mode)]
    trg = cls()
    for name, value in values.items():
        if name not in trigger_keys(cls.mode):
            if any(name in trigger_keys(m) for m in TriggerMode):
                raise keys.other_mode_refusal(f"trigger.{name}", trg)
            raise ScenarioError(
                f"trigger.{name}: unknown key (allowed: {', '.join(trigger_keys(cls.mode))})"
            )
        setattr(trg, name, value)
    return trg


def _plain_value(value):
    """numpy arrays and scalars and tuples as the lists and Python numbers
    the dataclasses hold (for :func:`replace`)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        value = list(value)
    if isinstance(value, list):
        return [_plain_value(v) for v in value]
    return value


def replace(scenario: Scenario, **changes) -> Scenario:
    """A deep copy of ``scenario`` with dotted-key changes, e.g.
    ``replace(s, **{"trigger.mode": "periodic"})`` or
    ``{"followers[2].q0[1]": 0.5}`` (the values copied too; see
    :mod:`drake_el.keys`); the result is validated. A change of
    ``trigger.mode`` applies first and keeps the keys the two modes share.
    The older ``simulation.integrator`` and ``simulation.max_step`` are
    taken as ``simulation.integration_scheme`` and
    ``simulation.max_step_size``.
    numpy values and tuples are taken as the lists and numbers they hold."""
    if not isinstance(scenario, Scenario):
        raise ScenarioError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
    out = copy.deepcopy(scenario)
    for dotted in keys.mode_keys_first(changes):
        key = keys.OLDER_SPELLINGS.get(dotted, dotted)
        try:
            keys.parse_key(key)
        except ScenarioError:
            raise ScenarioError(
                f"{dotted}: no such scenario key (names joined by '.', with [i] or [*] "
                "after a list)"
            ) from None
        for path in keys.locations(out, key):
            # A copy: the result shares nothing with the caller's values either.
            keys.set_value(out, path, copy.deepcopy(_plain_value(changes[dotted])))
    return validate(out)


def to_dict(scenario: Scenario | TriggerConfig) -> dict:
    """The scenario as plain data, every field of every dataclass (also
    ``masses`` and ``lengths`` of an arm with ``robot``, which
    :func:`load_scenario` refuses: see :func:`scenario_document`), the
    trigger's ``mode`` first in its mapping."""
    if keys.is_trigger(scenario):  # a trigger alone
        return {"mode": scenario.mode.value, **dataclasses.asdict(scenario)}
    document = dataclasses.asdict(scenario)
    document["trigger"] = to_dict(scenario.trigger)
    return document


def scenario_document(scenario: Scenario) -> dict:
    """The scenario as the plain YAML document that :func:`load_scenario`
    reads back to an equal scenario: every key (numbers of float keys as
    floats, the trigger's ``mode`` first), except ``masses``
    and ``lengths`` of an arm whose ``robot`` names a model file: they do
    not apply, and a scenario file may not write them (their defaults are
    what a loaded scenario holds there). Model files keep the paths of the
    scenario: absolute after :func:`load_scenario`, or ``package://drake/``
    URLs.

    Raises:
        ScenarioError: the scenario is not valid (:func:`validate`).
    """
    validate(scenario)
    document = _document(Scenario, scenario)
    for follower in document["followers"]:
        for which in ("nominal", "actual"):
            arm = follower[which]
            if arm.get("robot") is not None:
                arm.pop("masses", None)
                arm.pop("lengths", None)
    return document


def _document(tp, value):
    """``value`` (of declared type ``tp``) as plain YAML data: sections as
    mappings of every field set (an optional key that is None left out), a trigger with its ``mode`` first, numbers of
    float keys as floats."""
    import types
    import typing

    if dataclasses.is_dataclass(value):
        fields = {f.name: f.type for f in dataclasses.fields(value)}
        out = {"mode": value.mode.value} if tp == TriggerConfig else {}
        # An optional key left unset (None) is left out, as yaml_dump_typed does.
        out.update(
            {
                k: _document(t, getattr(value, k))
                for k, t in fields.items()
                if getattr(value, k) is not None
            }
        )
        return out
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if value is None:
        return None
    if origin in (typing.Union, types.UnionType):
        (inner,) = [a for a in args if a is not type(None)]
        return _document(inner, value)
    if origin is list:
        return [_document(args[0], v) for v in value]
    if origin is dict:
        return {k: _document(args[1], v) for k, v in value.items()}
    if tp is float:
        return float(value)
    return value


class _ScenarioDumper(yaml.SafeDumper):
    """Drake's layout (a list of numbers on one line, mappings in blocks),
    no anchors or aliases (scenario files refuse them), keys in the
    dataclasses' order."""

    def ignore_aliases(self, data) -> bool:
        return True

    def serialize_node(self, node, parent, index):
        if isinstance(node, yaml.MappingNode):
            node.flow_style = len(node.value) == 0
        return super().serialize_node(node, parent, index)


SCENARIO_FILE_HEADER = (
    "# The complete scenario of this run (drake_el.scenario.dump_scenario); "
    "`drake-el simulate scenario.yaml` runs it again.\n"
)


def dump_scenario(scenario: Scenario, filename: str | Path | None = None) -> str:
    """The scenario as a scenario file's text (:func:`scenario_document`,
    under a one-line comment), which :func:`load_scenario` reads back to an
    equal scenario; written to ``filename`` (atomically) when given.

    Raises:
        ScenarioError: the scenario is not valid (:func:`validate`).
    """
    text = SCENARIO_FILE_HEADER + yaml.dump(
        scenario_document(scenario),
        Dumper=_ScenarioDumper,
        default_flow_style=None,
        sort_keys=False,
        allow_unicode=True,
        width=1_000_000,
    )
    if filename is not None:
        from drake_el.files import atomic_write_text

        atomic_write_text(filename, text)
    return text
