"""The graph-defined mux: local differences of eq. (7) for every follower,
as one C++ MatrixGain (no Python at run time)."""

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from drake_el.graph import CommunicationGraph


def mux_matrix(graph: CommunicationGraph, n: int) -> np.ndarray:
    """The map from the mux input [x_1; x_2; ...; x_N; x_01; x_02] (x_i =
    [q_i; v_i]) to [x_11r; x_12r; x_21r; x_22r; ...] (eq. (7))."""
    N = graph.num_followers
    D = graph.local_difference_matrix(n)  # expects [q_1..q_N; v_1..v_N; x01; x02]
    P = np.zeros((2 * N * n + 2 * n, 2 * N * n + 2 * n))
    for i in range(N):
        for k in range(n):
            P[i * n + k, 2 * i * n + k] = 1.0  # q_i
            P[N * n + i * n + k, 2 * i * n + n + k] = 1.0  # v_i
    P[2 * N * n :, 2 * N * n :] = np.eye(2 * n)
    return D @ P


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
        self.set_name(name)
        self.graph = graph
