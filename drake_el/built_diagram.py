"""What build_diagram returns: the Diagram and named handles to its parts
(both layouts: drake_el.builder and drake_el.team_builder), and the loggers'
row layout."""

from dataclasses import dataclass, field

from pydrake.systems.primitives import LogVectorOutput, Multiplexer

from drake_el.graph import CommunicationGraph
from drake_el.scenario_types import Scenario
from drake_el.systems.controller import EventTriggeredSlidingModeController
from drake_el.systems.graph_mux import GraphMux
from drake_el.systems.monitors import LumpedDisturbanceMonitor
from drake_el.systems.network import Network
from drake_el.systems.sources import ExternalDisturbance, LeaderTrajectory


@dataclass
class FollowerParts:
    """Handles to one follower's subsystems and loggers."""

    name: str
    plant: object
    observer: object  # a HighOrderDisturbanceObserver (kind hodo), a user's system, or None
    controller: EventTriggeredSlidingModeController
    monitor: LumpedDisturbanceMonitor
    disturbance: ExternalDisturbance
    loggers: dict = field(default_factory=dict)


@dataclass
class BuiltDiagram:
    """The Diagram and named handles to its parts."""

    diagram: object
    scenario: Scenario
    graph: CommunicationGraph
    leader: LeaderTrajectory
    graph_mux: GraphMux
    followers: list[FollowerParts]
    leader_loggers: dict
    norm_WH: float
    k_m_lower: float
    network: Network | None = None
    network_logger: object = None
    # simulation.layout as run: "per_follower", or "team" with the whole team's
    # handles (drake_el.team_builder.TeamParts).
    layout: str = "per_follower"
    team: object = None

    @property
    def trigger_gain(self) -> float:
        """||WH|| / k_m of eq. (10)."""
        return self.norm_WH / self.k_m_lower


# What one logger per agent records, in this order (every log_period): one
# logger through a Multiplexer costs less per step than one logger per signal.
FOLLOWER_LOG = ("state", "u", "tau_hat", "tau")
LEADER_LOG = ("position", "velocity")


def log_rows(agent: str, n: int) -> dict[str, slice]:
    """Rows of each signal in the log of ``agent`` ("leader" or a follower)."""
    sizes = {"state": 2 * n, "u": n, "tau_hat": n, "tau": n, "position": n, "velocity": n}
    keys = LEADER_LOG if agent == "leader" else FOLLOWER_LOG
    rows, start = {}, 0
    for key in keys:
        rows[key] = slice(start, start + sizes[key])
        start += sizes[key]
    return rows


def add_signal_logger(builder, agent: str, ports, log_period: float):
    """[agent/log_mux] stacks ``ports``; [agent/logger] records it."""
    mux = builder.AddNamedSystem(f"{agent}/log_mux", Multiplexer([p.size() for p in ports]))
    for k, port in enumerate(ports):
        builder.Connect(port, mux.get_input_port(k))
    logger = LogVectorOutput(mux.get_output_port(), builder, log_period)
    logger.set_name(f"{agent}/logger")
    return logger
