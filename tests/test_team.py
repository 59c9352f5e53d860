"""simulation.layout: team against per_follower: the batched laws row by row
against the per-follower ones, and the same loop (events, trajectories)."""

import numpy as np
import pytest

from drake_el import arms, laws, layouts, observer_laws
from drake_el import team_laws as tl
from drake_el.graph import directed_ring
from drake_el.scenario import NetworkConfig, ScenarioError, load_scenario, replace
from drake_el.simulate import run

RNG = np.random.default_rng(7)
N = 5


@pytest.fixture(scope="module")
def letter():
    return load_scenario()


def _models(scenario):
    return [arms.nominal_model(scenario.followers[i % 4].nominal) for i in range(N)]


def test_batched_laws_match_the_per_follower_ones(letter):
    models = _models(letter)
    k = tl.TwoLinkTeamConstants.of(models)
    Q, V, U = (RNG.normal(size=(N, 2)) for _ in range(3))
    S, tau_hat = RNG.normal(size=(N, 2)), RNG.normal(size=(N, 2))
    m11, m12, m22, b1, b2 = tl.two_link_terms(k, Q, V)
    switch = laws.switching_term(S, "sign", 0.05)
    held = tl.held_terms_2(m11, m12, m22, V, S, switch, b1, b2, tau_hat)
    current = held + RNG.normal(size=held.shape) * 0.1
    p = laws.TriggerParameters(gain=18.0, kappa=0.1, k1=0.9, k2=1.2, sigma=0.3, a=1.0, c=0.5)
    h = tl.trigger_function(held, current, S, 0.3, p)
    u = tl.control_from_held_terms_2(held, p.kappa, p.k1, p.k2)
    u_generic = tl.control_from_held_terms(held, p.kappa, p.k1, p.k2)
    accel = tl.two_link_nominal_acceleration(k, Q, V, U)
    M = np.stack([m.mass_matrix(q) for m, q in zip(models, Q)])
    bias = np.stack([m.bias(q, v) for m, q, v in zip(models, Q, V)])
    generic = tl.held_terms(M, V, S, switch, bias, tau_hat)
    for i, model in enumerate(models):
        want = laws.held_terms(M[i], V[i], S[i], switch[i], bias[i], tau_hat[i])
        np.testing.assert_allclose(held[i], want, rtol=0, atol=1e-12)
        np.testing.assert_allclose(generic[i], want, rtol=0, atol=1e-12)
        want_h = laws.trigger_function(held[i], current[i], S[i], 0.3, p)
        np.testing.assert_allclose(h[i], want_h, rtol=0, atol=1e-12)
        want_u = laws.control_from_held_terms(held[i], p.kappa, p.k1, p.k2)
        np.testing.assert_allclose(u[i], want_u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(u_generic[i], want_u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            accel[i], model.nominal_acceleration(Q[i], V[i], U[i]), rtol=0, atol=1e-12
        )


def test_batched_observer_matches_eq_5(letter):
    gains = observer_laws.checked_observer_gains([20.0, 100.0, 50.0], 2, 0.001)
    W = observer_laws.observer_update_matrix(gains, 0.001)
    Z, V, A = RNG.normal(size=(N, 6)), RNG.normal(size=(N, 2)), RNG.normal(size=(N, 2))
    z_next = tl.observer_update(W, Z, V, A)
    est = tl.observer_estimates(Z, V, gains[0])
    z0 = tl.observer_initial_state(V, gains)
    for i in range(N):
        np.testing.assert_allclose(
            z_next[i], W @ np.concatenate((Z[i], V[i], A[i])), rtol=0, atol=1e-12
        )
        want = observer_laws.observer_estimates(Z[i][:2], V[i], gains[:1])
        np.testing.assert_allclose(est[i], want, rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            z0[i], observer_laws.observer_initial_state(V[i], gains), rtol=0, atol=1e-12
        )


@pytest.mark.parametrize("size, dense", [(4, False), (9, False), (40, True)])
def test_edge_local_differences_are_eq_7_with_the_mux_gains_bits(size, dense):
    from pydrake.systems.primitives import MatrixGain

    from drake_el.graph import CommunicationGraph, mux_matrix

    if dense:  # over 128 columns: Eigen's product sums block by block
        A = (RNG.uniform(size=(size, size)) < 0.5) * RNG.uniform(0.5, 2.0, size=(size, size))
        np.fill_diagonal(A, 0.0)
        b = np.zeros(size)
        b[[0, 3]] = (1.0, 0.7)
    else:
        A, b = directed_ring(size, pinned=(1, size // 2 + 1))
        A = A * RNG.uniform(0.5, 2.0, size=A.shape)
    X, x0 = RNG.normal(size=(size, 4)) * 3, RNG.normal(size=4)
    got = tl.edge_local_differences(tl.GraphEdges.from_matrix(A, b, 2), X, x0)
    x1r, x2r = laws.local_differences(A, b, X[:, :2], X[:, 2:], x0[:2], x0[2:])
    np.testing.assert_allclose(got, np.hstack((x1r, x2r)), rtol=0, atol=1e-12)
    gain = MatrixGain(mux_matrix(CommunicationGraph(A, b), 2))
    context = gain.CreateDefaultContext()
    gain.get_input_port().FixValue(context, np.concatenate((X.reshape(-1), x0)))
    np.testing.assert_array_equal(got, gain.get_output_port().Eval(context).reshape(size, 4))


@pytest.mark.parametrize("scale", [1e-300, 1e-6, 1.0, 1e8])
def test_hypot_is_math_hypot_to_the_bit(scale):
    import math

    x = RNG.normal(size=4000) * scale
    y = RNG.normal(size=4000) * scale * 10.0 ** RNG.uniform(-8, 0, size=4000)
    x[:3], y[:3] = (0.0, np.inf, 3.0), (0.0, 1.0, np.nan)
    want = [math.hypot(a, b) for a, b in zip(x.tolist(), y.tolist())]
    np.testing.assert_array_equal(tl.hypot(x, y), want)


def test_blackout_end_row_by_row():
    t_last = np.array([0.0, 0.0123, 0.5, 1.0 - 1e-13])
    got = tl.blackout_end(t_last, 0.001, 0.001)
    want = [laws.blackout_end(t, 0.001, 0.001) for t in t_last]
    np.testing.assert_array_equal(got, want)


def ring(size: int, mode: str):
    base = load_scenario()
    A, b = directed_ring(size, pinned=(1, size // 2 + 1))
    followers = [base.followers[k % 4] for k in range(size)]
    changes = {"graph.adjacency": A.tolist(), "graph.pinning": b.tolist(), "followers": followers}
    changes["trigger.mode"] = mode
    if mode == "continuous":  # sign(s) evaluated continuously chatters
        changes["controller.switching"] = "saturation"
    return replace(base, **changes)


# Up to tl.SAME_BITS_UP_TO followers the layouts compute the same bits (the
# same sums, sines, products and hypot), so the error-controlled integrator
# takes the same steps and even dynamic mode, whose eta_i integrates h_i's
# last bits, gives the same loop.
CASES = [
    (size, mode, t)
    for size, t in ((4, 0.05), (16, 0.02))
    for mode in ("witness", "periodic", "continuous", "dynamic")
] + [(64, mode, 0.005) for mode in ("periodic", "witness", "continuous", "dynamic")]


@pytest.mark.parametrize("size, mode, t_final", CASES)
def test_layouts_give_the_same_loop(size, mode, t_final):
    scenario = replace(ring(size, mode), **{"simulation.log_period": 0.001})
    a = run(scenario, t_final=t_final)
    b = run(replace(scenario, **{"simulation.layout": "team"}), t_final=t_final)
    assert a.complete and b.complete, (a.reason, b.reason)
    assert (a.layout, b.layout) == ("per_follower", "team")
    assert [len(e) for e in a.events] == [len(e) for e in b.events]
    if mode != "continuous":
        assert sum(len(e) for e in a.events) > 0
    for ea, eb in zip(a.events, b.events):
        np.testing.assert_allclose(eb, ea, rtol=0, atol=1e-9)
    for key in ("q", "v", "u", "tau", "tau_hat"):
        np.testing.assert_allclose(getattr(b, key), getattr(a, key), rtol=0, atol=1e-9)
    if mode == "dynamic":
        np.testing.assert_allclose(b.eta, a.eta, rtol=0, atol=1e-9)


def test_model_files_in_the_team_layout_give_the_same_loop():
    acrobots = replace(
        load_scenario("examples/acrobot_team.yaml"), **{"simulation.log_period": 0.001}
    )
    a = run(acrobots, t_final=0.03)
    b = run(replace(acrobots, **{"simulation.layout": "team"}), t_final=0.03)
    assert a.complete and b.complete and b.layout == "team"
    assert [len(e) for e in a.events] == [len(e) for e in b.events]
    for ea, eb in zip(a.events, b.events):
        np.testing.assert_allclose(eb, ea, rtol=0, atol=1e-9)
    for key in ("q", "v", "u", "tau", "tau_hat"):
        np.testing.assert_allclose(getattr(b, key), getattr(a, key), rtol=0, atol=1e-9)


def test_team_refuses_rods_and_model_files_together_in_one_line(letter):
    acrobots = load_scenario("examples/acrobot_team.yaml")
    mixed = replace(
        acrobots,
        followers=[letter.followers[0], *acrobots.followers[1:]],
        **{"graph": letter.graph},
    )
    with pytest.raises(ScenarioError, match="model file") as err:
        replace(mixed, **{"simulation.layout": "team"})
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    "changes, words",
    [
        ({"network": NetworkConfig(sample_period=0.001)}, "network"),
        ({"observer.period": 0.0}, "discrete HODO"),
    ],
)
def test_team_refuses_what_it_does_not_model_in_one_line(letter, changes, words):
    scenario = replace(letter, **changes)
    with pytest.raises(ScenarioError, match=words) as err:
        replace(scenario, **{"simulation.layout": "team"})
    assert "\n" not in str(err.value) and "simulation.layout" in str(err.value)
    auto = replace(scenario, **{"simulation.layout": "auto"})
    assert layouts.layout_for(auto) == "per_follower"


def test_auto_picks_team_from_the_crossover_on(letter):
    small = replace(ring(max(layouts.LAYOUT_CROSSOVER - 1, 1), "periodic"))
    big = ring(layouts.LAYOUT_CROSSOVER, "periodic")
    assert layouts.layout_for(replace(big, **{"simulation.layout": "auto"})) == "team"
    if layouts.LAYOUT_CROSSOVER > 1:
        assert layouts.layout_for(replace(small, **{"simulation.layout": "auto"})) == (
            "per_follower"
        )
    assert layouts.layout_for(big) == "per_follower"  # the default
    with pytest.raises(ScenarioError, match="simulation.layout"):
        replace(letter, **{"simulation.layout": "teams"})


def test_resources_estimate_each_layout_with_its_own_costs():
    from drake_el import resources

    big = ring(64, "periodic")
    per = resources.wall_time_estimate(big, 20.0)
    team = resources.wall_time_estimate(replace(big, **{"simulation.layout": "team"}), 20.0)
    auto = resources.wall_time_estimate(replace(big, **{"simulation.layout": "auto"}), 20.0)
    assert team < per and auto == team
