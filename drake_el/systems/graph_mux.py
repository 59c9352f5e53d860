"""The graph-defined mux: local differences of eq. (7) for every follower,
as one C++ MatrixGain (no Python at run time)."""

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from drake_el.graph import CommunicationGraph, mux_matrix
from drake_el.scenario import JOINTS_RANGE, validate_graph
from drake_el.systems.arguments import checked_name, shown


class GraphMux(Diagram):
    """Local differences (x_i1r, x_i2r) of eq. (7) for all N followers,
    built from the adjacency matrix and pinning vector for any N.

    .. pydrake_system::

        name: graph
        input_ports:
        - follower1/state
        - ...
        - followerN/state
        - leader_position
        - leader_velocity
        output_ports:
        - follower1/local_differences
        - ...
        - followerN/local_differences
    """

    def __init__(self, graph: CommunicationGraph, n: int, name: str = "graph"):
        super().__init__()
        if not isinstance(graph, CommunicationGraph):
            raise ValueError(f"graph: expected a CommunicationGraph, got {shown(graph)}")
        # The scenario's own rules (one place): weights in WEIGHT_RANGE, H
        # well-conditioned (CommunicationGraph checks Assumption 1 only).
        validate_graph(graph.adjacency.tolist(), graph.pinning.tolist())
        # numpy integers too, as scenario.replace takes them (not bools).
        lo, hi = JOINTS_RANGE
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not lo <= n <= hi:
            raise ValueError(
                f"n: expected the number of joints, an integer in [{lo}, {hi}], got {shown(n)}"
            )
        n = int(n)
        N = graph.num_followers
        builder = DiagramBuilder()
        mux = builder.AddNamedSystem("mux", Multiplexer([2 * n] * N + [n, n]))
        gain = builder.AddNamedSystem("local_differences", MatrixGain(mux_matrix(graph, n)))
        demux = builder.AddNamedSystem("demux", Demultiplexer(2 * N * n, 2 * n))
        builder.Connect(mux.get_output_port(), gain.get_input_port())
        builder.Connect(gain.get_output_port(), demux.get_input_port())
        for i in range(N):
            builder.ExportInput(mux.get_input_port(i), f"follower{i + 1}/state")
            builder.ExportOutput(demux.get_output_port(i), f"follower{i + 1}/local_differences")
        builder.ExportInput(mux.get_input_port(N), "leader_position")
        builder.ExportInput(mux.get_input_port(N + 1), "leader_velocity")
        builder.BuildInto(self)
        self.set_name(checked_name(name))
        self.graph = graph
        self._state_inputs = [self.GetInputPort(f"follower{i + 1}/state") for i in range(N)]
        self._local_outputs = [
            self.GetOutputPort(f"follower{i + 1}/local_differences") for i in range(N)
        ]
        self._leader_position_input = self.GetInputPort("leader_position")
        self._leader_velocity_input = self.GetInputPort("leader_velocity")

    def get_state_input_port(self, follower: int):
        """x_i of follower ``follower`` (0-based)."""
        return self._state_inputs[follower]

    def get_local_differences_output_port(self, follower: int):
        """[x_i1r; x_i2r] of eq. (7) for follower ``follower`` (0-based)."""
        return self._local_outputs[follower]

    def get_leader_position_input_port(self):
        return self._leader_position_input

    def get_leader_velocity_input_port(self):
        return self._leader_velocity_input
