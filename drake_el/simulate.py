"""run(scenario) -> Result: simulate the diagram of builder.py.

The run advances in chunks so that progress can be reported and a stop
(Ctrl-C, Zeno detection, divergence) still returns everything logged so far:
``run`` never raises for those; it returns a Result with ``complete=False``
and the reason. Bad input raises :class:`drake_el.errors.ScenarioError`.
"""

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from drake_el import laws, resources
from drake_el.arms import ArmFactory
from drake_el.builder import BuiltDiagram, build_diagram, log_rows, set_initial_conditions
from drake_el.errors import DivergenceError, RunStopped, StallError, ZenoError
from drake_el.laws import TriggerLaw
from drake_el.names import callable_name, check_call_signature
from drake_el.scenario import Scenario, replace, validate
from drake_el.scenario_types import StopKind, TriggerMode
from drake_el.text import shown

LETTER_TRIGGER_LAW = "eq. (10)"


def trigger_law_name(law: TriggerLaw | None) -> str:
    """``eq. (10)`` for the letter's law, else the law's module.name."""
    if law is None or law is laws.trigger_function:
        return LETTER_TRIGGER_LAW
    return callable_name(law)


PLANAR_ARM = "planar arm of uniform rods (drake_el.arms.make_planar_arm)"
MODEL_FILES = "model files"


def robot_name(scenario: Scenario, arm_factory: ArmFactory | None = None) -> str:
    """What builds the arms, in words: PLANAR_ARM, the module.name of a
    user's arm factory, or ``model files: <files>`` (the scenario's
    ``robot`` keys)."""
    from drake_el.choices import model_files

    files = model_files(scenario)
    if files:
        rods = any(f.nominal.robot is None for f in scenario.followers)
        return f"{MODEL_FILES}: {', '.join(files)}" + (" and planar arms of rods" if rods else "")
    return PLANAR_ARM if arm_factory is None else callable_name(arm_factory)


@dataclass
class Result:
    """Everything a run produced. Arrays are sampled every log_period:
    ``t`` (K,), ``q``, ``v``, ``u``, ``tau``, ``tau_hat`` (K, N, n),
    ``q_leader``, ``v_leader`` (K, n). ``events[i]`` holds follower i+1's
    triggering instants t_k, k >= 1 (the sample at t = 0 is not an event).
    ``eta`` (K, N) is eta_i of the dynamic rule in dynamic mode, and None
    in the other modes (they have no eta_i). ``trigger_state`` (K, N, S) is
    the state x of a :class:`drake_el.laws.StatefulTriggerLaw` of size S
    (``run(..., trigger_law=law)``), and None without one."""

    scenario: Scenario
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    tau: np.ndarray
    tau_hat: np.ndarray
    q_leader: np.ndarray
    v_leader: np.ndarray
    events: list[np.ndarray]
    complete: bool
    reason: str
    t_reached: float
    wall_time_s: float
    stats: dict = field(default_factory=dict)
    stop_kind: StopKind = StopKind.FINISHED
    trigger_law: str = LETTER_TRIGGER_LAW  # or the module.name of a user's law
    control_law: str = "smc"  # controller.law, or the name of run(..., control_law=law)
    robot: str = PLANAR_ARM  # or a user's arm_factory, or model files (robot_name)
    eta: np.ndarray | None = None  # (K, N) in dynamic mode
    trigger_state: np.ndarray | None = None  # (K, N, S) with a StatefulTriggerLaw
    # With a network: every packet's fate (drake_el.network_laws.PacketLog).
    packets: object = None
    layout: str = "per_follower"  # simulation.layout as run: per_follower or team

    def __post_init__(self):
        self.stop_kind = StopKind(self.stop_kind)  # also when given by its name

    @property
    def num_followers(self) -> int:
        return self.q.shape[1]

    def inter_event_times(self, i: int) -> np.ndarray:
        """Intervals t_{k+1} - t_k of follower i (0-based), counting t_0 = 0."""
        ev = self.events[i]
        if self.scenario.trigger.mode is TriggerMode.CONTINUOUS:
            return np.zeros(0)
        return np.diff(np.concatenate(([0.0], ev)))


WITNESS_ISOLATION_FACTOR = 100.0  # Drake's window is 0.01 x context accuracy (x max step)


def witness_isolation_accuracy(accuracy: float, fixed_step: bool, max_step: float) -> float:
    """The context accuracy with which Drake isolates a witness crossing to
    within ``accuracy`` seconds. Drake's isolation window
    (``Simulator::GetCurrentWitnessTimeIsolation``, drake 1.51) is 0.01 x the
    context accuracy when the integrator controls its error, and 0.01 x the
    context accuracy x the maximum step in fixed-step mode (runge_kutta2);
    never below the integrator's working minimum step. Each halving of the
    window costs one more re-integration of the diagram, so it is not made
    tighter than asked. (The integrator's own accuracy is set apart, with
    ``set_target_accuracy``.)"""
    if fixed_step:
        return WITNESS_ISOLATION_FACTOR * accuracy / max_step
    return WITNESS_ISOLATION_FACTOR * accuracy


def set_witness_isolation(simulator: Simulator, accuracy: float) -> None:
    """Sets ``simulator``'s context accuracy so that witness crossings are
    isolated to within ``accuracy`` seconds with its integrator as it is now
    (see :func:`witness_isolation_accuracy`)."""
    integrator = simulator.get_integrator()
    simulator.get_mutable_context().SetAccuracy(
        witness_isolation_accuracy(
            accuracy, integrator.get_fixed_step_mode(), integrator.get_maximum_step_size()
        )
    )


def make_simulator(built: BuiltDiagram) -> Simulator:
    """A Simulator with the scenario's integrator, accuracy and initial state."""
    if not isinstance(built, BuiltDiagram):
        from drake_el.errors import ScenarioError

        raise ScenarioError(
            "built: expected the BuiltDiagram that build_diagram(scenario) returns, "
            f"got {shown(built)}"
        )
    sim_cfg = built.scenario.simulation
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    ApplySimulatorConfig(sim_cfg.simulator_config(), simulator)
    set_initial_conditions(built, context)
    # Events to within simulation.accuracy seconds, whatever the integrator.
    set_witness_isolation(simulator, sim_cfg.accuracy)
    return simulator


def _team_collect(built: BuiltDiagram, context) -> dict:
    """Reads the ``team`` layout's loggers into the per-follower arrays of
    :func:`_collect` (the same shapes and meanings)."""
    team = built.team
    N, n = built.scenario.num_followers, built.scenario.num_joints
    leader_log = built.leader_loggers["signals"].FindLog(context)
    log = team.loggers["signals"].FindLog(context)
    eta_log = team.loggers["eta"].FindLog(context) if "eta" in team.loggers else None
    K = min(
        [leader_log.num_samples(), log.num_samples()] + ([eta_log.num_samples()] if eta_log else [])
    )
    t = leader_log.sample_times()[:K].copy()
    d = log.data()[:, :K]
    width = team.plant.num_multibody_states()
    x = d[:width].T[:, team.state_index]  # (K, N, 2n)
    rest = d[width:].T.reshape(K, 3, N, n)  # u, tau-hat, tau (FOLLOWER_LOG after state)
    events = []
    if "trigger" in team.loggers:
        trig = team.loggers["trigger"].FindLog(context).data()
        for i in range(N):
            counts = trig[3 * i + 1]
            idx = np.flatnonzero(np.diff(np.concatenate(([0.0], counts))) > 0)
            events.append(trig[3 * i, idx].copy())
    else:
        events = [np.zeros(0) for _ in range(N)]
    leader_rows = log_rows("leader", n)
    extra = {}
    if eta_log is not None:
        extra["eta"] = eta_log.data()[:, :K].T.copy()
    return dict(
        **extra,
        t=t,
        q=x[:, :, :n].copy(),
        v=x[:, :, n:].copy(),
        u=rest[:, 0].copy(),
        tau_hat=rest[:, 1].copy(),
        tau=rest[:, 2].copy(),
        q_leader=leader_log.data()[leader_rows["position"]].T[:K].copy(),
        v_leader=leader_log.data()[leader_rows["velocity"]].T[:K].copy(),
        events=events,
    )


def _collect(built: BuiltDiagram, context) -> dict:
    """Reads the loggers into arrays."""
    if built.team is not None:
        return _team_collect(built, context)
    parts = built.followers
    n = built.scenario.num_joints
    leader_log = built.leader_loggers["signals"].FindLog(context)
    logs = [p.loggers["signals"].FindLog(context) for p in parts]
    # Every logger publishes on the same grid; a run stopped mid-step may
    # leave one logger a sample ahead: keep the common samples.
    # eta_i of the dynamic rule (or a stateful law's x): a logger of its own, on the same grid.
    eta_logs = [p.loggers["eta"].FindLog(context) for p in parts if "eta" in p.loggers]
    K = min([leader_log.num_samples()] + [log.num_samples() for log in logs + eta_logs])
    t = leader_log.sample_times()[:K].copy()
    rows = log_rows("follower", n)
    leader_rows = log_rows("leader", n)

    def stack(key):
        return np.stack([log.data()[rows[key]].T[:K] for log in logs], axis=1)

    events = []
    for p in parts:
        if "trigger" in p.loggers:
            d = p.loggers["trigger"].FindLog(context).data()
            counts = d[1]
            idx = np.flatnonzero(np.diff(np.concatenate(([0.0], counts))) > 0)
            events.append(d[0, idx].copy())
        else:
            events.append(np.zeros(0))
    state = stack("state")
    extra = {}
    if eta_logs and built.scenario.trigger.mode is TriggerMode.DYNAMIC:
        extra["eta"] = np.stack([log.data()[0, :K] for log in eta_logs], axis=1)
    elif eta_logs:  # a StatefulTriggerLaw's state x, (K, N, S)
        extra["trigger_state"] = np.stack([log.data()[:, :K].T for log in eta_logs], axis=1)
    return dict(
        **extra,
        t=t,
        q=state[:, :, :n],
        v=state[:, :, n:],
        u=stack("u"),
        tau=stack("tau"),
        tau_hat=stack("tau_hat"),
        q_leader=leader_log.data()[leader_rows["position"]].T[:K].copy(),
        v_leader=leader_log.data()[leader_rows["velocity"]].T[:K].copy(),
        events=events,
    )


def _log_final_sample(built: BuiltDiagram, context) -> None:
    """Adds a sample at the end time to every signal log that ends earlier
    (t_final not a multiple of simulation.log_period), so that a finished
    run's last sample, and the final errors of summary.json, are at
    t_final. (A run that stopped early keeps its log as it is: an exception
    can leave the context inside a step.)"""
    t = context.get_time()
    slack = laws.GRID_SLACK * min(built.scenario.simulation.log_period, t)
    if built.team is not None:
        team = built.team.loggers
        loggers = [built.leader_loggers["signals"], team["signals"]]
        loggers += [team["eta"]] if "eta" in team else []
    else:
        loggers = [built.leader_loggers["signals"]]
        loggers += [p.loggers["signals"] for p in built.followers]
        loggers += [p.loggers["eta"] for p in built.followers if "eta" in p.loggers]
    for logger in loggers:
        log = logger.FindLog(context)
        if log.num_samples() == 0 or log.sample_times()[-1] < t - slack:
            logger.ForcedPublish(logger.GetMyContextFromRoot(context))


def _check_divergence(built: BuiltDiagram, context, bound: float) -> None:
    if built.team is not None:
        plant = built.team.plant
        X = plant.get_state_output_port().Eval(plant.GetMyContextFromRoot(context))
        X = X[built.team.state_index]
        bad = ~np.isfinite(X).all(axis=1) | (
            np.abs(np.nan_to_num(X, nan=np.inf)).max(axis=1) > bound
        )
        if bad.any():
            i = int(np.argmax(bad))
            raise DivergenceError(
                f"divergence: {built.followers[i].name} state "
                f"{np.array2string(X[i], precision=3)} is past the bound "
                f"simulation.divergence_bound = {bound:g} at t = {context.get_time():.6g} s"
            )
        return
    for p in built.followers:
        x = p.plant.get_state_output_port().Eval(p.plant.GetMyContextFromRoot(context))
        if not np.all(np.isfinite(x)) or np.max(np.abs(x)) > bound:
            raise DivergenceError(
                f"divergence: {p.name} state {np.array2string(x, precision=3)} is past the "
                f"bound simulation.divergence_bound = {bound:g} at t = {context.get_time():.6g} s"
            )


def _divergence_or(built: BuiltDiagram, context, bound: float, note: str):
    """(reason, StopKind.DIVERGENCE) if a state is past the bound after another
    stop (``note`` says which), else (None, None)."""
    try:
        _check_divergence(built, context, bound)
    except DivergenceError as d:
        return f"{d} ({note})", StopKind.DIVERGENCE
    return None, None


def _first_logged_divergence(data: dict, bound: float, chunk: float) -> str:
    """Where the log first shows a state past the bound (the run checks it
    at the end of each chunk, so the stop itself is up to a chunk late)."""
    x = np.concatenate((data["q"], data["v"]), axis=2)  # (K, N, 2n)
    if x.shape[0] == 0:
        return ""
    beyond = ~np.isfinite(x).all(axis=2) | (
        np.abs(np.nan_to_num(x, nan=np.inf)).max(axis=2) > bound
    )
    if not beyond.any():
        return f"; the log shows no state past the bound (the bound is checked every {chunk:g} s)"
    k = int(np.argmax(beyond.any(axis=1)))
    who = ", ".join(f"follower{i + 1}" for i in np.flatnonzero(beyond[k]))
    return (
        f"; first past the bound in the log at t = {data['t'][k]:.6g} s ({who}; "
        f"the bound is checked every {chunk:g} s)"
    )


#: The default stall limit (simulation.max_steps_per_second left out, None):
#: STALL_MARGIN times the simulator steps per simulated second that the
#: scenario's own settings ask for (:func:`forced_step_rates`), and at least
#: STALL_FLOOR.
STALL_FLOOR = 1.0e5
STALL_MARGIN = 10.0
#: Simulator steps of one isolated witness event (about 2 in the letter's
#: runs: the step that ends at the event and the one that starts there).
STEPS_PER_EVENT = 2


def forced_step_rates(scenario: Scenario) -> dict[str, float]:
    """The simulator steps per simulated second that each setting of
    ``scenario`` asks for on its own: a step ends at each periodic event
    (``trigger.period`` in the modes with checks, ``observer.period`` when
    > 0, ``simulation.log_period``), no step is longer than
    ``simulation.max_step_size``, and ``trigger.min_interval`` > 0 lets each
    follower have an event, of STEPS_PER_EVENT steps, that often (witness
    and dynamic modes). Keys are the settings' dotted names."""
    trg, sim = scenario.trigger, scenario.simulation
    rates = {"simulation.max_step_size": 1.0 / sim.max_step_size}
    if trg.mode is not TriggerMode.CONTINUOUS:
        rates["trigger.period"] = 1.0 / trg.period
    if scenario.observer.period > 0:
        rates["observer.period"] = 1.0 / scenario.observer.period
    rates["simulation.log_period"] = 1.0 / sim.log_period
    if trg.has_witness and trg.min_interval > 0:
        rates["trigger.min_interval"] = STEPS_PER_EVENT * scenario.num_followers / trg.min_interval
    return rates


def step_rate_limit(scenario: Scenario) -> float:
    """The stall limit of a run of ``scenario``, in simulator steps per
    simulated second: ``simulation.max_steps_per_second`` when set, else
    (None, the default) STALL_MARGIN times the sum of
    :func:`forced_step_rates`, and at least STALL_FLOOR, so that every valid
    period leaves room."""
    value = scenario.simulation.max_steps_per_second
    if value is not None:
        return float(value)
    return _derived_limit(forced_step_rates(scenario))


def _derived_limit(forced: dict[str, float]) -> float:
    """STALL_MARGIN x the forced rates' sum, at least STALL_FLOOR, in whole steps."""
    return float(max(STALL_FLOOR, math.ceil(STALL_MARGIN * sum(forced.values()))))


def _setting_text(key: str, scenario: Scenario) -> str:
    """``key = value s`` (a period), or for min_interval its events' count."""
    if key == "trigger.min_interval":
        return (
            f"trigger.min_interval = {scenario.trigger.min_interval:g} s "
            f"(events of {scenario.num_followers} followers)"
        )
    section, name = key.split(".")
    return f"{key} = {getattr(getattr(scenario, section), name):g} s"


def stall_causes(scenario: Scenario) -> str:
    """The likely causes of a stalled run of ``scenario``, in words: the ones
    its settings make possible, else the general one. A limit set below
    what the scenario's own settings ask for is named with those settings."""
    rate = step_rate_limit(scenario)
    causes = []
    if scenario.trigger.mode is TriggerMode.CONTINUOUS and scenario.controller.switching == "sign":
        causes.append(
            "sign(s) evaluated continuously chatters at the integrator's resolution (use "
            "controller.switching: saturation)"
        )
    forced = forced_step_rates(scenario)
    if sum(forced.values()) >= rate / 2:
        named = sorted((k for k, r in forced.items() if r >= rate / 20), key=lambda k: -forced[k])
        asked = sum(forced[k] for k in named)
        if len(named) == 1:
            what = f"{_setting_text(named[0], scenario)} alone asks"
        else:
            what = ", ".join(_setting_text(k, scenario) for k in named) + " together ask"
        default = _derived_limit(forced)
        causes.append(
            f"{what} for {asked:g} steps/s: set simulation.max_steps_per_second well above "
            f"that, or leave it out for its default, {default:g} for this scenario"
        )
    if not causes:
        causes.append(
            "the closed loop is stiff or chatters, so the integrator's error control shrinks "
            f"its steps (large gains, e.g. controller.k1 = {scenario.controller.k1:g}, "
            f"k2 = {scenario.controller.k2:g}, or observer gains; or events piling up)"
        )
    return "; ".join(causes)


def _stall_monitor(
    max_steps_per_second: float, causes: str = "", window: int = 1000, source: str = ""
):
    """A Simulator monitor: raises StallError when ``window`` steps advance
    simulated time by less than window / max_steps_per_second; ``source``
    says where the limit comes from ("as set", "the default for this
    scenario") and ``causes`` (see :func:`stall_causes`) ends the message."""
    last = {"steps": 0, "t": None}
    origin = f", {source}" if source else ""

    def monitor(context):
        last["steps"] += 1
        if last["steps"] < window:
            return None
        t = context.get_time()
        if last["t"] is not None and (t - last["t"]) * max_steps_per_second < window:
            raise StallError(
                f"stalled: {window} simulator steps advanced time by only {t - last['t']:.3g} s "
                f"at t = {t:.6g} s (more than simulation.max_steps_per_second = "
                f"{max_steps_per_second:g}{origin})" + (f": {causes}" if causes else "")
            )
        last["steps"], last["t"] = 0, t
        return None

    return monitor


def positive_number(name: str, value) -> float:
    """``value`` as a float if it is a finite number > 0, else ScenarioError
    naming ``name`` (run's t_final and chunk; compare and reproduce check
    their t_final with it before writing anything):
    :func:`drake_el.number_check.positive`."""
    from drake_el import number_check

    return number_check.positive(name, value)


def checked_progress(progress, signature: str) -> None:
    """Refuses, in one line, a ``progress`` that is neither None nor a
    function callable as ``signature`` ("progress(t)", "progress(key, t)"):
    a wrong one would raise its own TypeError in the middle of a run."""
    from drake_el.errors import ScenarioError

    if progress is None:
        return
    if not callable(progress):
        raise ScenarioError(f"progress: expected a callable, got {shown(progress)}")
    check_call_signature(progress, signature.count(",") + 1, "progress", signature)


def run(
    scenario: Scenario,
    *,
    t_final: float | None = None,
    progress: Callable[[float], None] | None = None,
    chunk: float = 0.1,
    trigger_law: TriggerLaw | None = None,
    arm_factory: ArmFactory | None = None,
    memory_limit: int | None = None,
    control_law=None,
    on_built: Callable[[BuiltDiagram], None] | None = None,
) -> Result:
    """Builds and simulates ``scenario`` to ``t_final`` (default: the
    scenario's). Never raises on Zeno, divergence or Ctrl-C: the Result says
    how the run ended. ``progress(t)``, if given, receives the simulated
    time after each chunk. ``trigger_law`` replaces eq. (10), ``arm_factory``
    the planar arm of rods, ``control_law`` (a
    :class:`drake_el.control_laws.ControlLaw`) the law ``controller.law``
    names (see :func:`drake_el.builder.build_diagram`).
    A run whose logs would need more than ``memory_limit`` bytes (default:
    half this machine's memory; :func:`drake_el.resources.check_memory`) is
    refused with ScenarioError before anything is built. ``on_built``, if
    given, receives the :class:`drake_el.builder.BuiltDiagram` that is
    simulated, once it is built (``drake-el simulate`` writes its
    diagram.dot from it rather than building the scenario again)."""
    from drake_el.errors import ScenarioError

    validate(scenario)
    t_end = scenario.t_final if t_final is None else positive_number("t_final", t_final)
    resources.check_memory(scenario, t_end, memory_limit)  # before anything is built
    chunk = positive_number("chunk", chunk)
    if chunk < 1e-4:  # AdvanceTo per chunk: a tiny chunk would run for ever
        raise ScenarioError(f"chunk: must be >= 0.0001 s, got {chunk!r}")
    checked_progress(progress, "progress(t)")
    if on_built is not None and not callable(on_built):
        raise ScenarioError(f"on_built: expected a callable, got {shown(on_built)}")
    # The network keeps no packet due after the end of the run: its end is t_end.
    network_end = scenario.network is not None and t_end != scenario.t_final
    built = build_diagram(
        replace(scenario, t_final=t_end) if network_end else scenario,
        trigger_law=trigger_law,
        arm_factory=arm_factory,
        control_law=control_law,
    )
    if on_built is not None:
        on_built(built)
    simulator = make_simulator(built)
    context = simulator.get_mutable_context()
    bound = scenario.simulation.divergence_bound

    step_limit = step_rate_limit(scenario)
    simulator.set_monitor(
        _stall_monitor(
            step_limit,
            stall_causes(scenario),
            source="as set"
            if scenario.simulation.max_steps_per_second is not None
            else "the default for this scenario",
        )
    )
    complete, reason, kind = True, "finished", StopKind.FINISHED
    wall0 = time.perf_counter()
    try:
        simulator.Initialize()
        t = 0.0
        while t < t_end:
            t = min(t + chunk, t_end)
            simulator.AdvanceTo(t)
            _check_divergence(built, context, bound)
            if progress is not None:
                progress(context.get_time())
    except ZenoError as e:
        complete, reason, kind = False, str(e), StopKind.ZENO
    except DivergenceError as e:
        complete, reason, kind = False, str(e), StopKind.DIVERGENCE
    except StallError as e:
        # Steps shrink as a state blows up, too: a state past the bound is
        # a divergence, whatever the step size says.
        complete = False
        reason, kind = _divergence_or(built, context, bound, "the steps had stalled")
        if kind is None:
            reason, kind = str(e), StopKind.STALLED
    except KeyboardInterrupt:
        complete, reason, kind = False, "interrupted (Ctrl-C or SIGTERM)", StopKind.INTERRUPTED
    except RunStopped as e:
        complete, reason, kind = False, str(e), StopKind.ERROR
    except RuntimeError as e:
        msg = " ".join(str(e).split())
        complete = False
        reason, kind = _divergence_or(built, context, bound, f"integrator: {msg}")
        if kind is None:
            reason, kind = f"simulation error: {msg}", StopKind.ERROR
    wall = time.perf_counter() - wall0

    if kind is StopKind.FINISHED:
        _log_final_sample(built, context)
    data = _collect(built, context)
    if kind is StopKind.DIVERGENCE:
        reason += _first_logged_divergence(data, bound, chunk)
    integrator = simulator.get_integrator()
    stats = dict(
        steps=int(simulator.get_num_steps_taken()),
        unrestricted_updates=int(simulator.get_num_unrestricted_updates()),
        discrete_updates=int(simulator.get_num_discrete_updates()),
        integrator_steps=int(integrator.get_num_steps_taken()),
        derivative_evaluations=int(integrator.get_num_derivative_evaluations()),
        norm_WH=built.norm_WH,
        k_m_lower=built.k_m_lower,
        trigger_gain=built.trigger_gain,
        max_steps_per_second=step_limit,  # the stall limit used (set or derived)
    )
    if built.network is not None:
        from drake_el.systems.network import collect_packets

        log = None if built.network_logger is None else built.network_logger.FindLog(context)
        data["packets"] = collect_packets(built.network, context, float(context.get_time()), log)
    return Result(
        scenario=scenario,
        complete=complete,
        reason=reason,
        stop_kind=kind,
        # None: the control law's own trigger (eq. (10) for the letter's law).
        trigger_law=trigger_law_name(
            built.followers[0].controller.control_law.trigger_law()
            if trigger_law is None
            else trigger_law
        ),
        control_law=built.followers[0].controller.control_law.name,
        robot=robot_name(scenario, arm_factory),
        layout=built.layout,
        t_reached=float(context.get_time()),
        wall_time_s=wall,
        stats=stats,
        **data,
    )


__all__ = ["Result", "make_simulator", "run"]
