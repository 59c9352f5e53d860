"""The graph-defined mux: local differences of eq. (7) for every follower,
as one C++ MatrixGain (no Python at run time); with a network or a
switching schedule, one per follower over its view (NetworkGraphMux)."""

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from drake_el.graph import CommunicationGraph, mux_matrix
from drake_el.network_laws import in_links, network_mux_matrix, phase_at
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


class ScheduledGain(LeafSystem):
    """y = M_k u, with M_k the matrix of the phase in force at the context's
    time (:func:`drake_el.network_laws.phase_at`): one follower's eq. (7)
    over a switching graph.

    .. pydrake_system::

        name: ScheduledGain
        input_ports:
        - u
        output_ports:
        - y
    """

    def __init__(self, matrices: list[np.ndarray], starts: list[float], period: float):
        super().__init__()
        self._matrices = [np.asarray(m, dtype=float) for m in matrices]
        self._starts = [float(s) for s in starts]
        self._period = float(period)
        rows, cols = self._matrices[0].shape
        self._u = self.DeclareVectorInputPort("u", cols)
        self.DeclareVectorOutputPort(
            "y",
            rows,
            self._calc,
            prerequisites_of_calc={self.time_ticket(), self.input_port_ticket(self._u.get_index())},
        )

    def _calc(self, context, output):
        k = phase_at(context.get_time(), self._starts, self._period)
        output.SetFromVector(self._matrices[k] @ self._u.Eval(context))


class NetworkGraphMux(Diagram):
    """Local differences of eq. (7) for every follower from its own current
    state and the states it holds from its in-links (a
    :class:`drake_el.systems.network.Network`'s ``received`` outputs), over
    a fixed graph (one C++ MatrixGain) or a switching schedule (a
    :class:`ScheduledGain`, the matrix of the phase in force). With
    ``ideal`` (a schedule without a network) the held states are the
    senders' current ones (the inputs are GraphMux's).

    .. pydrake_system::

        name: graph
        input_ports:
        - follower1/state
        - ...
        - followerN/state
        - follower1/received (not ideal)
        - ...
        - followerN/received (not ideal)
        - leader_position (ideal)
        - leader_velocity (ideal)
        output_ports:
        - follower1/local_differences
        - ...
        - followerN/local_differences
    """

    def __init__(
        self,
        graphs: list[tuple[float, list, list]],
        period: float,
        all_links: list,
        n: int,
        *,
        ideal: bool = False,
        name: str = "graph",
    ):
        super().__init__()
        N = len(graphs[0][1])
        two_n = 2 * n
        matrices = [network_mux_matrix((a, b), all_links, N, n, ideal=ideal) for _, a, b in graphs]
        sizes = [two_n * len(in_links(all_links, i)) for i in range(1, N + 1)]
        builder = DiagramBuilder()
        mux = builder.AddNamedSystem("mux", Multiplexer([two_n] * N + ([n, n] if ideal else sizes)))
        if len(matrices) == 1:
            gain = builder.AddNamedSystem("local_differences", MatrixGain(matrices[0]))
        else:
            gain = builder.AddNamedSystem(
                "local_differences",
                ScheduledGain(matrices, [s for s, _, _ in graphs], period),
            )
        demux = builder.AddNamedSystem("demux", Demultiplexer(two_n * N, two_n))
        builder.Connect(mux.get_output_port(), gain.get_input_port())
        builder.Connect(gain.get_output_port(), demux.get_input_port())
        for i in range(N):
            builder.ExportInput(mux.get_input_port(i), f"follower{i + 1}/state")
            builder.ExportOutput(demux.get_output_port(i), f"follower{i + 1}/local_differences")
        if ideal:
            builder.ExportInput(mux.get_input_port(N), "leader_position")
            builder.ExportInput(mux.get_input_port(N + 1), "leader_velocity")
        else:
            for i in range(N):
                builder.ExportInput(mux.get_input_port(N + i), f"follower{i + 1}/received")
        builder.BuildInto(self)
        self.set_name(checked_name(name))
        self.ideal = ideal

    def get_state_input_port(self, follower: int):
        """x_i of follower ``follower`` (0-based)."""
        return self.GetInputPort(f"follower{follower + 1}/state")

    def get_received_input_port(self, follower: int):
        """The held states of follower ``follower`` (0-based; not ideal)."""
        return self.GetInputPort(f"follower{follower + 1}/received")

    def get_local_differences_output_port(self, follower: int):
        return self.GetOutputPort(f"follower{follower + 1}/local_differences")

    def get_leader_position_input_port(self):
        return self.GetInputPort("leader_position")

    def get_leader_velocity_input_port(self):
        return self.GetInputPort("leader_velocity")
