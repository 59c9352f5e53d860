"""The network between the agents: sampled, delayed and lossy links
(docs/modelling-choices.md, "The network"). The math is in
:mod:`drake_el.network_laws`."""

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer, Multiplexer

from drake_el import network_laws as nl
from drake_el.scenario import NetworkConfig


class NetworkLinks(LeafSystem):
    """Every link of the graph (or of the union of a schedule's graphs).

    .. pydrake_system::

        name: links
        input_ports:
        - senders
        - follower1/trigger (transmit events only)
        - follower1/samples (transmit events only)
        - ...
        output_ports:
        - received
        - transmissions
        - events

    ``senders`` is [x_1; ...; x_N; q_0; v_0] (x_j = [q_j; v_j]). Every
    ``sample_period`` (an unrestricted update, offset 0, and at
    initialization) each sender transmits its [q; v] on each of its links;
    each packet gets a delay and a loss draw
    (:func:`drake_el.network_laws.packet_draw`, from the seed alone).

    ``transmit: events``: a follower transmits at t = 0 (its initial state)
    and at each of its events, the packet it sends at its event t_c being
    its controller's sample: ``follower<j>/trigger`` ([t_k, events so far,
    ...]) and ``follower<j>/samples`` (its last ``outbox`` samples [t_c;
    x_j(t_c)], slot c mod ``outbox``), the controller's state outputs. Its
    send time is t_c and its arrival t_c + delay. The network books the
    packets of the events since its last sample at its next one (Drake
    runs the network's sample and the checks of one instant together, and
    an event between samples is an update of the controller alone); until
    then the ``received`` output takes them from those inputs, so each is
    held from t_c + delay on, as if it had been booked at t_c. ``outbox``
    (:func:`drake_el.network_laws.outbox_size`) bounds the events of a
    follower between two samples. ``events`` is the ``trigger`` inputs'
    [t_k, events so far] per follower (logged every step: the send times).

    ``received`` is, follower by follower, [y_1; ...; y_K]: the state held
    from each link into follower i (in the order of
    :func:`network_laws.in_links`): the
    packet with the latest send time among those arrived, the receiver's own
    initial state until the first arrives. The unrestricted update runs
    before the controllers' discrete updates at the same instant, so a
    packet that arrives at a sample instant is seen by a check there (a zero
    delay is no delay). When arrivals can fall between samples (a random or
    non-whole delay, or transmit events), the output applies the packets
    arrived by the context's time itself.

    Discrete state: ``received`` (the output), ``held_send`` (send time of
    each link's held packet, -inf for none; not kept by ideal links, which
    hold every packet at once), ``buffer`` (the packets in flight, per link;
    none for ideal links), ``book`` ([samples taken; per sender: packets
    sent, time of the last, last event count seen]).
    ``transmissions`` is ``book``.
    """

    def __init__(
        self,
        network: NetworkConfig,
        all_links: list,
        num_followers: int,
        n: int,
        *,
        horizon: float,
        outbox: int = 1,
    ):
        super().__init__()
        self.config = network
        self._T = float(network.sample_period)
        self.links = list(all_links)
        self._n = n
        self._N = num_followers
        self._events = network.transmit == "events"
        d_max = network.delay if network.delay_max is None else network.delay_max
        self._horizon = float(horizon)
        self._C = nl.buffer_capacity(self._T, float(d_max), self._horizon)
        self._slack = nl.ARRIVAL_SLACK * self._T
        self.senders = sorted({s for s, _ in self.links})
        self._sender_index = {s: k for k, s in enumerate(self.senders)}
        # Rows of the senders input (reshaped to (N + 1, 2 n)): the leader last.
        self._row = {s: (s - 1 if s else num_followers) for s in self.senders}
        self._sender_rows = np.array([self._row[s] for s in self.senders])
        L = len(self.links)
        # Ideal links (no delay, no loss, every sample): held = sent, no buffer.
        self._ideal = (
            float(network.delay) == 0.0
            and network.delay_max in (None, 0.0)
            and float(network.loss) == 0.0
            and not self._events
        )

        self._senders_input = self.DeclareVectorInputPort("senders", 2 * n * (num_followers + 1))
        self._trigger_inputs = {}
        self._samples_inputs = {}
        self.outbox = int(outbox)
        if self._events:
            for j in self.senders:
                if j:
                    self._trigger_inputs[j] = self.DeclareVectorInputPort(f"follower{j}/trigger", 3)
                    self._samples_inputs[j] = self.DeclareVectorInputPort(
                        f"follower{j}/samples", self.outbox * (1 + 2 * n)
                    )
        # Per events sender: the links out of it.
        self._out_links = {
            j: [k for k, (s, _) in enumerate(self.links) if s == j] for j in self._trigger_inputs
        }

        self._in_links = {i: nl.in_links(self.links, i) for i in range(1, num_followers + 1)}
        # The links in the order of the received output (follower by follower).
        self._order = [k for i in range(1, num_followers + 1) for k in self._in_links[i]]
        self._all_rows = np.array([self._row[self.links[k][0]] for k in self._order], dtype=int)
        self.received_sizes = [len(self._in_links[i]) * 2 * n for i in range(1, num_followers + 1)]
        self._received_index = self.DeclareDiscreteState(len(self._order) * 2 * n)
        self._held_send_index = self.DeclareDiscreteState(np.full(L, -np.inf))
        empty = np.zeros((L, 0 if self._ideal else self._C, 2 + 2 * n))
        empty[:, :, 0] = -np.inf
        empty[:, :, 1] = np.inf
        self._buffer_index = self.DeclareDiscreteState(empty.ravel())
        self.book_index = self.DeclareDiscreteState(np.zeros(1 + 3 * len(self.senders)))

        self.on_grid = (
            nl.arrivals_on_grid(self._T, float(network.delay), network.delay_max)
            and not self._events
        )
        self._slot_of = {link: slot for slot, link in enumerate(self._order)}
        if self.on_grid:
            self.DeclareStateOutputPort("received", self._received_index)
        else:
            tickets = {self.time_ticket(), self.xd_ticket()}
            for port in [*self._trigger_inputs.values(), *self._samples_inputs.values()]:
                tickets.add(self.input_port_ticket(port.get_index()))
            self.DeclareVectorOutputPort(
                "received",
                len(self._order) * 2 * n,
                self._calc_received,
                prerequisites_of_calc=tickets,
            )
        self.DeclareStateOutputPort("transmissions", self.book_index)
        self.event_followers = list(self._trigger_inputs)
        self.DeclareVectorOutputPort(
            "events",
            2 * len(self.event_followers),
            self._calc_events,
            prerequisites_of_calc={
                self.input_port_ticket(p.get_index()) for p in self._trigger_inputs.values()
            }
            or {self.nothing_ticket()},
        )
        self.DeclareInitializationUnrestrictedUpdateEvent(self._on_initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._T, 0.0, self._on_periodic)

    # -- updates
    def _on_initialize(self, context, state):
        discrete = state.get_mutable_discrete_state()
        X = self._senders_input.Eval(context).reshape(self._N + 1, -1)
        # Nothing received yet: each receiver holds its own initial state.
        receivers = np.array([self.links[k][1] - 1 for k in self._order], dtype=int)
        discrete.get_mutable_value(self._received_index)[:] = X[receivers].ravel()
        book = discrete.get_mutable_value(self.book_index)
        self._sample(context, discrete, X, book, first=True)

    def _on_periodic(self, context, state):
        discrete = state.get_mutable_discrete_state()
        book = discrete.get_mutable_value(self.book_index)
        t = context.get_time()
        if t < (book[0] - 0.5) * self._T:
            return  # this instant's sample was taken at initialization
        X = self._senders_input.Eval(context).reshape(self._N + 1, -1)
        if self._ideal:  # every packet held at once
            discrete.get_mutable_value(self._received_index)[:] = X[self._all_rows].ravel()
            book[0] += 1
            book[1::3] += 1
            book[2::3] = t
            return
        self._sample(context, discrete, X, book, first=False)

    def _sample(self, context, discrete, X, book, first: bool) -> None:
        t = context.get_time()
        book[0] += 1
        senders = book[1:].reshape(-1, 3)
        if self._ideal:
            discrete.get_mutable_value(self._received_index)[:] = X[self._all_rows].ravel()
            senders[:, 0] += 1
            senders[:, 1] = t
            return
        held_send = discrete.get_mutable_value(self._held_send_index)
        cfg = self.config
        buffer = discrete.get_mutable_value(self._buffer_index).reshape(
            len(self.links), self._C, -1
        )
        sent = {}  # sender: [(packet number, send time, state sent)]
        for s in self.senders:
            row = senders[self._sender_index[s]]
            if self._events and s:
                count = self._trigger_inputs[s].Eval(context)[1]
                if first:
                    packets = [(t, X[self._row[s]])]
                else:
                    # The controller's samples of its events since the last sample.
                    packets = self._event_samples(context, s, row[2], count)
                row[2] = count
            else:
                packets = [(t, X[self._row[s]])]
            sent[s] = []
            for t_send, x in packets:
                sent[s].append((int(row[0]), t_send, x))
                row[0] += 1
                row[1] = t_send
        for link, (s, _) in enumerate(self.links):
            for number, t_send, x in sent.get(s, ()):
                d, lost = nl.packet_draw(cfg.seed, link, number, cfg.delay, cfg.delay_max, cfg.loss)
                if not lost and t_send + d <= self._horizon + self._slack:
                    nl.put_packet(buffer[link], t_send, t_send + d, x)
        self._deliver(t, discrete, buffer, held_send)

    def _deliver(self, t, discrete, buffer, held_send) -> None:
        two_n = 2 * self._n
        received = discrete.get_mutable_value(self._received_index)
        for slot, link in enumerate(self._order):
            k = nl.newest_arrived(buffer[link], held_send[link], t, self._slack)
            if k >= 0:
                received[slot * two_n : (slot + 1) * two_n] = buffer[link, k, 2:]
                held_send[link] = buffer[link, k, 0]
            nl.take_arrived(buffer[link], t, self._slack)

    def _calc_received(self, context, output) -> None:
        """The held states at the context's time: packets arrived since the
        last sample replace the held ones (arrivals between samples)."""
        t = context.get_time()
        two_n = 2 * self._n
        value = context.get_discrete_state(self._received_index).value().copy()
        buffer = (
            context.get_discrete_state(self._buffer_index)
            .value()
            .reshape(len(self.links), self._C, -1)
        )
        held_send = context.get_discrete_state(self._held_send_index).value()
        for slot, link in enumerate(self._order):
            k = nl.newest_arrived(buffer[link], held_send[link], t, self._slack)
            if k >= 0:
                value[slot * two_n : (slot + 1) * two_n] = buffer[link, k, 2:]
        if self._events:
            self._apply_unbooked(context, t, value)
        output.SetFromVector(value)

    def _event_samples(self, context, j: int, seen: float, count: float) -> list:
        """[(t_c, x_j(t_c))] of follower j's events seen + 1 .. count, from
        its controller's ``samples``."""
        if count - seen > self.outbox:
            raise RuntimeError(
                f"network: follower{j} had {count - seen:g} events between two samples, "
                f"more than the {self.outbox} its controller keeps"
            )
        slots = self._samples_inputs[j].Eval(context).reshape(self.outbox, -1)
        out = []
        for c in range(int(seen) + 1, int(count) + 1):
            row = slots[c % self.outbox]
            out.append((float(row[0]), row[1:].copy()))
        return out

    def unbooked_events(self, context) -> dict[int, list[tuple[int, float, np.ndarray]]]:
        """transmit events: per follower with events since the last sample
        (not booked yet: the count its ``trigger`` input gives is not the one
        ``book`` saw), [(the number its packet gets, t_c, x_j(t_c))]."""
        book = context.get_discrete_state(self.book_index).value()
        out = {}
        for j, port in self._trigger_inputs.items():
            k = self._sender_index[j]
            number = int(book[1 + 3 * k])
            count = port.Eval(context)[1]
            if number > 0 and count != book[3 + 3 * k]:  # nothing booked yet: not started
                samples = self._event_samples(context, j, book[3 + 3 * k], count)
                out[j] = [(number + m, t_c, x) for m, (t_c, x) in enumerate(samples)]
        return out

    def _apply_unbooked(self, context, t: float, value: np.ndarray) -> None:
        """transmit events: the packets of the events since the last sample
        hold from t_c + delay on, unless lost; they are the newest of their
        sender's, the last the newest."""
        two_n = 2 * self._n
        cfg = self.config
        for j, packets in self.unbooked_events(context).items():
            for link in self._out_links[j]:
                for number, t_c, x in reversed(packets):  # the newest first
                    d, lost = nl.packet_draw(
                        cfg.seed, link, number, cfg.delay, cfg.delay_max, cfg.loss
                    )
                    arrival = t_c + d
                    if lost or arrival > t + self._slack or arrival > self._horizon + self._slack:
                        continue
                    slot = self._slot_of[link]
                    value[slot * two_n : (slot + 1) * two_n] = x
                    break

    def _calc_events(self, context, output) -> None:
        values = [self._trigger_inputs[j].Eval(context)[:2] for j in self.event_followers]
        output.SetFromVector(np.concatenate(values) if values else np.zeros(0))


class Network(Diagram):
    """The network between the arms' states and the graph mux: the agents'
    states stacked by a Multiplexer (``senders``) into :class:`NetworkLinks`
    (``links``), whose docstring gives the model.

    .. pydrake_system::

        name: network
        input_ports:
        - follower1/state
        - ...
        - followerN/state
        - leader/position
        - leader/velocity
        - follower1/trigger (transmit events only)
        - follower1/samples (transmit events only)
        - ...
        output_ports:
        - follower1/received
        - ...
        - followerN/received
        - transmissions
        - events
    """

    def __init__(
        self,
        network: NetworkConfig,
        all_links: list,
        num_followers: int,
        n: int,
        *,
        horizon: float,
        outbox: int = 1,
    ):
        super().__init__()
        N = num_followers
        builder = DiagramBuilder()
        mux = builder.AddNamedSystem("senders", Multiplexer([2 * n] * N + [n, n]))
        links = builder.AddNamedSystem(
            "links", NetworkLinks(network, all_links, N, n, horizon=horizon, outbox=outbox)
        )
        builder.Connect(mux.get_output_port(), links.GetInputPort("senders"))
        for j in range(1, N + 1):
            builder.ExportInput(mux.get_input_port(j - 1), f"follower{j}/state")
        builder.ExportInput(mux.get_input_port(N), "leader/position")
        builder.ExportInput(mux.get_input_port(N + 1), "leader/velocity")
        for j in links.senders:
            if j and network.transmit == "events":
                for name in (f"follower{j}/trigger", f"follower{j}/samples"):
                    builder.ExportInput(links.GetInputPort(name), name)
        # One state (or calc) output of every link, split per follower in C++.
        split = builder.AddNamedSystem("received", Demultiplexer(links.received_sizes))
        builder.Connect(links.GetOutputPort("received"), split.get_input_port())
        for i in range(1, N + 1):
            builder.ExportOutput(split.get_output_port(i - 1), f"follower{i}/received")
        builder.ExportOutput(links.GetOutputPort("transmissions"), "transmissions")
        builder.ExportOutput(links.GetOutputPort("events"), "events")
        builder.BuildInto(self)
        self.set_name("network")
        self.links_system = links
        self.config = network
        self.links = links.links
        self.senders = links.senders
        self._events = network.transmit == "events"

    def get_state_input_port(self, follower: int):
        """x_j of follower ``follower`` (1-based)."""
        return self.GetInputPort(f"follower{follower}/state")

    def get_leader_position_input_port(self):
        return self.GetInputPort("leader/position")

    def get_leader_velocity_input_port(self):
        return self.GetInputPort("leader/velocity")

    def get_trigger_input_port(self, follower: int):
        """The controller's trigger output of follower ``follower`` (1-based;
        transmit events only, None otherwise)."""
        if self._events and self.HasInputPort(f"follower{follower}/trigger"):
            return self.GetInputPort(f"follower{follower}/trigger")
        return None

    def get_samples_input_port(self, follower: int):
        """The controller's samples output of follower ``follower``
        (1-based; transmit events only, None otherwise)."""
        if self._events and self.HasInputPort(f"follower{follower}/samples"):
            return self.GetInputPort(f"follower{follower}/samples")
        return None

    def get_received_output_port(self, follower: int):
        return self.GetOutputPort(f"follower{follower}/received")

    def get_transmissions_output_port(self):
        return self.GetOutputPort("transmissions")

    def get_events_output_port(self):
        """[t_k, events so far] of each follower that transmits at events
        (``links.event_followers``), logged every step for the send times."""
        return self.GetOutputPort("events")


def collect_packets(network: Network, context, t_end: float, log=None) -> nl.PacketLog:
    """The fate of every packet of a run that ended at ``t_end`` with the
    root ``context``, from the network's draws and its send times: with
    ``transmit: events`` t = 0 and each event time of the ``events`` log
    (``log``, a per-step VectorLog: every event ends a step), or the
    samples k x period (the grid Drake's periodic events use), as many as
    the network took."""
    cfg = network.config
    links = network.links_system
    if links.event_followers and log is None:
        raise ValueError("log: transmit events needs the log of the network's events output")
    book = links.GetMyContextFromRoot(context).get_discrete_state(links.book_index).value()
    send_times = {}
    for k, s in enumerate(network.senders):
        send_times[s] = np.arange(int(book[1 + 3 * k])) * float(cfg.sample_period)
    if log is not None:
        data = log.data()
        for m, j in enumerate(links.event_followers):
            t_k, counts = data[2 * m], data[2 * m + 1]
            steps = np.diff(np.concatenate(([0.0], counts)))
            if np.any(steps > 1):
                raise RuntimeError(f"network: follower{j}'s events log skips an event")
            times = np.concatenate(([0.0], t_k[steps > 0]))
            send_times[j] = times[times <= t_end] if book[0] > 0 else times[:0]
    return nl.packet_log(
        send_times,
        network.links,
        t_end,
        seed=cfg.seed,
        delay=cfg.delay,
        delay_max=cfg.delay_max,
        loss=cfg.loss,
    )
