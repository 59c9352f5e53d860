"""The scenario's keys as typed dataclasses, with the letter's defaults.

The defaults are the letter's simulation (Sec. "Simulation"), completed with
the choices recorded in docs/modelling-choices.md where the letter is silent
(Fig. 2's graph, the arms' parameters). drake_el.scenario validates and
loads them.

Note: this module must not use ``from __future__ import annotations``:
``drake_el.scenario.from_yaml`` reads the field types at run time.
"""

import copy
import dataclasses
import enum
import math
from dataclasses import dataclass, field
from typing import ClassVar

HALF_PI = math.pi / 2


@dataclass
class Sinusoid:
    """One term ``amplitude * sin(frequency * t + phase)``."""

    amplitude: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0


@dataclass
class LeaderConfig:
    """Leader trajectory, per joint: amplitude*sin(frequency*t + phase) + offset.

    The letter's leader is q0 = (sin t, cos t).
    """

    amplitude: list[float] = field(default_factory=lambda: [1.0, 1.0])
    frequency: list[float] = field(default_factory=lambda: [1.0, 1.0])
    phase: list[float] = field(default_factory=lambda: [0.0, HALF_PI])
    offset: list[float] = field(default_factory=lambda: [0.0, 0.0])


@dataclass
class GraphPhase:
    """One graph of a switching schedule (``graph.schedule``): from time
    ``start`` on (until the next phase's start), ``adjacency`` and
    ``pinning`` replace the graph's. With ``graph.schedule_period`` > 0 the
    schedule repeats with that period (``start`` is then the time within
    the cycle; the first phase starts at 0)."""

    start: float = 0.0
    adjacency: list[list[float]] = field(default_factory=list)
    pinning: list[float] = field(default_factory=list)


@dataclass
class GraphConfig:
    """Directed graph among followers and the leader's pinning gains.

    ``adjacency[i][j] > 0`` means follower i+1 receives from follower j+1
    (a_ij of the letter); ``pinning[i] = b_i``. The default is our reading of
    Fig. 2 (the figure is lost): a ring 1->2->3->4->1, leader pins 1 and 3.
    """

    adjacency: list[list[float]] = field(
        default_factory=lambda: [
            [0.0, 0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
        ]
    )
    pinning: list[float] = field(default_factory=lambda: [1.0, 0.0, 1.0, 0.0])
    schedule: list[GraphPhase] = field(default_factory=list)
    schedule_period: float = 0.0


TRANSMIT_MODES = ("periodic", "events")


@dataclass
class NetworkConfig:
    """A sampled, delayed, lossy network between the agents (see
    docs/modelling-choices.md, "The network"). Absent (None): the letter's
    ideal network.

    Every ``sample_period`` each sender (a follower, or the leader towards
    the followers it pins) transmits its (q, v) on each of its links;
    ``transmit: events``: a follower transmits only at the sample that
    follows each of its trigger events (and at t = 0; the leader stays
    periodic). Per packet and per link: a delay, ``delay`` or, with
    ``delay_max``, drawn uniformly in [delay, delay_max]; lost with
    probability ``loss``. The draws come from ``seed`` alone.
    """

    sample_period: float = 0.001
    transmit: str = "periodic"
    delay: float = 0.0
    delay_max: float | None = None
    loss: float = 0.0
    seed: int = 0


ROBOT_ACTUATIONS = ("as_in_file", "all")


@dataclass
class RobotFile:
    """A robot loaded from a model file with pydrake's Parser (see
    :mod:`drake_el.robot_files` and docs/model-files.md).

    ``file``: a URDF, SDFormat or other file Drake's Parser reads, as a path
    (relative to the scenario file) or a ``package://drake/...`` URL.
    ``model``: the model instance that is the robot, when the file holds
    several (the others must not move); empty: the file's models.
    ``actuate``: ``as_in_file`` (the file's actuators must drive every
    joint, in joint order) or ``all`` (an actuator on every joint).
    ``mass_scale``: multiplies every link's mass and rotational inertia
    (URDF and SDFormat; e.g. an actual arm 10 % heavier than its nominal).
    """

    file: str = ""
    model: str = ""
    actuate: str = "as_in_file"
    mass_scale: float = 1.0


@dataclass
class ArmParameters:
    """A planar arm of uniform rods (centre of mass at mid-length, inertia
    m l^2 / 12 about it), moving in the vertical plane; one link per entry
    of ``masses`` and ``lengths`` (the letter's arms have two).

    With ``robot`` the arm is the robot of that model file instead
    (``masses`` and ``lengths`` do not apply; ``gravity`` does, along -z of
    the file's world frame)."""

    masses: list[float] = field(default_factory=lambda: [1.0, 1.0])
    lengths: list[float] = field(default_factory=lambda: [1.0, 1.0])
    gravity: float = 9.81
    robot: RobotFile | None = None


def _s(a: float, w: float, p: float = 0.0) -> Sinusoid:
    return Sinusoid(amplitude=a, frequency=w, phase=p)


# The letter's disturbances tau*_i (cos(w t) written as sin(w t + pi/2)).
LETTER_DISTURBANCES = [
    [[_s(0.1, 0.3), _s(0.04, 0.6, HALF_PI)], [_s(0.2, 0.5), _s(0.2, 0.3, 0.5)]],
    [[_s(0.2, 0.5, HALF_PI)], [_s(0.05, 0.53, HALF_PI), _s(0.1, 0.1, HALF_PI)]],
    [[_s(0.75, 0.5, 0.12)], [_s(0.1, 0.1, HALF_PI)]],
    [[_s(0.3, 0.1, HALF_PI), _s(0.4, 0.45, 0.7)], [_s(0.2, 0.5), _s(0.4, 0.5, HALF_PI)]],
]
# Our choice of actual masses (the letter gives none); lengths are nominal.
LETTER_ACTUAL_MASSES = [[1.2, 1.1], [0.9, 1.2], [1.1, 0.9], [1.3, 1.25]]


@dataclass
class FollowerConfig:
    """One follower: its nominal model (used by observer and controller),
    its actual arm (simulated), initial state and external disturbance
    (one list of sinusoids per joint, summed)."""

    nominal: ArmParameters = field(default_factory=ArmParameters)
    actual: ArmParameters = field(default_factory=ArmParameters)
    q0: list[float] = field(default_factory=lambda: [-1.1, 1.1])
    v0: list[float] = field(default_factory=lambda: [-0.8, 0.8])
    disturbance: list[list[Sinusoid]] = field(default_factory=lambda: [[], []])


def letter_followers() -> list[FollowerConfig]:
    """The letter's four followers, with our choice of actual masses."""
    return [
        FollowerConfig(
            actual=ArmParameters(masses=list(m)),
            disturbance=copy.deepcopy(d),
        )
        for m, d in zip(LETTER_ACTUAL_MASSES, LETTER_DISTURBANCES)
    ]


@dataclass
class ObserverConfig:
    """HODO of eq. (5). ``gains`` are scalars K_ij = gains[j-1] * I; when
    ``gain_matrices`` is not empty it gives the n x n matrices instead.
    ``period`` > 0 is the zero-order-hold update period (forward Euler);
    ``period: 0`` gives the continuous-time observer.

    ``kind`` is the estimate tau-hat_i the controller gets: ``hodo`` (the
    letter's HODO, eq. (5), with the keys above), ``none`` (tau-hat_i = 0),
    ``ideal`` (the true lumped disturbance of eq. (3), from the plant: what
    no observer can beat), or the name of an installed ``drake_el.observers``
    entry point (docs/extending.md)."""

    kind: str = "hodo"
    order: int = 3
    gains: list[float] = field(default_factory=lambda: [20.0, 100.0, 50.0])
    gain_matrices: list[list[list[float]]] = field(default_factory=list)
    period: float = 0.001


SWITCHING_KINDS = ("sign", "saturation")
OBSERVER_KINDS = ("hodo", "none", "ideal")  # built in; more through entry points
INTEGRATORS = ("runge_kutta3", "runge_kutta5", "runge_kutta2", "radau3")


@dataclass
class ControllerConfig:
    """The control law. ``law`` is ``smc`` (the letter's sliding-mode law,
    eqs. (8) and (11), with kappa, k1, k2, switching, boundary_layer),
    ``pd`` (a PD computed-torque consensus law with gains kp, kd, see
    :class:`drake_el.control_laws.PDConsensusLaw`), or the name of an
    installed ``drake_el.control_laws`` entry point (docs/extending.md).
    ``switching`` is ``sign`` (the letter) or ``saturation``
    (sat(s / boundary_layer))."""

    law: str = "smc"
    kappa: float = 0.1
    k1: float = 0.9
    k2: float = 1.2
    switching: str = "sign"
    boundary_layer: float = 0.05
    kp: float = 25.0
    kd: float = 10.0


class TriggerMode(enum.StrEnum):
    """``trigger.mode``: how the trigger of eq. (10) is evaluated (see
    :class:`WitnessTrigger`, :class:`PeriodicTrigger`,
    :class:`ContinuousTrigger`, :class:`DynamicTrigger`). Written as its
    value (``witness``...) in scenario files and summary.json."""

    WITNESS = "witness"
    PERIODIC = "periodic"
    CONTINUOUS = "continuous"
    DYNAMIC = "dynamic"


TRIGGER_MODES = tuple(m.value for m in TriggerMode)


class StopKind(enum.StrEnum):
    """How a run ended (``Result.stop_kind``; summary.json's ``stop_kind``
    holds its value). ``failed``: a case of a batch without a result (its
    worker died)."""

    FINISHED = "finished"
    ZENO = "zeno"
    DIVERGENCE = "divergence"
    STALLED = "stalled"
    INTERRUPTED = "interrupted"
    ERROR = "error"
    FAILED = "failed"


@dataclass
class _TriggerConstants:
    """The constants of eq. (10) every trigger mode shares: ``sigma`` weighs
    |s_i|, ``a`` and ``c`` make the decaying threshold (see
    :func:`drake_el.laws.trigger_function`)."""

    mode: ClassVar[TriggerMode]
    # Whether h_i (or the dynamic rule's w_i) is a witness function.
    has_witness: ClassVar[bool] = False
    sigma: float = 0.3
    a: float = 1.0
    c: float = 0.5


@dataclass
class ContinuousTrigger(_TriggerConstants):
    """``trigger: {mode: continuous}``: nothing is held, u_i uses the
    current values (the baseline; ``sigma``, ``a``, ``c`` only enter the
    reports)."""

    mode: ClassVar[TriggerMode] = TriggerMode.CONTINUOUS


@dataclass
class _EventTrigger(_TriggerConstants):
    """The keys of the modes with events. ``min_interval``: no event sooner
    than that after the previous one (time regularization; 0 is the letter
    as written). ``period``: the periodic checks of h_i. Zeno detection
    stops a run when ``zeno_events`` events of one follower fall within
    ``zeno_window`` seconds."""

    min_interval: float = 0.001
    period: float = 0.001
    zeno_events: int = 20
    zeno_window: float = 0.001


@dataclass
class WitnessTrigger(_EventTrigger):
    """``trigger: {mode: witness}``, the letter, eqs. (9)-(10): h_i is a
    witness function; a jump of h_i to >= 0 no witness sees is taken by a
    check every ``period``."""

    mode: ClassVar[TriggerMode] = TriggerMode.WITNESS
    has_witness: ClassVar[bool] = True


@dataclass
class PeriodicTrigger(_EventTrigger):
    """``trigger: {mode: periodic}``: h_i is checked every ``period`` only."""

    mode: ClassVar[TriggerMode] = TriggerMode.PERIODIC


@dataclass
class DynamicTrigger(_EventTrigger):
    """``trigger: {mode: dynamic}``: the witness mode with the dynamic rule
    of Girard (IEEE TAC 2015) in place of h_i >= 0: each follower
    integrates eta_i, d/dt eta_i = -lambda_i eta_i - h_i (eta_i(0) =
    eta0_i), and an event comes when theta_i h_i - eta_i reaches 0 (see
    :func:`drake_el.laws.dynamic_trigger_function`); the periodic checks,
    ``min_interval`` and Zeno detection work as in witness mode. ``rate``
    (lambda_i > 0), ``theta`` (> 0) and ``eta0`` (>= 0) are lists of one
    value (every follower) or one per follower."""

    mode: ClassVar[TriggerMode] = TriggerMode.DYNAMIC
    has_witness: ClassVar[bool] = True
    rate: list[float] = field(default_factory=lambda: [1.0])
    theta: list[float] = field(default_factory=lambda: [1.0])
    eta0: list[float] = field(default_factory=lambda: [1.0])


# The event trigger, eqs. (9)-(10): one dataclass per trigger.mode, each
# with only its own keys (a scenario file names the mode with ``mode:``).
TriggerConfig = WitnessTrigger | PeriodicTrigger | ContinuousTrigger | DynamicTrigger
TRIGGER_CLASSES: dict[TriggerMode, type] = {
    cls.mode: cls for cls in (WitnessTrigger, PeriodicTrigger, ContinuousTrigger, DynamicTrigger)
}


def event_keys(trigger) -> _EventTrigger:
    """The event keys (min_interval, period, zeno_events, zeno_window) of
    ``trigger``: its own, or for a continuous trigger, which has no events,
    their defaults (the controller's state keeps one layout)."""
    return trigger if isinstance(trigger, _EventTrigger) else _EventTrigger()


def trigger_keys(mode: TriggerMode) -> tuple[str, ...]:
    """The keys of ``trigger`` in ``mode``, ``mode`` first."""
    return ("mode", *(f.name for f in dataclasses.fields(TRIGGER_CLASSES[mode])))


def trigger_with_mode(trigger, mode: TriggerMode):
    """A trigger of ``mode`` with the keys it shares with ``trigger``
    (sigma, a, c, ...), the others at their defaults."""
    cls = TRIGGER_CLASSES[TriggerMode(mode)]
    names = {f.name for f in dataclasses.fields(cls)}
    shared = {
        f.name: copy.deepcopy(getattr(trigger, f.name))
        for f in dataclasses.fields(trigger)
        if f.name in names
    }
    return cls(**shared)


@dataclass
class SimulationConfig:
    """How a run is simulated. The first four keys are those of Drake's
    ``pydrake.systems.analysis.SimulatorConfig``, with Drake's meaning
    (applied with ``ApplySimulatorConfig``): ``integration_scheme``,
    ``max_step_size`` (the largest step [s]), ``accuracy`` (the
    integrator's target accuracy under error control; drake_el also
    isolates witness crossings to within ``accuracy`` seconds),
    ``use_error_control`` (false: fixed steps of ``max_step_size``; the
    ``runge_kutta2`` scheme has none). The other keys are drake_el's own:
    ``log_period`` is the sampling period of the logged signals.
    A run stops as diverged when |q| or |v| exceeds ``divergence_bound``,
    and as stalled when the simulator takes more than
    ``max_steps_per_second`` steps per simulated second (over 1000 of its
    steps; the integrator's substeps are not counted):
    a chattering discontinuous law (sign in continuous mode) would otherwise
    run for hours. ``max_steps_per_second`` None (the default) derives it
    from the scenario: 10 times the steps per second that its periods,
    ``max_step_size`` and ``min_interval`` ask for, and at least 1e5
    (:func:`drake_el.simulate.step_rate_limit`; summary.json's
    ``stats.max_steps_per_second`` is the value used)."""

    integration_scheme: str = "runge_kutta3"
    max_step_size: float = 0.001
    accuracy: float = 1.0e-6
    use_error_control: bool = True
    log_period: float = 0.01
    divergence_bound: float = 1.0e3
    max_steps_per_second: float | None = None
    # per_follower (the letter's diagram) | team (one plant, one system per
    # kind, drake_el.layouts) | auto (team from LAYOUT_CROSSOVER followers).
    layout: str = "per_follower"

    def simulator_config(self):
        """Drake's SimulatorConfig of these keys (the others at Drake's
        defaults: no real-time pacing, no publish at every step)."""
        from pydrake.systems.analysis import SimulatorConfig

        return SimulatorConfig(
            integration_scheme=self.integration_scheme,
            max_step_size=self.max_step_size,
            accuracy=self.accuracy,
            use_error_control=self.use_error_control,
        )


# Keys of simulation: that Drake's SimulatorConfig names otherwise (their
# older spellings, refused in scenario files; an older run folder's
# scenario.yaml is read with them mapped).
RENAMED_SIMULATION_KEYS = {"integrator": "integration_scheme", "max_step": "max_step_size"}


@dataclass
class Scenario:
    """A whole run. Every key is optional; the defaults are the letter's."""

    t_final: float = 100.0
    leader: LeaderConfig = field(default_factory=LeaderConfig)
    graph: GraphConfig = field(default_factory=GraphConfig)
    followers: list[FollowerConfig] = field(default_factory=letter_followers)
    observer: ObserverConfig = field(default_factory=ObserverConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    trigger: TriggerConfig = field(default_factory=WitnessTrigger)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    network: NetworkConfig | None = None

    @property
    def num_followers(self) -> int:
        return len(self.followers)

    @property
    def num_joints(self) -> int:
        return len(self.leader.amplitude)
