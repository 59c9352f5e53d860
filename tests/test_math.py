"""The graph algebra, the letter's laws and the arm models, on their own."""

import math
import re

import numpy as np
import pytest

from drake_el import arms, graph, laws, observer_laws
from drake_el.scenario import ArmParameters

RING_A = [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
RING_B = [1, 0, 1, 0]


@pytest.mark.parametrize(
    "adjacency, pinning, fragment",
    [
        ([[0, 1, 0], [0, 0, 1]], [1, 0], "square"),
        ([[0, -1], [1, 0]], [1, 0], "negative weight a_12"),
        ([[1, 0], [1, 0]], [1, 0], "self-loop a_11"),
        ([[0, 0], [1, 0]], [1, 0, 0], "expected 2 entries"),
        ([[0, 0, 0], [1, 0, 0], [0, 0, 0]], [1, 0, 0], "follower(s) 3"),
        ([[0, 1], [1, 0]], [0, 0], "follower(s) 1, 2"),
        ([[0, np.nan], [1, 0]], [1, 0], "finite"),
    ],
)
def test_graph_refuses(adjacency, pinning, fragment):
    with pytest.raises(graph.GraphError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        graph.CommunicationGraph(adjacency, pinning)


# det H = 1 but cond H = 9.9e12: nonsingular, yet too ill-conditioned to use.
ILL_A = [[0, 0, 0, 1e6], [1e-6, 0, 0, 0], [0, 1e6, 0, 0], [0, 0, 1e-6, 0]]
ILL_B = [1e-6, 0, 1e6, 0]


@pytest.mark.parametrize(
    "H, message",
    [
        (
            graph.CommunicationGraph(ILL_A, ILL_B).H,
            "Lemma 1: H = L + B is ill-conditioned (condition number 9.9e+12 > 1e+12)",
        ),
        # Exactly singular, yet of finite condition number (6e16) in floating point.
        ([[1, 0, 0], [0, 1, -1], [0, -1, 1]], "Lemma 1: H = L + B is singular"),
        (np.zeros((3, 3)), "Lemma 1: H = L + B is singular"),
    ],
    ids=["ill-conditioned", "singular", "zero"],
)
def test_lemma1_refuses_singular_and_ill_conditioned_H(H, message):
    assert np.linalg.det(graph.CommunicationGraph(ILL_A, ILL_B).H) == pytest.approx(1.0)
    with pytest.raises(graph.GraphError, match=f"^{re.escape(message)}$"):
        graph.lemma1(H)


def test_laplacian_and_H_of_the_default_ring():
    g = graph.CommunicationGraph(RING_A, RING_B)
    L = np.eye(4) - np.array(RING_A, float)
    np.testing.assert_allclose(g.laplacian, L)
    np.testing.assert_allclose(g.H, L + np.diag(RING_B))
    lem = g.lemma1()
    np.testing.assert_allclose(g.H @ lem.T, np.ones(4), atol=1e-12)
    assert lem.W_positive_definite and lem.R_positive_definite
    # Hand values: H T = 1 reads 2t1 - t4 = 1, t2 - t1 = 1, 2t3 - t2 = 1,
    # t4 - t3 = 1, so t1 = 2, T = (2, 3, 2, 3) and W = diag(1/2, 1/3, 1/2, 1/3).
    np.testing.assert_allclose(lem.T, [2, 3, 2, 3], atol=1e-12)
    np.testing.assert_allclose(np.diag(lem.W), [1 / 2, 1 / 3, 1 / 2, 1 / 3], atol=1e-12)


def test_local_difference_matrix_matches_eq7():
    rng = np.random.default_rng(0)
    A = rng.uniform(0, 1, (5, 5)) * (rng.uniform(size=(5, 5)) < 0.5)
    np.fill_diagonal(A, 0)
    b = np.array([1.0, 0, 0.5, 0, 0])
    A[1:, 0] = 0.3  # everyone hears follower 1, which is pinned
    g = graph.CommunicationGraph(A, b)
    n = 2
    x1, x2 = rng.normal(size=(5, n)), rng.normal(size=(5, n))
    x01, x02 = rng.normal(size=n), rng.normal(size=n)
    r1, r2 = laws.local_differences(A, b, x1, x2, x01, x02)
    # Eq. (7) written out with loops.
    for i in range(5):
        e1 = sum(A[i, j] * (x1[i] - x1[j]) for j in range(5)) + b[i] * (x1[i] - x01)
        e2 = sum(A[i, j] * (x2[i] - x2[j]) for j in range(5)) + b[i] * (x2[i] - x02)
        np.testing.assert_allclose(r1[i], e1, atol=1e-12)
        np.testing.assert_allclose(r2[i], e2, atol=1e-12)
    X = np.concatenate([x1.ravel(), x2.ravel(), x01, x02])
    out = (g.local_difference_matrix(n) @ X).reshape(5, 2, n)
    np.testing.assert_allclose(out[:, 0], r1, atol=1e-12)
    np.testing.assert_allclose(out[:, 1], r2, atol=1e-12)


def test_directed_ring_helper():
    A, b = graph.directed_ring(4, pinned=(1, 3))
    np.testing.assert_array_equal(A, RING_A)
    np.testing.assert_array_equal(b, RING_B)
    A1, _ = graph.directed_ring(1)
    np.testing.assert_array_equal(A1, [[0.0]])


@pytest.mark.parametrize(
    "kind, s, expected",
    [
        ("sign", [0.3, -2.0, 0.0], [1, -1, 0]),
        ("saturation", [0.01, -0.2, 0.0], [0.2, -1, 0]),
    ],
)
def test_switching_term(kind, s, expected):
    np.testing.assert_allclose(laws.switching_term(np.array(s), kind, 0.05), expected)


def test_control_and_trigger_function():
    M = np.array([[2.0, 0.5], [0.5, 1.0]])
    v, s = np.array([0.1, -0.2]), np.array([0.3, 0.4])
    bias, tau_hat = np.array([1.0, 2.0]), np.array([-0.5, 0.25])
    sw = np.sign(s)
    held = laws.held_terms(M, v, s, sw, bias, tau_hat)
    kappa, k1, k2 = 0.1, 0.9, 1.2
    f = -np.linalg.solve(M, bias)
    u_expected = M @ (-kappa * v - k1 * s - k2 * sw - f - tau_hat)  # eq. (11)
    np.testing.assert_allclose(laws.control_from_held_terms(held, kappa, k1, k2), u_expected)
    U = laws.control_gain_matrix(kappa, k1, k2, 2)
    np.testing.assert_allclose(U @ held, u_expected)
    # The held terms themselves, term by term (laws.HELD_TERMS).
    np.testing.assert_allclose(
        held.reshape(5, 2), [M @ v, M @ s, M @ sw, -bias, M @ tau_hat], rtol=1e-15
    )
    p = laws.TriggerParameters(gain=18.0, kappa=kappa, k1=k1, k2=k2, sigma=0.3, a=1.0, c=0.5)
    # No error: h = -sigma/2 |s| - a e^{-ct}.
    h0 = laws.trigger_function(held, held, s, 2.0, p)
    np.testing.assert_allclose(h0, -0.15 * 0.5 - np.exp(-1.0))
    # One error term: e_i2 of norm 0.1 gives gain * k1 * 0.1 more.
    current = held.copy()
    current[2:4] += [0.06, 0.08]
    np.testing.assert_allclose(
        laws.trigger_function(held, current, s, 2.0, p), h0 + 18.0 * 0.9 * 0.1
    )


def test_observer_error_matrix_and_rates():
    gains = [20 * np.eye(2), 100 * np.eye(2), 50 * np.eye(2)]
    A = observer_laws.observer_error_matrix(gains)
    assert A.shape == (6, 6)
    np.testing.assert_allclose(A[0:2, 0:2], -20 * np.eye(2))
    np.testing.assert_allclose(A[0:2, 2:4], np.eye(2))
    np.testing.assert_allclose(A[4:6, 4:6], 0)
    assert np.max(np.linalg.eigvals(A).real) < 0
    # Eq. (5) at its initial state (every estimate 0): dz_j/dt = -K_j (f + g u).
    v = np.array([0.3, -0.1])
    z = observer_laws.observer_initial_state(v, gains)
    np.testing.assert_allclose(observer_laws.observer_estimates(z, v, gains), 0, atol=1e-14)
    accel = np.array([1.0, 2.0])
    rates = observer_laws.observer_rates(z, v, accel, gains)
    np.testing.assert_allclose(rates[:2], -20 * accel)
    np.testing.assert_allclose(rates[2:4], -100 * accel)
    np.testing.assert_allclose(rates[4:], -50 * accel)


@pytest.mark.parametrize("masses", [[1.0, 1.0], [1.2, 1.1], [1.3, 1.25]])
def test_two_link_plant_equals_closed_form(masses):
    params = ArmParameters(masses=masses, lengths=[1.0, 0.8])
    plant_model = arms.PlantNominalModel(arms.make_planar_arm(params))
    closed = arms.TwoLinkNominalModel(params)
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, v = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2)
        np.testing.assert_allclose(plant_model.mass_matrix(q), closed.mass_matrix(q), atol=1e-10)
        np.testing.assert_allclose(plant_model.coriolis(q, v), closed.coriolis(q, v), atol=1e-10)
        np.testing.assert_allclose(plant_model.gravity(q), closed.gravity(q), atol=1e-10)
        u = rng.normal(size=2)
        np.testing.assert_allclose(
            plant_model.nominal_acceleration(q, v, u),
            closed.nominal_acceleration(q, v, u),
            atol=1e-10,
        )


def test_mass_bounds_closed_form_and_search_agree():
    params = ArmParameters()
    lo, hi = arms.two_link_mass_bounds(params)
    # Eigenvalues of M at cos q2 = 1 (about 0.066).
    M0 = arms.TwoLinkNominalModel(params).mass_matrix(np.array([0.0, 0.0]))
    np.testing.assert_allclose(lo, np.linalg.eigvalsh(M0)[0], rtol=1e-9)
    np.testing.assert_allclose(lo, 0.0663, atol=1e-4)
    slo, shi = arms.mass_matrix_bounds(arms.PlantNominalModel(arms.make_planar_arm(params)), 2)
    np.testing.assert_allclose([slo, shi], [lo, hi], rtol=1e-6)


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_observer_rate_matrices_equal_eq5(m):
    rng = np.random.default_rng(m)
    gains = [np.diag(rng.uniform(1, 50, 2)) for _ in range(m)]
    Az, Bv, Ba = observer_laws.observer_rate_matrices(gains)
    for _ in range(5):
        z, v, acc = rng.normal(size=2 * m), rng.normal(size=2), rng.normal(size=2)
        np.testing.assert_allclose(
            Az @ z + Bv @ v + Ba @ acc, observer_laws.observer_rates(z, v, acc, gains), atol=1e-10
        )


@pytest.mark.parametrize("m, period", [(1, 0.0), (2, 0.001), (3, 0.001), (3, 0.0), (4, 0.01)])
def test_observer_update_matrix_is_eq5_or_its_euler_step(m, period):
    rng = np.random.default_rng(10 + m)
    gains = [np.diag(rng.uniform(1, 50, 2)) for _ in range(m)]
    F = observer_laws.observer_update_matrix(gains, period)
    assert F.shape == (2 * m, 2 * m + 4)
    for _ in range(5):
        z, v, acc = rng.normal(size=2 * m), rng.normal(size=2), rng.normal(size=2)
        rates = observer_laws.observer_rates(z, v, acc, gains)
        expected = rates if period == 0 else z + period * rates
        np.testing.assert_allclose(F @ np.concatenate((z, v, acc)), expected, atol=1e-10)


@pytest.mark.parametrize("m", [1, 2, 3])
def test_estimate_matrix_gives_tau_hat(m):
    rng = np.random.default_rng(20 + m)
    gains = [rng.uniform(1, 9) * np.eye(2) + 0.1 * rng.normal(size=(2, 2)) for _ in range(m)]
    z, q, v = rng.normal(size=2 * m), rng.normal(size=2), rng.normal(size=2)
    tau_hat = observer_laws.estimate_matrix(gains) @ np.concatenate((z, q, v))
    np.testing.assert_allclose(tau_hat, z[:2] + gains[0] @ v, rtol=1e-12)
    np.testing.assert_allclose(
        tau_hat, observer_laws.observer_estimates(z, v, gains)[:2], rtol=1e-12
    )


@pytest.mark.parametrize(
    "t_last, min_interval, period, end",
    [
        (0.0, 0.01, 0.001, 0.01),
        (0.0123, 0.001, 0.001, 0.014),  # t_k off the grid: the next grid point
        (0.5, 0.0025, 0.001, 0.503),
        # 9 * 0.001 is 0.009000000000000001: (t + 0.001) / 0.001 = 10.000000000000002,
        # which a bare ceil would take to 0.011; the slack keeps 0.010
        (9 * 0.001, 0.001, 0.001, 0.010),
        # a period far longer than t_k + min_interval: the first check after 0
        # (a bare 1e-9 of slack took ceil(1e-10 - 1e-9) = 0: no blackout at all)
        (0.0, 0.001, 1.0e7, 1.0e7),
        (0.0123, 0.001, 1.0e300, 1.0e300),
        (0.0, 1e-12, 1.0, 1.0),
        (0.7, 0.0, 0.001, 0.7),  # no regularization: no blackout
        (0.7, -1.0, 0.001, 0.7),
    ],
)
def test_blackout_end_table(t_last, min_interval, period, end):
    np.testing.assert_allclose(laws.blackout_end(t_last, min_interval, period), end, rtol=1e-12)


def test_decay_term_is_a_exp_minus_ct():
    p = laws.TriggerParameters(gain=1.0, kappa=0.1, k1=0.9, k2=1.2, sigma=0.3, a=2.0, c=0.5)
    np.testing.assert_allclose(laws.decay_term(3.0, p), 2.0 * np.exp(-1.5), rtol=1e-15)


# ------------------------------------------- planar arms of any link count


def _planar_rods(masses, lengths, gravity, q):
    """Independent model of a planar chain of uniform rods (no Drake): the
    centre-of-mass Jacobians give M(q) = sum m_k Jv_k^T Jv_k + I_k Jw_k^T Jw_k
    and G(q) = sum m_k g dy_k/dq."""
    n = len(masses)
    theta = np.cumsum(q)  # absolute angle of each link
    du = np.stack([-np.sin(theta), np.cos(theta)], -1)  # d/dtheta of its direction
    M = np.zeros((n, n))
    G = np.zeros(n)
    for k in range(n):
        Jv = np.zeros((2, n))
        for i in range(k + 1):  # joint i moves every link from i on
            Jv[:, i] = sum(lengths[j] * du[j] for j in range(i, k)) + 0.5 * lengths[k] * du[k]
        Jw = (np.arange(n) <= k).astype(float)
        M += masses[k] * Jv.T @ Jv + masses[k] * lengths[k] ** 2 / 12 * np.outer(Jw, Jw)
        G += masses[k] * gravity * Jv[1]
    return M, G


@pytest.mark.parametrize(
    "masses, lengths",
    [
        ([1.3], [0.7]),
        ([1.2, 1.1], [1.0, 0.8]),
        ([1.0, 0.8, 0.5], [1.0, 0.8, 0.5]),
        ([1] * 4, [0.5] * 4),
    ],
)
def test_planar_arm_plant_equals_an_independent_rod_model(masses, lengths):
    params = ArmParameters(masses=masses, lengths=lengths, gravity=9.81)
    model = arms.nominal_model(params)
    assert model.num_joints == len(masses)
    rng = np.random.default_rng(len(masses))
    n = len(masses)
    for _ in range(10):
        q, v = rng.uniform(-np.pi, np.pi, n), rng.normal(size=n)
        M, G = _planar_rods(masses, lengths, 9.81, q)
        np.testing.assert_allclose(model.mass_matrix(q), M, atol=1e-10)
        np.testing.assert_allclose(model.gravity(q), G, atol=1e-10)
        # C(q, v) v = Mdot v - 1/2 d(v^T M v)/dq, by central differences of M.
        h = 1e-6
        dM = [
            (
                _planar_rods(masses, lengths, 9.81, q + h * e)[0]
                - _planar_rods(masses, lengths, 9.81, q - h * e)[0]
            )
            / (2 * h)
            for e in np.eye(n)
        ]
        Cv = sum(v[i] * dM[i] for i in range(n)) @ v - 0.5 * np.array([v @ d @ v for d in dM])
        np.testing.assert_allclose(model.coriolis(q, v), Cv, atol=1e-7)


def test_mass_bounds_of_three_links_match_a_dense_grid():
    """k_m of a three-link arm (no closed form) by arms.mass_bounds, against
    lambda_min / lambda_max of the independent rod model on a dense grid over
    (q2, q3) (M does not depend on q1): the search is at least as extreme
    and within 1e-4 of the grid's extremes."""
    masses, lengths = [1.0, 0.8, 0.5], [1.0, 0.8, 0.5]
    lo, hi = arms.mass_bounds(ArmParameters(masses=masses, lengths=lengths))
    grid = np.linspace(-np.pi, np.pi, 121)
    eig = np.array(
        [
            np.linalg.eigvalsh(_planar_rods(masses, lengths, 9.81, np.array([0.0, a, b]))[0])
            for a in grid
            for b in grid
        ]
    )
    assert lo <= eig[:, 0].min() * (1 + 1e-9) and hi >= eig[:, -1].max() * (1 - 1e-9)
    np.testing.assert_allclose([lo, hi], [eig[:, 0].min(), eig[:, -1].max()], rtol=1e-4)


def test_mass_bounds_of_one_link_are_exact():
    lo, hi = arms.mass_bounds(ArmParameters(masses=[2.0], lengths=[0.6]))
    np.testing.assert_allclose([lo, hi], [2.0 * 0.36 / 3] * 2, rtol=1e-15)


def test_two_link_mass_bounds_are_the_closed_form():
    params = ArmParameters(masses=[1.2, 1.1])
    assert arms.mass_bounds(params) == arms.two_link_mass_bounds(params)
    assert isinstance(arms.nominal_model(params), arms.TwoLinkNominalModel)


@pytest.mark.parametrize(
    "H, failure",
    [
        (graph.CommunicationGraph(ILL_A, ILL_B).H, "ill_conditioned"),
        ([[1, 0, 0], [0, 1, -1], [0, -1, 1]], "singular"),
        (np.zeros((3, 3)), "singular"),
        # t = H^-1 1 = (0, 1): W = diag(1/t_i) undefined
        ([[1, 1], [0, 1]], "T_has_zero_entry"),
    ],
    ids=["ill-conditioned", "singular", "zero", "zero-t"],
)
def test_lemma1_says_what_failed_in_a_typed_field(H, failure):
    with pytest.raises(graph.Lemma1Error) as info:
        graph.lemma1(H)
    assert info.value.failure is graph.Lemma1Failure(failure)
    assert isinstance(info.value, graph.GraphError)


def test_lemma1_W_is_judged_not_assumed():
    """A negative weight (which CommunicationGraph refuses, but H may carry)
    gives t = H^-1 1 = (-1, 1): W = diag(-1, 1) is not positive definite.
    For a CommunicationGraph (weights >= 0, Assumption 1) H is a nonsingular
    M-matrix and W is always positive definite."""
    lem = graph.lemma1(np.array([[1.0, 2.0], [0.0, 1.0]]))
    np.testing.assert_allclose(lem.T, [-1.0, 1.0])
    assert lem.W_positive_definite is False
    assert graph.CommunicationGraph(RING_A, RING_B).lemma1().W_positive_definite is True


@pytest.mark.parametrize("switching", ["sign", "saturation"])
def test_the_two_joint_laws_equal_the_generic_ones(switching):
    from drake_el.arms import TwoLinkNominalModel
    from drake_el.scenario import load_scenario

    rng = np.random.default_rng(3)
    model = TwoLinkNominalModel(load_scenario().followers[0].nominal)
    p = laws.TriggerParameters(gain=2.5, kappa=0.1, k1=0.9, k2=1.2, sigma=0.3, a=1.0, c=0.5)
    for _ in range(200):
        q, v, x1r, x2r, tau_hat = rng.normal(size=(5, 2))
        s = laws.sliding_surface(x1r, x2r, p.kappa)
        if rng.random() < 0.2:
            s[rng.integers(2)] = 0.0  # sign(0) = 0
        switch = laws.switching_term(s, switching, 0.05)
        switch2 = laws.switching_term_2(s[0], s[1], switching, 0.05)
        np.testing.assert_array_equal(switch2, switch)
        M, bias = model.mass_and_bias(q, v)
        m11, m12, m22, b1, b2 = model.terms_2(*q.tolist(), *v.tolist())
        current = laws.held_terms(M, v, s, switch, bias, tau_hat)
        current2 = laws.held_terms_2(
            (m11, m12, m22), v.tolist(), s.tolist(), switch2, (b1, b2), tau_hat.tolist()
        )
        np.testing.assert_allclose(current2, current, rtol=1e-14, atol=1e-14)
        held = current + rng.normal(size=10) * 0.1
        t = rng.random() * 10
        np.testing.assert_allclose(
            laws.trigger_function_2(held.tolist(), current2, s.tolist(), t, p),
            laws.trigger_function(held, current, s, t, p),
            rtol=1e-13,
            atol=1e-13,
        )
        np.testing.assert_allclose(
            laws.control_from_held_terms_2(held.tolist(), p.kappa, p.k1, p.k2),
            laws.control_from_held_terms(held, p.kappa, p.k1, p.k2),
            rtol=1e-14,
            atol=1e-14,
        )
        u = rng.normal(size=2)
        np.testing.assert_allclose(
            model.nominal_acceleration_2(*q.tolist(), *v.tolist(), *u.tolist()),
            np.linalg.solve(M, u - bias),
            rtol=1e-13,
            atol=1e-13,
        )
    assert laws.switching_term_2(float("nan"), 0.0, "sign", 0.05)[1] == 0.0
    assert math.isnan(laws.switching_term_2(float("nan"), 0.0, "sign", 0.05)[0])
    with pytest.raises(ValueError, match="switching"):
        laws.switching_term_2(0.0, 0.0, "tanh", 0.05)


@pytest.mark.parametrize("size, dense", [(5, False), (12, True)])
def test_lemma1_is_the_dense_algebra_to_the_bit(size, dense):
    from drake_el.graph import directed_ring

    rng = np.random.default_rng(size)
    if dense:
        A = (rng.uniform(size=(size, size)) < 0.4) * rng.uniform(0.5, 2.0, size=(size, size))
        np.fill_diagonal(A, 0.0)
        b = np.zeros(size)
        b[0] = 1.0
    else:
        A, b = directed_ring(size, pinned=(1, 3))
    H = (np.diag(A.sum(axis=1)) - A) + np.diag(b)
    got = graph.lemma1(H)
    T = np.linalg.solve(H, np.ones(size))
    W = np.diag(1.0 / T)
    R = W @ H + H.T @ W
    eig_R = np.linalg.eigvalsh(0.5 * (R + R.T))
    for have, want in ((got.T, T), (got.W, W), (got.R, R)):
        np.testing.assert_array_equal(have, want)
    assert got.lambda_min_R == float(eig_R.min())
    assert got.norm_WH == float(np.linalg.norm(W @ H, 2))
    got.T[:] = 0.0  # the caller's copy: the next call is not affected
    np.testing.assert_array_equal(graph.lemma1(H).T, T)
