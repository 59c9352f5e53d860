"""The network between the agents: sampled, delayed and lossy links
(docs/modelling-choices.md, "The network"). The math is in
:mod:`drake_el.network_laws`."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_el import network_laws as nl
from drake_el.scenario import NetworkConfig


class Network(LeafSystem):
    """Every link of the graph (or of the union of a schedule's graphs), as
    one system between the arms' states and the graph mux.

    .. pydrake_system::

        name: network
        input_ports:
        - follower1/state
        - ...
        - followerN/state
        - leader/position
        - leader/velocity
        - follower1/trigger (transmit events only)
        - ...
        output_ports:
        - follower1/received
        - ...
        - followerN/received
        - transmissions

    Every ``sample_period`` (an unrestricted update, offset 0, and at
    initialization) each sender transmits its [q; v] on each of its links
    (``transmit: events``: a follower only when the event count of its
    ``trigger`` input has changed since its last sample, and at the first);
    each packet gets a delay and a loss draw
    (:func:`drake_el.network_laws.packet_draw`, from the seed alone).
    ``followeri/received`` is [y_1; ...; y_K], the state held from each link
    into follower i (in the order of :func:`network_laws.in_links`): the
    packet with the latest send time among those arrived, the receiver's own
    initial state until the first arrives. The unrestricted update runs
    before the controllers' discrete updates at the same instant, so a
    packet that arrives at a sample instant is seen by a check there (a zero
    delay is no delay). When arrivals can fall between samples (a random or
    non-whole delay), the output applies the packets arrived by the
    context's time itself.

    Discrete state: ``received`` (one group per follower, the output),
    ``held_send`` (send time of each link's held packet, -inf for none),
    ``buffer`` (the packets in flight, per link), ``senders`` ([packets
    sent, time of the last, last event count seen] per sender),
    ``samples`` (samples taken).
    ``transmissions`` is ``senders`` (logged: the send times of the run).
    """

    def __init__(
        self, network: NetworkConfig, all_links: list, num_followers: int, n: int, *, horizon: float
    ):
        super().__init__()
        self.set_name("network")
        self._config = network
        self._T = float(network.sample_period)
        self._links = list(all_links)
        self._n = n
        self._events = network.transmit == "events"
        d_max = network.delay if network.delay_max is None else network.delay_max
        self._horizon = float(horizon)
        self._C = nl.buffer_capacity(self._T, float(d_max), self._horizon)
        self._slack = nl.ARRIVAL_SLACK * self._T
        self._senders = sorted({s for s, _ in self._links})
        self._sender_index = {s: k for k, s in enumerate(self._senders)}
        L = len(self._links)

        self._state_inputs = {}
        for j in range(1, num_followers + 1):
            self._state_inputs[j] = self.DeclareVectorInputPort(f"follower{j}/state", 2 * n)
        self._leader_position = self.DeclareVectorInputPort("leader/position", n)
        self._leader_velocity = self.DeclareVectorInputPort("leader/velocity", n)
        self._trigger_inputs = {}
        if self._events:
            for j in self._senders:
                if j:
                    self._trigger_inputs[j] = self.DeclareVectorInputPort(f"follower{j}/trigger", 3)

        self._in_links = {i: nl.in_links(self._links, i) for i in range(1, num_followers + 1)}
        self._received_index = {
            i: self.DeclareDiscreteState(len(k) * 2 * n) for i, k in self._in_links.items()
        }
        self._held_send_index = self.DeclareDiscreteState(np.full(L, -np.inf))
        empty = np.zeros((L, self._C, 2 + 2 * n))
        empty[:, :, 0] = -np.inf
        empty[:, :, 1] = np.inf
        self._buffer_index = self.DeclareDiscreteState(empty.ravel())
        self._senders_index = self.DeclareDiscreteState(np.zeros(3 * len(self._senders)))
        self._samples_index = self.DeclareDiscreteState(1)

        self.on_grid = nl.arrivals_on_grid(self._T, float(network.delay), network.delay_max)
        self._received_outputs = {}
        for i, k in self._in_links.items():
            if self.on_grid:
                port = self.DeclareStateOutputPort(f"follower{i}/received", self._received_index[i])
            else:
                port = self.DeclareVectorOutputPort(
                    f"follower{i}/received",
                    len(k) * 2 * n,
                    lambda context, out, i=i: self._calc_received(context, out, i),
                    prerequisites_of_calc={self.time_ticket(), self.xd_ticket()},
                )
            self._received_outputs[i] = port
        self._transmissions_output = self.DeclareStateOutputPort(
            "transmissions", self._senders_index
        )
        self.DeclareInitializationUnrestrictedUpdateEvent(self._on_initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._T, 0.0, self._on_periodic)

    # -- ports
    def get_state_input_port(self, follower: int):
        """x_j of follower ``follower`` (1-based)."""
        return self._state_inputs[follower]

    def get_leader_position_input_port(self):
        return self._leader_position

    def get_leader_velocity_input_port(self):
        return self._leader_velocity

    def get_trigger_input_port(self, follower: int):
        """The controller's trigger output of follower ``follower`` (1-based;
        transmit events only, None otherwise)."""
        return self._trigger_inputs.get(follower)

    def get_received_output_port(self, follower: int):
        return self._received_outputs[follower]

    def get_transmissions_output_port(self):
        return self._transmissions_output

    @property
    def links(self) -> list:
        return list(self._links)

    @property
    def senders(self) -> list:
        """The agents that transmit (0 the leader), in the order of the
        ``transmissions`` output."""
        return list(self._senders)

    # -- updates
    def _state_of(self, context, agent: int) -> np.ndarray:
        if agent == 0:
            return np.concatenate(
                (self._leader_position.Eval(context), self._leader_velocity.Eval(context))
            )
        return self._state_inputs[agent].Eval(context)

    def _on_initialize(self, context, state):
        discrete = state.get_mutable_discrete_state()
        two_n = 2 * self._n
        for i, ks in self._in_links.items():
            own = self._state_inputs[i].Eval(context)
            received = discrete.get_mutable_value(self._received_index[i])
            for slot in range(len(ks)):
                received[slot * two_n : (slot + 1) * two_n] = own
        self._sample(context, discrete, first=True)

    def _on_periodic(self, context, state):
        discrete = state.get_mutable_discrete_state()
        k = discrete.get_value(self._samples_index)[0]
        if context.get_time() < (k - 0.5) * self._T:
            return  # this instant's sample was taken at initialization
        self._sample(context, discrete, first=False)

    def _sample(self, context, discrete, first: bool) -> None:
        t = context.get_time()
        cfg = self._config
        senders = discrete.get_mutable_value(self._senders_index).reshape(-1, 3)
        buffer = discrete.get_mutable_value(self._buffer_index).reshape(
            len(self._links), self._C, -1
        )
        held_send = discrete.get_mutable_value(self._held_send_index)
        sent = {}
        for s in self._senders:
            row = senders[self._sender_index[s]]
            if self._events and s and not first:
                count = self._trigger_inputs[s].Eval(context)[1]
                if count == row[2]:
                    continue
                row[2] = count
            elif self._events and s:
                row[2] = self._trigger_inputs[s].Eval(context)[1]
            sent[s] = (int(row[0]), self._state_of(context, s))
            row[0] += 1
            row[1] = t
        for link, (s, _) in enumerate(self._links):
            if s in sent:
                p, x = sent[s]
                d, lost = nl.packet_draw(cfg.seed, link, p, cfg.delay, cfg.delay_max, cfg.loss)
                if not lost and t + d <= self._horizon + self._slack:
                    nl.put_packet(buffer[link], t, t + d, x)
        self._deliver(t, discrete, buffer, held_send)
        discrete.get_mutable_value(self._samples_index)[0] += 1

    def _deliver(self, t, discrete, buffer, held_send) -> None:
        two_n = 2 * self._n
        for i, ks in self._in_links.items():
            received = None
            for slot, link in enumerate(ks):
                k = nl.newest_arrived(buffer[link], held_send[link], t, self._slack)
                if k >= 0:
                    if received is None:
                        received = discrete.get_mutable_value(self._received_index[i])
                    received[slot * two_n : (slot + 1) * two_n] = buffer[link, k, 2:]
                    held_send[link] = buffer[link, k, 0]
                nl.take_arrived(buffer[link], t, self._slack)

    def _calc_received(self, context, output, i: int) -> None:
        """The held states at the context's time: packets arrived since the
        last sample replace the held ones (arrivals between samples)."""
        t = context.get_time()
        two_n = 2 * self._n
        value = context.get_discrete_state(self._received_index[i]).value().copy()
        buffer = (
            context.get_discrete_state(self._buffer_index)
            .value()
            .reshape(len(self._links), self._C, -1)
        )
        held_send = context.get_discrete_state(self._held_send_index).value()
        for slot, link in enumerate(self._in_links[i]):
            k = nl.newest_arrived(buffer[link], held_send[link], t, self._slack)
            if k >= 0:
                value[slot * two_n : (slot + 1) * two_n] = buffer[link, k, 2:]
        output.SetFromVector(value)


def collect_packets(network: Network, log, t_end: float) -> nl.PacketLog:
    """The fate of every packet of a run from the ``transmissions`` log
    (``log``, a VectorLog per step) and the network's draws."""
    data = log.data()
    send_times = {}
    for k, s in enumerate(network.senders):
        counts, last = data[3 * k], data[3 * k + 1]
        idx = np.flatnonzero(np.diff(np.concatenate(([0.0], counts))) > 0)
        send_times[s] = last[idx].copy()
    cfg = network._config
    return nl.packet_log(
        send_times,
        network.links,
        t_end,
        seed=cfg.seed,
        delay=cfg.delay,
        delay_max=cfg.delay_max,
        loss=cfg.loss,
    )
