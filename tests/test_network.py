"""The network section: sampled, delayed and lossy links, switching graphs
(drake_el.systems.network, drake_el.network_laws; docs/modelling-choices.md,
"The network")."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from drake_el import network_laws as nl
from drake_el.results import read_run, write_run
from drake_el.scenario import (
    GraphPhase,
    NetworkConfig,
    ScenarioError,
    load_scenario,
    replace,
    scheduled_graphs,
)
from drake_el.simulate import run
from drake_el.systems.graph_mux import NetworkGraphMux
from drake_el.systems.network import Network

RING = [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
PERIODIC = "trigger: {mode: periodic}\nsimulation: {log_period: 0.001}\n"


def periodic(t_final: float, **changes):
    return replace(load_scenario(data=f"t_final: {t_final}\n{PERIODIC}"), **changes)


# -------------------------------------------------- the closed loop, ideal


def test_an_ideal_network_is_no_network():
    """sample_period = check period, delay 0, loss 0: the checks see what
    they see without a network (the same events, the same trajectories)."""
    base = periodic(0.2)
    ideal = replace(base, network=NetworkConfig(sample_period=base.trigger.period))
    a, b = run(base), run(ideal)
    assert a.complete and b.complete
    assert sum(len(e) for e in a.events) > 20
    for ea, eb in zip(a.events, b.events):
        np.testing.assert_array_equal(ea, eb)
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.v, a.v, rtol=0, atol=1e-9)
    assert a.packets is None and b.packets is not None
    assert np.all(b.packets.fate == nl.DELIVERED)
    np.testing.assert_array_equal(b.packets.delivery_time, b.packets.send_time)


def test_a_delay_changes_the_run():
    """A delay of two samples is not the ideal network (the test above
    could not pass by a network that is never read)."""
    base = periodic(0.2)
    delayed = replace(base, network=NetworkConfig(delay=0.002))
    a, b = run(base), run(delayed)
    assert any(len(x) != len(y) or not np.array_equal(x, y) for x, y in zip(a.events, b.events))


def test_a_single_phase_schedule_is_the_fixed_graph():
    """A schedule of the scenario's own graph (the switching mux, no
    network) gives the fixed graph's events."""
    base = periodic(0.15)
    g = base.graph
    phase = GraphPhase(start=0.0, adjacency=g.adjacency, pinning=g.pinning)
    switched = replace(base, **{"graph.schedule": [phase]})
    a, b = run(base), run(switched)
    for ea, eb in zip(a.events, b.events):
        np.testing.assert_array_equal(ea, eb)
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)


# ------------------------------------- the network against a NumPy loop


def sender_state(agent: int, t: float, n: int = 2) -> np.ndarray:
    """A known [q; v] per agent (0 the leader)."""
    k = np.arange(2 * n)
    return np.sin((agent + 1) * 3.0 * t + 0.7 * k) + 0.1 * agent


class Senders(LeafSystem):
    """follower1..N states and the leader's position and velocity, from
    sender_state."""

    def __init__(self, N: int, n: int):
        super().__init__()
        self._n = n
        for j in range(1, N + 1):
            self.DeclareVectorOutputPort(
                f"follower{j}/state",
                2 * n,
                lambda c, out, j=j: out.SetFromVector(sender_state(j, c.get_time(), n)),
            )
        self.DeclareVectorOutputPort(
            "leader/position",
            n,
            lambda c, out: out.SetFromVector(sender_state(0, c.get_time())[:n]),
        )
        self.DeclareVectorOutputPort(
            "leader/velocity",
            n,
            lambda c, out: out.SetFromVector(sender_state(0, c.get_time())[n:]),
        )


class Checks(LeafSystem):
    """Every ``period`` (a discrete update, as a controller's check): records
    [t; local differences of every follower]."""

    def __init__(self, N: int, n: int, period: float):
        super().__init__()
        self._inputs = [self.DeclareVectorInputPort(f"follower{i + 1}", 2 * n) for i in range(N)]
        self._index = self.DeclareDiscreteState(1 + 2 * n * N)
        self.DeclareStateOutputPort("seen", self._index)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._check)

    def _check(self, context, discrete):
        values = [p.Eval(context) for p in self._inputs]
        discrete.get_mutable_vector(self._index).SetFromVector(
            np.concatenate(([context.get_time()], *values))
        )


def drake_checks(network: NetworkConfig, graph, t_final: float, N: int = 4, n: int = 2):
    """(check times, local differences (K, N, 2n), packet log) of the
    Network and its mux alone, driven by sender_state."""
    graphs = scheduled_graphs(graph)
    links = nl.links([(a, b) for _, a, b in graphs])
    builder = DiagramBuilder()
    src = builder.AddSystem(Senders(N, n))
    net = builder.AddSystem(Network(network, links, N, n, horizon=t_final))
    mux = builder.AddSystem(NetworkGraphMux(graphs, graph.schedule_period, links, n))
    checks = builder.AddSystem(Checks(N, n, network.sample_period))
    for j in range(1, N + 1):
        builder.Connect(src.GetOutputPort(f"follower{j}/state"), net.get_state_input_port(j))
        builder.Connect(src.GetOutputPort(f"follower{j}/state"), mux.get_state_input_port(j - 1))
        builder.Connect(net.get_received_output_port(j), mux.get_received_input_port(j - 1))
        builder.Connect(mux.get_local_differences_output_port(j - 1), checks.get_input_port(j - 1))
    builder.Connect(src.GetOutputPort("leader/position"), net.get_leader_position_input_port())
    builder.Connect(src.GetOutputPort("leader/velocity"), net.get_leader_velocity_input_port())
    seen = LogVectorOutput(checks.get_output_port(), builder, 0.0)
    sent = LogVectorOutput(net.get_transmissions_output_port(), builder, 0.0)
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.Initialize()
    sim.AdvanceTo(t_final)
    data = seen.FindLog(sim.get_context()).data()
    times, first = np.unique(data[0], return_index=True)
    keep = times > 0  # the first record holds the state before any check
    diffs = data[1:, first[keep]].T.reshape(-1, N, 2 * n)

    from drake_el.systems.network import collect_packets

    packets = collect_packets(net, sim.get_context(), t_final)
    book = sent.FindLog(sim.get_context()).data()[:, -1]
    for k, s in enumerate(net.senders):  # the send times, as the network's book has them
        mine = np.unique(packets.send_time[packets.sender == s])
        assert book[1 + 3 * k] == len(mine)
        np.testing.assert_allclose(book[2 + 3 * k], mine[-1], rtol=0, atol=1e-15)
    return times[keep], diffs, packets, links


def numpy_checks(times, graph, links, period: float, delay, packets, N=4, n=2):
    """The same, from the definitions: every sender transmits at k * period;
    a packet not lost (its fate read from the log) arrives ``delay`` later
    (None: at the delivery time the log gives); at each check the receiver
    holds the newest arrived by send time (its own initial state before
    any), and eq. (7) uses the graph in force then."""
    starts = [s for s, _, _ in scheduled_graphs(graph)]
    out = np.zeros((len(times), N, 2 * n))
    lost, arrival = {}, {}
    for s, r, ts, td, f in zip(
        packets.sender, packets.receiver, packets.send_time, packets.delivery_time, packets.fate
    ):
        key = (int(s), int(r), round(float(ts) / period))
        lost[key] = f == nl.LOST
        arrival[key] = ts + delay if delay is not None else td
    for k, t in enumerate(times):
        _, A, b = scheduled_graphs(graph)[nl.phase_at(t, starts, graph.schedule_period)]
        for i in range(1, N + 1):
            x_i = sender_state(i, t)
            total = np.zeros(2 * n)
            for s, r in links:
                if r != i:
                    continue
                w = b[i - 1] if s == 0 else A[i - 1][s - 1]
                held = sender_state(i, 0.0)
                for p in range(int(round(t / period)), -1, -1):  # newest sent first
                    if not lost[(s, i, p)] and arrival[(s, i, p)] <= t + 1e-12:
                        held = sender_state(s, p * period)
                        break
                total += w * (x_i - held)
            out[k, i - 1] = total
    return out


SWITCHING = load_scenario(
    data="""
graph:
  adjacency: [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
  pinning: [1, 0, 1, 0]
  schedule:
  - {start: 0.0, adjacency: [[0, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 1, 0]], pinning: [1, 0, 1, 0]}
  - {start: 0.0105, adjacency: [[0, 0, 0, 1], [0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0]], pinning: [0, 1, 0, 1]}
  schedule_period: 0.02
"""
).graph


@pytest.mark.parametrize(
    "delay, loss, graph",
    [
        (0.0, 0.0, None),
        (0.003, 0.0, None),
        (0.0025, 0.0, None),  # arrivals between samples
        (0.002, 0.4, None),
        (0.001, 0.3, SWITCHING),
        ((0.0, 0.006), 0.2, None),  # uniform delays: out of order
    ],
)
def test_network_matches_a_numpy_loop(delay, loss, graph):
    """Check for check: the local differences a controller's check sees."""
    graph = graph or load_scenario().graph
    T, t_final = 0.001, 0.05
    low, high = delay if isinstance(delay, tuple) else (delay, None)
    cfg = NetworkConfig(sample_period=T, delay=low, delay_max=high, loss=loss, seed=7)
    times, diffs, packets, links = drake_checks(cfg, graph, t_final)
    assert len(times) == 49  # checks at 1..49 ms (the one at t_final is not taken)
    if loss:
        assert 0 < np.sum(packets.fate == nl.LOST) < len(packets.fate)
    if high is not None:
        assert np.sum(packets.fate == nl.STALE) > 10  # out of order, not held
    expected = numpy_checks(times, graph, links, T, None if high else low, packets)
    np.testing.assert_allclose(diffs, expected, rtol=0, atol=1e-12)


# ------------------------------------------------ packets, seeds, extremes


def test_the_seed_gives_the_same_packets():
    s = periodic(0.05, network=NetworkConfig(delay=0.001, delay_max=0.01, loss=0.2, seed=11))
    a, b = run(s), run(s)
    for key, value in a.packets.arrays().items():
        np.testing.assert_array_equal(value, b.packets.arrays()[key])
    other = run(replace(s, **{"network.seed": 12}))
    assert not np.array_equal(other.packets.fate, a.packets.fate)


def test_packet_draws_are_fixed_numbers():
    """The draws of a seed do not depend on the machine or on global state."""
    np.random.seed(0)
    first = nl.packet_draw(5, 2, 3, 0.0, 0.05, 0.5)
    np.random.seed(1)
    assert nl.packet_draw(5, 2, 3, 0.0, 0.05, 0.5) == first
    rng = np.random.default_rng([5, 2, 0])
    u = rng.random((2, nl.DRAW_BLOCK))
    assert first == (0.05 * u[0, 3], bool(u[1, 3] < 0.5))


@pytest.mark.parametrize(
    "network",
    [NetworkConfig(loss=1.0), NetworkConfig(delay=1.0)],
    ids=["loss 1", "delay above the horizon"],
)
def test_nothing_arrives_and_the_run_ends_clearly(network, tmp_path):
    r = run(periodic(0.05, network=network))
    assert r.complete, r.reason
    assert not np.any(r.packets.fate == nl.DELIVERED)
    summary = write_run(tmp_path, r, figures=False, replay=False)
    assert summary["network"]["mean_held_age"] is None
    assert summary["network"]["packets_lost" if network.loss else "packets_in_flight"] == len(
        r.packets.fate
    )


def test_packets_are_written_and_read_back(tmp_path):
    r = run(periodic(0.05, network=NetworkConfig(delay=0.0, delay_max=0.004, loss=0.1, seed=2)))
    summary = write_run(tmp_path, r, figures=False, replay=False)
    assert "packets.npz" in summary["files"]
    net = summary["network"]
    assert net["transmissions_per_follower"] == [50] * 4
    assert net["packets"] == 50 * 6  # 4 ring links, 2 pinned
    assert 0 < net["packets_lost"] < net["packets"]
    assert 0 < net["mean_held_age"] <= net["max_held_age"] <= 0.05
    back = read_run(tmp_path)
    for key, value in r.packets.arrays().items():
        np.testing.assert_array_equal(back.packets.arrays()[key], value)


@pytest.mark.parametrize(
    "mode, changes",
    [
        ("periodic", {}),
        ("witness", {}),
        # checks every 0.5 ms, no time regularization: events 0.5 ms apart
        ("periodic", {"trigger.period": 0.0005, "trigger.min_interval": 0.0}),
    ],
    ids=["periodic", "witness", "two checks per sample"],
)
def test_events_mode_transmits_at_events(mode, changes):
    """transmit: events: a follower sends at t = 0 and at each of its
    events (in witness mode between the samples; with two checks per
    sample, two events between samples), nothing else; the leader every
    sample; each packet arrives its delay after its event."""
    s = replace(
        periodic(0.1 if mode == "periodic" else 0.03),
        network=NetworkConfig(transmit="events", delay=0.002, loss=0.2, seed=3),
        **{"trigger.mode": mode, **changes},
    )
    r = run(s)
    assert r.complete, r.reason
    T = r.scenario.network.sample_period
    off_grid = 0
    for i, events in enumerate(r.events):
        mine = r.packets.sender == i + 1
        np.testing.assert_allclose(
            np.unique(r.packets.send_time[mine]), np.concatenate(([0.0], events)), atol=1e-12
        )
        off_grid += np.sum(np.abs(events / T - np.round(events / T)) > 1e-6)
    assert (off_grid > 0) == (mode == "witness" or bool(changes))
    if changes:  # some events 0.5 ms apart: two between two samples
        assert any(np.any(np.diff(e) < 0.75 * T) for e in r.events)
    sent = r.packets.fate != nl.LOST
    np.testing.assert_allclose(
        r.packets.delivery_time[sent], r.packets.send_time[sent] + 0.002, atol=1e-12
    )
    assert np.unique(r.packets.send_time[r.packets.sender == 0]).size == round(s.t_final / T)


@pytest.mark.parametrize(
    "changes",
    [
        {"trigger.mode": "witness"},
        {"trigger.mode": "periodic", "trigger.period": 0.0005, "trigger.min_interval": 0.0},
    ],
    ids=["witness", "two checks per sample"],
)
def test_events_mode_holds_the_sample_of_each_event_from_its_arrival(changes):
    """Witness mode (events between samples) or two checks per sample (two
    events between samples), a delay below the sample period, losses:
    stopped every 0.25 ms, each follower's received state of each link is the sender's
    sample (its controller's samples output) at the newest of its events
    t_k (or t = 0) whose packet is not lost and has arrived (t_k + delay
    <= t), its own initial state before any."""
    from drake_el.builder import build_diagram
    from drake_el.simulate import make_simulator
    from drake_el.systems.network import collect_packets

    d, t_final = 0.0004, 0.025  # most arrive before the sample that books them
    s = replace(
        periodic(t_final),
        network=NetworkConfig(transmit="events", delay=d, loss=0.3, seed=5),
        **changes,
    )
    built = build_diagram(s)
    sim = make_simulator(built)
    ctx = sim.get_mutable_context()
    N = s.num_followers
    links = built.network.links
    samples = {j: [] for j in range(1, N + 1)}  # (t_k, x_j(t_k)) per follower
    stops = []  # (t, received per follower)
    for t in np.arange(0.0, t_final + 1e-12, 0.00025):
        sim.AdvanceTo(t)
        for j, part in enumerate(built.followers, start=1):
            c = part.controller.GetMyContextFromRoot(ctx)
            _, count, _ = part.controller.get_trigger_output_port().Eval(c)
            outbox = part.controller.get_samples_output_port().Eval(c).reshape(-1, 5)
            t_k, x = outbox[int(count) % len(outbox)][0], outbox[int(count) % len(outbox)][1:]
            if not samples[j] or samples[j][-1][0] != t_k:
                samples[j].append((t_k, x.copy()))
        received = [
            built.network.get_received_output_port(i).Eval(built.network.GetMyContextFromRoot(ctx))
            for i in range(1, N + 1)
        ]
        stops.append((t, received))
    log = collect_packets(built.network, ctx, t_final, built.network_logger.FindLog(ctx))
    assert 0 < np.sum(log.fate == nl.LOST) < len(log.fate)
    x0 = {j: samples[j][0][1] for j in samples}
    checked = 0
    for t, received in stops:
        for i in range(1, N + 1):
            for slot, k in enumerate(nl.in_links(links, i)):
                j = links[k][0]
                if j == 0:
                    continue  # the leader: periodic
                mine = (log.sender == j) & (log.receiver == i)
                expected = x0[i]
                for p, (t_k, x) in enumerate(samples[j]):
                    np.testing.assert_allclose(log.send_time[mine][p], t_k, atol=1e-12)
                    if log.fate[mine][p] != nl.LOST and t_k + d <= t + 1e-12:
                        expected = x
                np.testing.assert_allclose(received[i - 1][4 * slot : 4 * slot + 4], expected)
                checked += 1
    assert checked > 100
    assert sum(len(v) for v in samples.values()) > 3 * N  # events, not only t = 0


# -------------------------------------------------------------- refusals


@pytest.mark.parametrize(
    "yaml, key",
    [
        ("network: {delay: -0.01}", "network.delay"),
        ("network: {delay: 0.02, delay_max: 0.01}", "network.delay_max"),
        ("network: {loss: 1.5}", "network.loss"),
        ("network: {loss: -0.1}", "network.loss"),
        ("network: {sample_period: 0}", "network.sample_period"),
        ("network: {transmit: sometimes}", "network.transmit"),
        ("network: {seed: -3}", "network.seed"),
        ("network: {transmit: events}\ntrigger: {mode: continuous}", "network.transmit"),
        (
            "network: {transmit: events, sample_period: 1.0}\ntrigger: {min_interval: 0}",
            "network.transmit",
        ),
        (
            f"graph: {{schedule: [{{start: 0.2, adjacency: {RING}, pinning: [1, 0, 1, 0]}}, "
            f"{{start: 0.1, adjacency: {RING}, pinning: [1, 0, 1, 0]}}]}}",
            "graph.schedule[1].start",
        ),
        (
            "graph: {schedule: [{start: 0, adjacency: [[0, 1], [1, 0]], pinning: [1, 0, 1, 0]}]}",
            "graph.schedule[0].adjacency",
        ),
        ("graph: {schedule_period: 0.5}", "graph.schedule_period"),
        (
            f"graph: {{schedule: [{{start: 0, adjacency: {RING}, pinning: [0, 0, 0, 0]}}], "
            "schedule_period: 1.0}",
            "graph.schedule",
        ),
    ],
)
def test_bad_values_are_refused_in_one_line(yaml, key):
    with pytest.raises(ScenarioError) as e:
        load_scenario(data=yaml)
    message = str(e.value)
    assert message.startswith(f"{key}:") and "\n" not in message, message


def test_a_jointly_connected_schedule_is_accepted():
    """Neither graph of examples/switching.yaml has a spanning tree alone;
    their union has: accepted (and each alone refused as the fixed graph)."""
    from pathlib import Path

    s = load_scenario(Path(__file__).resolve().parent.parent / "examples" / "switching.yaml")
    for phase in s.graph.schedule:
        with pytest.raises(ScenarioError):
            replace(
                s,
                **{"graph.schedule": [], "graph.schedule_period": 0.0},
                **{"graph.adjacency": phase.adjacency, "graph.pinning": phase.pinning},
            )


def test_a_longer_run_than_t_final_keeps_its_late_packets():
    """run(t_final=...) past the scenario's t_final: packets due after the
    scenario's t_final but within the run are delivered, as in a scenario
    with that t_final."""
    s = periodic(0.02, network=NetworkConfig(delay=0.03))
    a, b = run(s, t_final=0.06), run(replace(s, t_final=0.06))
    assert np.any(a.packets.fate == nl.DELIVERED)
    for ea, eb in zip(a.events, b.events):
        np.testing.assert_array_equal(ea, eb)
    np.testing.assert_array_equal(a.q, b.q)


def test_an_ideal_network_holds_information_of_age_zero():
    """The held packets are sent at each sample: on the signals' grid their
    age is 0, but at t_final, where the run ends before the sample due
    then."""
    r = run(periodic(0.05, network=NetworkConfig(), **{"simulation.log_period": 0.01}))
    links = [(int(s), int(q)) for s, q in {*zip(r.packets.sender, r.packets.receiver)}]
    assert nl.held_ages(r.packets, links, r.t[:-1]) == (0.0, 0.0)
    assert nl.held_ages(r.packets, links, r.t[-1:]) == pytest.approx((0.001, 0.001))


# ------------------------------------------------------ check and studies


def test_check_states_assumption1_per_graph_and_for_the_union():
    from pathlib import Path

    from drake_el.theory import format_report, theory_report

    s = load_scenario(Path(__file__).resolve().parent.parent / "examples" / "switching.yaml")
    report = theory_report(s)
    assert [g["assumption1"]["holds"] for g in report["switching"]["graphs"]] == [False, False]
    assert report["switching"]["union"]["holds"] and report["assumption1"]["holds"]
    text = format_report(report)
    assert "jointly connected: yes" in text
    assert "fixed graph and an ideal network only: with a switching graph" in text
    letter = theory_report(load_scenario())
    assert letter["switching"] is None and letter["not_covered"] is None
    networked = theory_report(replace(load_scenario(), network=NetworkConfig(delay=0.01)))
    assert "a sampled, delayed or lossy network" in networked["not_covered"]
    assert any(d.startswith("network:") for d in networked["departures"])


def test_the_tolerated_delay_is_the_largest_with_every_case_in_tolerance():
    import pandas as pd

    from drake_el.study_report import tolerated_delay

    df = pd.DataFrame(
        {
            "network.delay": [0.0, 0.0, 0.01, 0.01, 0.02, 0.02, 0.03],
            "consensus": [True, True, True, True, True, False, True],
        }
    )
    assert tolerated_delay(df, 0.05) == 0.01  # 0.03 passes, but 0.02 does not
    assert tolerated_delay(df.assign(consensus=False), 0.05) is None
