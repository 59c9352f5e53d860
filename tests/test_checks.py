"""Tests of drake_el.theory (the theory report), against values computed by hand."""

import json
import math
import re

import numpy as np
import pytest

from drake_el import arms, choices, observer_laws, theory
from drake_el.scenario import (
    ArmParameters,
    LeaderConfig,
    ScenarioError,
    load_scenario,
    replace,
)


@pytest.fixture(scope="module")
def letter_report(letter):
    return theory.theory_report(letter)


def _three_followers(scenario, adjacency, pinning):
    return replace(
        scenario,
        **{
            "followers": scenario.followers[:3],
            "graph.adjacency": adjacency,
            "graph.pinning": pinning,
        },
    )


# ------------------------------------------------------ Assumption 1, Lemma 1

CHAIN = (
    # leader -> 1 -> 2 -> 3, the leader pins follower 1 only.
    [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
    [1, 0, 0],
    # H = L + B: row i = in-degree on the diagonal, -a_ij off it, + b_i.
    [[1, 0, 0], [-1, 1, 0], [0, -1, 1]],
    # T = H^-1 1 by forward substitution: t1 = 1, t2 = 1 + t1, t3 = 1 + t2.
    [1, 2, 3],
    # W = diag(1 / t_i).
    [1, 1 / 2, 1 / 3],
    # WH = [[1, 0, 0], [-1/2, 1/2, 0], [0, -1/3, 1/3]]; R = WH + (WH)^T.
    [[2, -1 / 2, 0], [-1 / 2, 1, -1 / 3], [0, -1 / 3, 2 / 3]],
    # det(lambda I - R) = lambda^3 - 11/3 lambda^2 + 131/36 lambda - 17/18
    # (trace 11/3, det R = 2 (2/3 - 1/9) - (1/2)(1/3) = 17/18), i.e.
    # 36 l^3 - 132 l^2 + 131 l - 34 = 0; its smallest root:
    0.40995219823743173,
    # (WH)^T (WH) = [[5/4, -1/4, 0], [-1/4, 13/36, -1/9], [0, -1/9, 1/9]],
    # char. poly 36 mu^3 - 62 mu^2 + 20 mu - 1 (trace 31/18, det (1/6)^2);
    # ||WH|| = sqrt(largest root 1.316151865829704):
    1.1472366215518506,
    True,
)
CHAIN_POLYS = ([36, -132, 131, -34], [36, -62, 20, -1])

STAR = (
    # The leader pins all three (b = 1, 2, 1/2); no follower edges.
    [[0, 0, 0], [0, 0, 0], [0, 0, 0]],
    [1, 2, 0.5],
    # H = B.
    [[1, 0, 0], [0, 2, 0], [0, 0, 0.5]],
    # T = 1 / b.
    [1, 0.5, 2],
    # W = diag(b).
    [1, 2, 0.5],
    # WH = diag(b^2) = diag(1, 4, 1/4); R = 2 diag(b^2).
    [[2, 0, 0], [0, 8, 0], [0, 0, 0.5]],
    # lambda_min(R) = 2 min b^2; ||WH|| = max b^2.
    0.5,
    4.0,
    True,
)

CHAIN_HEAVY = (
    # leader -> 1 -> 2 with a_21 = 10: Assumption 1 holds, Lemma 1's R > 0 fails.
    [[0, 0], [10, 0]],
    [1, 0],
    [[1, 0], [-10, 10]],
    # t1 = 1; -10 t1 + 10 t2 = 1 -> t2 = 1.1.
    [1, 1.1],
    [1, 1 / 1.1],
    # WH = [[1, 0], [-100/11, 100/11]]; R = [[2, -100/11], [-100/11, 200/11]].
    [[2, -100 / 11], [-100 / 11, 200 / 11]],
    # eigenvalues of R: (2 + 200/11 -+ sqrt((200/11 - 2)^2 + 4 (100/11)^2)) / 2.
    (2 + 200 / 11 - math.sqrt((200 / 11 - 2) ** 2 + 4 * (100 / 11) ** 2)) / 2,
    # ||WH||: sqrt of the largest eigenvalue of (WH)^T WH =
    # [[1 + (100/11)^2, -(100/11)^2], [-(100/11)^2, (100/11)^2]].
    math.sqrt((1 + 2 * (100 / 11) ** 2 + math.sqrt(1 + 4 * (100 / 11) ** 4)) / 2),
    False,
)


@pytest.mark.parametrize(
    "adjacency, pinning, H, T, W, R, lam_min_R, norm_WH, R_pd",
    [CHAIN, STAR, CHAIN_HEAVY],
    ids=["chain", "star", "chain-heavy-edge"],
)
def test_lemma1_by_hand(adjacency, pinning, H, T, W, R, lam_min_R, norm_WH, R_pd):
    assert theory.assumption1(adjacency, pinning) == {"holds": True, "unreachable_followers": []}
    rep = theory.lemma1_report(adjacency, pinning)
    assert rep["H_nonsingular"] is True
    np.testing.assert_allclose(rep["H"], H, atol=1e-14)
    np.testing.assert_allclose(rep["T"], T, rtol=1e-12)
    np.testing.assert_allclose(rep["W_diagonal"], W, rtol=1e-12)
    np.testing.assert_allclose(rep["R"], R, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(rep["lambda_min_R"], lam_min_R, rtol=1e-10)
    np.testing.assert_allclose(rep["norm_WH"], norm_WH, rtol=1e-10)
    assert rep["W_positive_definite"] is True
    assert rep["R_positive_definite"] is R_pd
    if not R_pd:  # chain-heavy-edge, by hand:
        # xi = H^-T 1 = (2, 0.1), W' = diag(xi / t) = diag(2, 1/11),
        # R' = [[4, -10/11], [-10/11, 20/11]].
        fix = rep["repaired_W"]
        np.testing.assert_allclose(fix["W_diagonal"], [2.0, 1 / 11], rtol=1e-12)
        lam = (4 + 20 / 11 - math.sqrt((4 - 20 / 11) ** 2 + 4 * (10 / 11) ** 2)) / 2
        np.testing.assert_allclose(fix["lambda_min_R"], lam, rtol=1e-12)
        assert lam > 0 and fix["R_positive_definite"] is True
    json.dumps(rep, allow_nan=False)


def test_chain_hand_polynomials():
    """The literals of CHAIN are the roots of the hand-derived polynomials."""
    r = np.sort(np.roots(CHAIN_POLYS[0]).real)
    mu = np.sort(np.roots(CHAIN_POLYS[1]).real)
    np.testing.assert_allclose(r[0], CHAIN[6], rtol=1e-12)
    np.testing.assert_allclose(math.sqrt(mu[-1]), CHAIN[7], rtol=1e-12)


@pytest.mark.parametrize("scenario_graph", [CHAIN, STAR], ids=["chain", "star"])
def test_lemma1_in_theory_report(letter, scenario_graph):
    s = _three_followers(letter, scenario_graph[0], scenario_graph[1])
    rep = theory.theory_report(s)
    np.testing.assert_allclose(rep["lemma1"]["lambda_min_R"], scenario_graph[6], rtol=1e-10)
    np.testing.assert_allclose(rep["lemma1"]["norm_WH"], scenario_graph[7], rtol=1e-10)
    np.testing.assert_allclose(
        rep["property2"]["trigger_gain"],
        scenario_graph[7] / rep["property2"]["k_m_lower"],
        rtol=1e-12,
    )


def test_no_spanning_tree(letter):
    # The leader pins follower 1; 2 and 3 only talk to each other.
    adjacency = [[0, 0, 0], [0, 0, 1], [0, 1, 0]]
    pinning = [1, 0, 0]
    assert theory.assumption1(adjacency, pinning) == {
        "holds": False,
        "unreachable_followers": [2, 3],
    }
    rep = theory.lemma1_report(adjacency, pinning)
    assert rep["H_nonsingular"] is False and rep["lambda_min_R"] is None
    report = {"assumption1": theory.assumption1(adjacency, pinning), "lemma1": rep}
    lines = theory.failed_conditions(report)
    assert any("Assumption 1" in x and "2, 3" in x for x in lines)
    assert any("singular" in x for x in lines)
    with pytest.raises(ScenarioError, match=r"Assumption 1.*follower\(s\) 2, 3"):
        _three_followers(letter, adjacency, pinning)


def test_lemma1_ill_conditioned_H_is_not_called_singular(letter):
    # det H = 1, cond H = 9.9e12: nonsingular, but refused as ill-conditioned.
    adjacency = [[0, 0, 0, 1e6], [1e-6, 0, 0, 0], [0, 1e6, 0, 0], [0, 0, 1e-6, 0]]
    pinning = [1e-6, 0, 1e6, 0]
    message = "Lemma 1: H = L + B is ill-conditioned (condition number 9.9e+12 > 1e+12)"
    rep = theory.lemma1_report(adjacency, pinning)
    assert rep["H_nonsingular"] is True and rep["T"] is None
    assert rep["note"].startswith(message)
    report = {"assumption1": theory.assumption1(adjacency, pinning), "lemma1": rep}
    assert theory.failed_conditions(report) == [message]
    with pytest.raises(ScenarioError, match=f"^graph: {re.escape(message)}$"):
        replace(letter, **{"graph.adjacency": adjacency, "graph.pinning": pinning})


def test_lemma1_small_but_well_conditioned_H():
    # H = 0.02 I_8: |det H| = 2.6e-14, yet H is perfectly conditioned.
    rep = theory.lemma1_report(np.zeros((8, 8)), 0.02 * np.ones(8))
    assert rep["H_nonsingular"] is True
    np.testing.assert_allclose(rep["T"], 50.0 * np.ones(8))  # T = 1 / 0.02
    np.testing.assert_allclose(rep["lambda_min_R"], 2 * 0.02**2)  # R = 2 W H
    np.testing.assert_allclose(rep["norm_WH"], 0.02**2)


# ------------------------------------------------------------- Property 2


def test_two_link_mass_bounds_closed_form(letter_report):
    # Nominal arm: t1 = 4/3, t2 = 1/3, t3 = 1/2. At cos q2 = 1,
    # M = [[8/3, 5/6], [5/6, 1/3]]: mean 3/2, radius sqrt((7/6)^2 + (5/6)^2),
    # so lambda = (9 -+ sqrt(74)) / 6.
    lo, hi = (9 - math.sqrt(74)) / 6, (9 + math.sqrt(74)) / 6
    np.testing.assert_allclose(lo, 0.0663, atol=1e-4)
    params = ArmParameters()
    np.testing.assert_allclose(arms.two_link_mass_bounds(params), (lo, hi), rtol=1e-12)
    np.testing.assert_allclose(theory.two_link_mass_bounds_exact(params), (lo, hi), rtol=1e-12)
    for row in letter_report["property2"]["followers"]:
        np.testing.assert_allclose(row["k_m_lower"], lo, rtol=1e-12)
        np.testing.assert_allclose(row["k_m_lower_search"], lo, atol=1e-6)
        np.testing.assert_allclose(row["k_m_upper_search"], hi, atol=1e-6)
        assert row["k_m_agree"]
    np.testing.assert_allclose(letter_report["property2"]["k_m_lower"], lo, rtol=1e-12)


def test_followers_with_different_nominal_arms_each_get_their_own_bounds(letter):
    """M-hat of uniform rods is linear in the masses: follower 2's nominal
    arm (masses x 2) has twice the letter's bounds, follower 3's (x 0.5)
    half. Eq. (10)'s gain uses the smallest k_m-lower, follower 3's, in the
    report, the builder and every controller."""
    import dataclasses

    from drake_el.builder import build_diagram

    lo, hi = (9 - math.sqrt(74)) / 6, (9 + math.sqrt(74)) / 6
    scale = [1.0, 2.0, 0.5, 1.0]
    followers = [
        dataclasses.replace(f, nominal=ArmParameters(masses=[k, k]))
        for f, k in zip(letter.followers, scale)
    ]
    s = replace(letter, followers=followers)
    p2 = theory.theory_report(s)["property2"]
    for row, k in zip(p2["followers"], scale):
        np.testing.assert_allclose(row["k_m_lower"], k * lo, rtol=1e-12)
        np.testing.assert_allclose(row["k_m_upper"], k * hi, rtol=1e-12)
    np.testing.assert_allclose((p2["k_m_lower"], p2["k_m_upper"]), (0.5 * lo, 2 * hi), rtol=1e-12)
    built = build_diagram(s)
    np.testing.assert_allclose(built.k_m_lower, 0.5 * lo, rtol=1e-12)
    gain = built.norm_WH / (0.5 * lo)
    np.testing.assert_allclose(p2["trigger_gain"], gain, rtol=1e-12)
    for part in built.followers:
        np.testing.assert_allclose(part.controller.params.gain, gain, rtol=1e-12)


@pytest.mark.parametrize("masses, lengths", [([1.0, 1.0], [1.0, 1.0]), ([2.0, 0.5], [0.7, 1.3])])
def test_two_link_mass_bounds_endpoints_vs_dense(masses, lengths):
    params = ArmParameters(masses=masses, lengths=lengths)
    model = arms.TwoLinkNominalModel(params)
    eig = np.array(
        [
            np.linalg.eigvalsh(model.mass_matrix(np.array([0.0, q2])))
            for q2 in np.linspace(-math.pi, math.pi, 4001)
        ]
    )
    lo, hi = theory.two_link_mass_bounds_exact(params)
    np.testing.assert_allclose((eig[:, 0].min(), eig[:, 1].max()), (lo, hi), rtol=1e-12)


def test_gravity_and_coriolis_bounds(letter_report):
    # k_g = g sqrt((t4 + t5)^2 + t5^2) = 9.81 sqrt(2^2 + 0.5^2) at q = 0.
    kg = 9.81 * math.sqrt(4.25)
    np.testing.assert_allclose(theory.two_link_gravity_bound(ArmParameters()), kg, rtol=1e-12)
    p2 = letter_report["property2"]
    for row in p2["followers"]:
        np.testing.assert_allclose(row["k_g"], kg, rtol=1e-9)
        np.testing.assert_allclose(row["k_c"], row["k_c_closed_form"], rtol=1e-6)
        np.testing.assert_allclose(row["k_c_vector"], row["k_c_vector_closed_form"], rtol=1e-6)
        assert row["k_c_vector"] <= row["k_c"] * (1 + 1e-9)
    # k_c = t3 max_th sigma_max([[-sin, -(cos + sin)], [cos, 0]]) = 0.5 * 1.6445.
    np.testing.assert_allclose(p2["k_c"], 0.5 * 1.64449052898491, rtol=1e-9)


def test_christoffel_tensor_matches_closed_form():
    model = arms.TwoLinkNominalModel(ArmParameters(masses=[1.3, 0.8], lengths=[0.9, 1.1]))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = rng.uniform(-3, 3, 2), rng.normal(size=2)
        G = theory.christoffel_tensor(model.coriolis, q, 2)
        C = np.einsum("ijk,k->ij", G, v)
        h = model.k.t3 * math.sin(q[1])
        np.testing.assert_allclose(
            C, h * np.array([[-v[1], -(v[0] + v[1])], [v[0], 0.0]]), atol=1e-12
        )
        np.testing.assert_allclose(C @ v, model.coriolis(q, v), atol=1e-12)
        # Christoffel factorization: dM/dt - 2 C is skew-symmetric.
        eps = 1e-6
        Mdot = (model.mass_matrix(q + eps * v) - model.mass_matrix(q - eps * v)) / (2 * eps)
        S = Mdot - 2 * C
        np.testing.assert_allclose(S + S.T, 0.0, atol=1e-8)


# -------------------------------------------------------------- Theorem 1


@pytest.mark.parametrize(
    "gains, hurwitz",
    [
        ([20.0, 100.0, 50.0], True),  # the letter: s^3 + 20 s^2 + 100 s + 50, 20*100 > 50
        ([20.0, 100.0, -50.0], False),  # constant term -50 < 0
        ([3.0, 2.0], True),  # m = 2: s^2 + 3 s + 2 = (s + 1)(s + 2)
        ([20.0, -100.0], False),  # m = 2: s^2 + 20 s - 100 has a positive root
        ([5.0], True),  # m = 1: A = -5 I
    ],
)
def test_theorem1(gains, hurwitz):
    K = [k * np.eye(2) for k in gains]
    rep = theory.theorem1_gain_set(K)
    json.dumps(rep, allow_nan=False)
    assert rep["hurwitz"] is hurwitz
    assert rep["can_be_met"] is hurwitz
    # eigenvalues of A are the roots of s^m + k1 s^(m-1) + ... + km, each twice (n = 2)
    roots = np.roots([1.0, *gains])
    got = np.array([complex(re, im) for re, im in rep["eigenvalues"]])
    want = np.repeat(roots, 2)

    def by_value(z):
        return z[np.lexsort((np.round(z.imag, 6), np.round(z.real, 6)))]

    np.testing.assert_allclose(by_value(got), by_value(want), atol=1e-8)
    if not hurwitz:
        assert rep["P"] is None and rep["alpha_max"] is None
        return
    A = np.array(rep["A"])
    P = np.array(rep["P"])
    np.testing.assert_allclose(P @ A + A.T @ P, -np.eye(A.shape[0]), atol=1e-9)
    assert rep["P_positive_definite"]
    lmax = rep["lambda_max_P"]
    np.testing.assert_allclose(rep["alpha_max"], 1 / lmax**2)
    # Q = alpha I  =>  P = alpha P1: the condition holds just below alpha_max only.
    for factor, holds in ((0.99, True), (1.01, False)):
        alpha = factor * rep["alpha_max"]
        Pa = theory.lyapunov_P(A, alpha * np.eye(A.shape[0]))
        np.testing.assert_allclose(Pa, alpha * P, rtol=1e-9, atol=1e-12)
        assert bool(alpha - np.linalg.eigvalsh(Pa).max() ** 2 > 0) is holds


def test_theorem1_letter_numbers(letter_report):
    t1 = letter_report["theorem1"]
    assert t1["hurwitz"] and t1["can_be_met"]
    s = t1["gain_sets"][0]
    assert s["followers"] == [1, 2, 3, 4]
    assert s["holds_for_Q_identity"] is False  # lambda_max(P) = 3.604 > 1
    np.testing.assert_allclose(s["lambda_max_P"], 3.60443999, rtol=1e-6)
    scipy_linalg = pytest.importorskip("scipy.linalg")
    A = np.array(s["A"])
    P = scipy_linalg.solve_continuous_lyapunov(A.T, -np.eye(A.shape[0]))
    np.testing.assert_allclose(s["P"], P, atol=1e-9)


def test_validation_refuses_non_hurwitz(letter):
    with pytest.raises(ScenarioError, match="Hurwitz"):
        replace(letter, **{"observer.gains": [20.0, 100.0, -50.0]})
    A = observer_laws.observer_error_matrix([k * np.eye(2) for k in (20.0, 100.0, -50.0)])
    assert np.max(np.linalg.eigvals(A).real) > 0


# -------------------------------------------------- Assumption 4, Theorem 2


def test_assumption4_letter_leader(letter_report):
    a4 = letter_report["assumption4"]
    assert a4["method"] == "dense_search"
    np.testing.assert_allclose(a4["phi02"], 1.0, rtol=1e-12)
    np.testing.assert_allclose(a4["varphi02"], 1.0, rtol=1e-12)
    np.testing.assert_allclose(a4["common_period"], 2 * math.pi)
    np.testing.assert_allclose(a4["phi02_upper_bound"], math.sqrt(2))


@pytest.mark.parametrize(
    "amplitude, frequency, phase, method",
    [
        ([1.0, 2.0], [1.0, 2.0], [0.0, 0.0], "dense_search"),
        ([0.5, 1.0], [0.3, 0.5], [0.2, 1.0], "dense_search"),
        ([1.0, 1.0], [1.0, math.sqrt(2)], [0.0, 0.0], "upper_bound"),
    ],
)
def test_assumption4_other_leaders(amplitude, frequency, phase, method):
    leader = LeaderConfig(amplitude=amplitude, frequency=frequency, phase=phase, offset=[0.0, 0.0])
    a4 = theory.leader_bounds(leader)
    assert a4["method"] == method
    A, w, p = (np.array(x) for x in (amplitude, frequency, phase))
    if method == "upper_bound":
        np.testing.assert_allclose(a4["phi02"], np.linalg.norm(A * w))
        np.testing.assert_allclose(a4["varphi02"], np.linalg.norm(A * w**2))
        return
    # brute force over a long time grid (both periods divide 20 pi / 0.1)
    t = np.linspace(0.0, a4["common_period"], 400001)
    vel = A * w * np.cos(np.outer(t, w) + p)
    acc = -A * w**2 * np.sin(np.outer(t, w) + p)
    np.testing.assert_allclose(a4["phi02"], np.linalg.norm(vel, axis=1).max(), rtol=1e-8)
    np.testing.assert_allclose(a4["varphi02"], np.linalg.norm(acc, axis=1).max(), rtol=1e-8)
    assert a4["phi02"] <= a4["phi02_upper_bound"] + 1e-12


def test_theorem2_letter_default(letter_report):
    t2 = letter_report["theorem2"]
    lem = letter_report["lemma1"]
    # default ring with pins on 1 and 3: T = (2, 3, 2, 3)
    np.testing.assert_allclose(lem["T"], [2, 3, 2, 3], rtol=1e-12)
    bound = (2 * 0.3 + lem["norm_WH"] ** 2) / lem["lambda_min_R"]
    np.testing.assert_allclose(t2["k1"]["bound"], bound)
    assert t2["k1"]["bound"] > 5 * 0.9  # "far above 0.9" (7.714)
    assert t2["k1"]["holds"] is False
    np.testing.assert_allclose(t2["k1"]["margin"], 0.9 - bound)
    # k2 > varphi02 + kappa phi02 = 1 + 0.1 * 1
    np.testing.assert_allclose(t2["k2"]["bound"], 1.1)
    np.testing.assert_allclose(t2["k2"]["margin"], 0.1, atol=1e-12)
    assert t2["k2"]["holds"] is True
    failed = theory.failed_conditions(letter_report)
    assert failed and any(x.startswith("Theorem 2: k1 = 0.9 <= 7.714") for x in failed)
    assert not any(x.startswith("Theorem 2: k2") for x in failed)


@pytest.mark.parametrize(
    "weight, bound",
    [
        # every follower pinned (b = 1), ring weight w: H = (1 + w) I - w P
        # (P the cyclic shift), H 1 = 1 so T = 1, W = I; R = 2(1 + w) I - w (P + P^T)
        # has lambda_min = 2(1 + w) - 2w = 2; H is circulant (normal), ||H|| = 1 + 2w.
        # bound = (0.6 + (1 + 2w)^2) / 2.
        (0.0, 0.8),
        (0.02, 0.8408),
        (0.05, 0.905),
    ],
)
def test_theorem2_all_pinned_tiny_weights(letter, weight, bound):
    A = [[0, 0, 0, weight], [weight, 0, 0, 0], [0, weight, 0, 0], [0, 0, weight, 0]]
    s = replace(letter, **{"graph.adjacency": A, "graph.pinning": [1.0] * 4, "trigger.sigma": 0.3})
    rep = theory.theory_report(s)
    np.testing.assert_allclose(rep["lemma1"]["T"], np.ones(4), rtol=1e-12)
    np.testing.assert_allclose(rep["lemma1"]["lambda_min_R"], 2.0, rtol=1e-12)
    np.testing.assert_allclose(rep["lemma1"]["norm_WH"], 1 + 2 * weight, rtol=1e-12)
    np.testing.assert_allclose(rep["theorem2"]["k1"]["bound"], bound, rtol=1e-12)
    assert rep["theorem2"]["k1"]["holds"] is (bound < 0.9)
    k1_failed = any(x.startswith("Theorem 2: k1") for x in theory.failed_conditions(rep))
    assert k1_failed is (bound >= 0.9)


def test_k1_bound_below_letter_k1_with_an_unpinned_follower():
    """One might expect the k1 bound to drop below 0.9 only when every
    follower is pinned. Not quite: 50 followers pinned with b = 0.85, no edges among
    them, all feeding one unpinned follower with weight 0.0274 give 0.894.
    (For the small graphs we searched, N <= 5, an unpinned follower kept the
    bound above 1.2.)"""
    k = 50
    A = np.zeros((k + 1, k + 1))
    A[k, :k] = 0.0274
    b = np.r_[0.85 * np.ones(k), 0.0]
    assert theory.assumption1(A, b)["holds"]
    lem = theory.lemma1_report(A, b)
    t2 = theory.theorem2_bounds(lem["lambda_min_R"], lem["norm_WH"], 0.3, 1.0, 1.0, 0.1, 0.9, 1.2)
    assert t2["k1"]["bound"] < 0.9 and t2["k1"]["holds"]
    np.testing.assert_allclose(t2["k1"]["bound"], 0.8943, atol=1e-4)


def test_theorem2_without_lemma1(letter):
    s = replace(
        letter,
        **{
            "followers": letter.followers[:2],
            "graph.adjacency": CHAIN_HEAVY[0],
            "graph.pinning": CHAIN_HEAVY[1],
        },
    )
    rep = theory.theory_report(s)
    assert rep["assumption1"]["holds"] and not rep["lemma1"]["R_positive_definite"]
    assert rep["theorem2"]["k1"]["bound"] is None and rep["theorem2"]["k1"]["holds"] is False
    failed = theory.failed_conditions(rep)
    assert any(x.startswith("Lemma 1: R") for x in failed)
    assert any(x.startswith("Theorem 2: no k1") for x in failed)


# ------------------------------------------------- trigger, Theorem 3, run


def test_trigger_parameters_and_theorem3_variants(letter, letter_report):
    assert letter_report["trigger_parameters"]["holds"] is True
    t3 = letter_report["theorem3"]
    assert t3["usual_argument_applies"] is False and t3["switching"] == "sign"
    assert t3["hypothesis_holds"] is True and t3["proof_in_letter"] is False
    assert t3["assumption3"]["holds"] is True and t3["measured"] is None
    # Its hypothesis holds: not a failed sufficient condition (a run tests it).
    assert not any(x.startswith("Theorem 3") for x in theory.failed_conditions(letter_report))
    assert "does NOT apply (sign switching)" in theory.format_report(letter_report)

    s = replace(letter, **{"trigger.c": 0.0, "controller.switching": "saturation"})
    rep = theory.theory_report(s)
    assert rep["trigger_parameters"]["c"]["holds"] is False
    assert "outside" in rep["trigger_parameters"]["c"]["note"]
    assert rep["trigger_parameters"]["holds"] is False
    assert rep["theorem3"]["usual_argument_applies"] is True
    failed = theory.failed_conditions(rep)
    assert any(x.startswith("Trigger parameters: c = 0") for x in failed)
    assert not any(x.startswith("Theorem 3") for x in failed)


def test_add_run_measurements(letter_report):
    before = json.dumps(letter_report, sort_keys=True)
    rep = theory.add_run_measurements(
        letter_report, [0.0021, None, 0.001, 0.004], [120, 1, 5000, 30], 100.0
    )
    assert json.dumps(letter_report, sort_keys=True) == before  # a copy
    m = rep["theorem3"]["measured"]
    assert m["zeno_free_in_run"] is True
    assert m["smallest_inter_event_time"] == 0.001
    assert m["at_regularization_floor"] == [3]  # min_interval = 0.001
    assert [r["events"] for r in m["followers"]] == [120, 1, 5000, 30]
    np.testing.assert_allclose(m["followers"][2]["events_per_second"], 50.0)
    assert "cannot prove" in m["verdict"] and "by construction" in m["verdict"]
    assert "fewer than two events" in m["verdict"]

    bad = theory.add_run_measurements(letter_report, [0.0, 0.5, 0.5, 0.5], [9, 3, 3, 3], 10.0)
    assert bad["theorem3"]["measured"]["zeno_free_in_run"] is False
    assert "follower(s) 1" in bad["theorem3"]["measured"]["verdict"]
    assert bad["theorem3"]["measured"]["at_regularization_floor"] == []
    with pytest.raises(ValueError, match="2 minimum intervals but 3 event counts"):
        theory.add_run_measurements(letter_report, [0.1, 0.1], [1, 2, 3], 1.0)
    with pytest.raises(ValueError, match="expected 4 followers, got 3"):
        theory.add_run_measurements(letter_report, [0.1, 0.1, 0.1], [1, 2, 3], 1.0)
    text = theory.format_report(rep)
    assert "Measured over 100 s" in text
    json.dumps(rep, allow_nan=False)


def test_report_is_plain_json_and_readable(letter_report):
    def walk(x):
        if isinstance(x, dict):
            assert all(isinstance(k, str) for k in x)
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)
        else:
            assert x is None or type(x) in (bool, int, float, str), type(x)

    walk(letter_report)
    json.dumps(letter_report, allow_nan=False)
    for key in (
        "assumption1",
        "lemma1",
        "property2",
        "theorem1",
        "assumption4",
        "theorem2",
        "trigger_parameters",
        "theorem3",
    ):
        assert key in letter_report
    text = theory.format_report(letter_report)
    for word in (
        "Assumption 1",
        "Lemma 1",
        "Property 2",
        "Theorem 1",
        "Assumption 4",
        "Theorem 2",
        "Theorem 3",
        "our default",
        "0.06628",
        "7.714",
        "0.07697",
    ):
        assert word in text, word
    assert "Assumption 2" in "\n".join(theory.failed_conditions(letter_report))


def test_property2_of_a_three_link_arm_is_the_plant_search():
    """No closed form for three links: k_m, k_c, k_g come from the plant
    search alone, the report says so, and nothing claims an agreement."""
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "three_link.yaml"
    rep = theory.theory_report(load_scenario(path))
    p2 = rep["property2"]
    for row in p2["followers"]:
        assert row["k_m_source"] == "plant search, an estimate"
        assert row["k_m_agree"] is None and row["k_c_closed_form"] is None
        # what eq. (10) uses: arms.mass_bounds, and so the built diagram
        assert row["k_m_lower"] == arms.mass_bounds(load_scenario(path).followers[0].nominal)[0]
        assert row["k_c"] > 0 and row["k_g"] > 0
    assert p2["all_agree"] is None  # nothing to compare with
    np.testing.assert_allclose(p2["trigger_gain"], rep["lemma1"]["norm_WH"] / p2["k_m_lower"])
    text = theory.format_report(rep)
    assert "(plant search, an estimate)" in text and "DISAGREE" not in text
    assert "4 followers, 3 joints" in text


def test_choices_text_says_what_this_scenario_takes_of_ours(letter):
    from pathlib import Path

    text = choices.choices_text(letter)
    assert "ours is a ring 1->2->3->4->1" in text and "(1.3, 1.25)" in text
    assert "the HODO is a 0.001 s zero-order hold" in text
    assert "min_interval = 0.001 s" in text and "sign(0) = 0" in text
    three = load_scenario(Path(__file__).resolve().parent.parent / "examples" / "three_link.yaml")
    text = choices.choices_text(three)
    assert "planar 3-link arms of uniform rods with the scenario's masses" in text
    assert "ring 1->2->3->4->1" in text  # its graph is the default one
    assert "the leader is the scenario's" in text and "disturbances are the scenario's" in text
    other = replace(
        letter,
        **{
            "graph.adjacency": [[0, 2.5], [1, 0]],
            "graph.pinning": [1, 0],
            "followers": letter.followers[:2],
            "controller.switching": "saturation",
            "trigger.min_interval": 0.0,
        },
    )
    text = choices.choices_text(other, robot="my.arm")
    assert "the graph is the scenario's" in text and "ring" not in text
    assert "the arms are built by my.arm" in text and "(1.3, 1.25)" not in text
    assert "sat(s / 0.05) replaces the letter's sign(s)" in text and "min_interval" not in text


def _followers(letter, *, disturbance: bool, model_error: bool):
    import copy

    out = copy.deepcopy(letter.followers)
    for f in out:
        if not disturbance:
            f.disturbance = [[], []]
        if not model_error:
            f.actual = copy.deepcopy(f.nominal)
    return out


@pytest.mark.parametrize(
    "disturbance, model_error, leader_moves, holds, external, model_failing",
    [
        (True, True, True, False, False, [1, 2, 3, 4]),  # the letter
        (False, True, True, False, True, [1, 2, 3, 4]),  # model error alone
        (False, False, True, True, True, []),
        (False, True, False, True, True, []),  # a still leader: nothing persists
        (True, False, True, False, False, []),
    ],
)
def test_assumption2_judges_the_lumped_disturbance(
    letter, disturbance, model_error, leader_moves, holds, external, model_failing
):
    changes = {"followers": _followers(letter, disturbance=disturbance, model_error=model_error)}
    if not leader_moves:
        changes["leader.amplitude"] = [0.0, 0.0]
    rep = theory.theory_report(replace(letter, **changes))
    a2 = rep["assumption2"]
    assert a2["holds"] is holds and a2["external_holds"] is external
    assert a2["model_error_failing_followers"] == model_failing
    failed = "\n".join(theory.failed_conditions(rep))
    assert ("Assumption 2: the model error" in failed) is (bool(model_failing) and external)
    assert ("Assumption 2" in failed) is (not holds)


@pytest.mark.parametrize(
    "changes, law, present, absent",
    [
        (
            {"trigger.mode": "continuous", "controller.switching": "saturation"},
            None,
            ["no event trigger at all"],
            ["min_interval", "not the letter's continuous trigger"],
        ),
        (
            {"trigger.mode": "periodic"},
            "my.law",
            ["h_i is checked every 0.001 s", "the trigger law is my.law, not eq. (10)"],
            ["the blackout after an event ends"],  # period = min_interval: at it
        ),
        (
            {"trigger.period": 0.005},
            None,
            [
                "the blackout after an event ends at the first check at or after t_k + "
                "min_interval, up to trigger.period = 0.005 s later"
            ],
            [],
        ),
        ({"trigger.period": 0.005, "trigger.min_interval": 0.0}, None, [], ["blackout"]),
        # the letter's witness events fall between checks: up to 1 ms more
        ({}, None, ["t_k + min_interval, up to trigger.period = 0.001 s later"], []),
        # periodic, min_interval off the check grid: up to a period more
        (
            {"trigger.mode": "periodic", "trigger.period": 0.0015},
            None,
            ["up to trigger.period = 0.0015 s later"],
            [],
        ),
    ],
)
def test_choices_text_follows_the_trigger(letter, changes, law, present, absent):
    text = choices.choices_text(replace(letter, **changes), trigger_law=law)
    for fragment in present:
        assert fragment in text
    for fragment in absent:
        assert fragment not in text


def test_two_link_k_m_has_no_cancellation_for_extreme_arms():
    """k_m-lower = det M / lambda_max (mean - rad cancelled to 0 for arms
    inside the scenario's ranges); det M at cos q2 = +-1 is
    (m1 m2 / 9 + m2^2 / 12) (l1 l2)^2 for uniform rods."""
    p = ArmParameters(masses=[100.0, 0.01], lengths=[10.0, 0.1])
    lo, hi = arms.two_link_mass_bounds(p)
    det = (100.0 * 0.01 / 9 + 0.01**2 / 12) * (10.0 * 0.1) ** 2
    np.testing.assert_allclose(lo * hi, det, rtol=1e-12)
    default = ArmParameters()
    np.testing.assert_allclose(
        arms.two_link_mass_bounds(default), theory.two_link_mass_bounds_exact(default), rtol=1e-12
    )


def test_a_singular_nominal_mass_matrix_is_refused_in_one_line(letter, tmp_path):
    """Masses and lengths each inside their ranges, but M-hat singular to
    working precision (k_m-lower / k_m-upper = 1e-20): eq. (10) would divide
    by zero (it did, with a ZeroDivisionError)."""
    from drake_el import cli
    from drake_el.builder import build_diagram

    one = {"followers": letter.followers[:1], "graph.adjacency": [[0.0]], "graph.pinning": [1.0]}
    s = replace(letter, **one)
    s.followers[0].nominal = ArmParameters(masses=[1.0e4, 1.0e-4], lengths=[1.0e3, 1.0e-3])
    message = "followers[0].nominal: the nominal mass matrix M-hat is singular to working precision"
    for call in (build_diagram, theory.theory_report):
        with pytest.raises(ScenarioError, match=re.escape(message)):
            call(s)
    path = tmp_path / "extreme.yaml"
    path.write_text(
        "graph: {adjacency: [[0]], pinning: [1]}\nfollowers:\n"
        "  - {nominal: {masses: [1.0e4, 1.0e-4], lengths: [1.0e3, 1.0e-3]}}\n"
    )
    assert cli.main(["check", str(path)]) == 2


def test_a_factory_whose_plant_changes_is_not_served_from_a_cache(letter):
    """A factory may load a model file the user edits between calls: k_m of
    eq. (10) and Property 2 follow the plant it builds now."""
    from drake_el.builder import build_diagram

    masses = [1.0]

    def factory(params):
        return arms.make_planar_arm(ArmParameters(masses=[masses[0]] * 2, lengths=[1.0, 1.0]))

    before = build_diagram(letter, arm_factory=factory).k_m_lower
    kc_before = theory.theory_report(letter, arm_factory=factory)["property2"]["k_c"]
    masses[0] = 10.0
    np.testing.assert_allclose(build_diagram(letter, arm_factory=factory).k_m_lower, 10 * before)
    kc_after = theory.theory_report(letter, arm_factory=factory)["property2"]["k_c"]
    np.testing.assert_allclose(kc_after, 10 * kc_before, rtol=1e-6)


@pytest.mark.parametrize(
    "change, fragment",
    [
        (lambda s: setattr(s, "followers", s.followers[:3]), "graph.adjacency: expected 3 rows"),
        (lambda s: setattr(s.controller, "k1", float("nan")), "controller.k1: must be finite"),
        (lambda s: setattr(s.leader, "amplitude", [1.0, 1.0, 1.0]), "leader.frequency"),
    ],
)
def test_the_theory_report_refuses_what_validate_refuses(letter, change, fragment):
    """It reported on a 4 x 4 graph for 3 followers, and k1 = NaN as n/a."""
    import copy

    s = copy.deepcopy(letter)
    change(s)
    with pytest.raises(ScenarioError, match=re.escape(fragment)):
        theory.theory_report(s)
    with pytest.raises(ScenarioError, match="scenario: expected a Scenario, got NoneType"):
        theory.theory_report(None)


def test_theorem1_reports_the_zero_order_hold_step(letter, letter_report):
    """Ours: the 1 ms HODO's forward-Euler error map; the continuous
    observer has none."""
    (s,) = letter_report["theorem1"]["gain_sets"]
    A = observer_laws.observer_error_matrix([20.0 * np.eye(2), 100.0 * np.eye(2), 50.0 * np.eye(2)])
    rho = np.abs(np.linalg.eigvals(np.eye(6) + 1e-3 * A)).max()
    assert s["zoh_period"] == 0.001
    np.testing.assert_allclose(s["zoh_spectral_radius"], rho, rtol=1e-12)
    assert rho < 1
    assert "spectral radius of I + T A_i = 0.999439" in theory.format_report(letter_report)
    continuous = theory.theory_report(replace(letter, **{"observer.period": 0.0}))
    (s,) = continuous["theorem1"]["gain_sets"]
    assert s["zoh_period"] is None and s["zoh_spectral_radius"] is None


def test_a_run_stopped_by_zeno_detection_is_not_called_zeno_free(letter_report):
    stopped = theory.add_run_measurements(
        letter_report,
        [None, 1.0e-6, None, None],
        [1, 19, 0, 1],
        2.96e-5,
        ("zeno", "Zeno detection: follower2 asked for 20 events"),
    )["theorem3"]["measured"]
    assert stopped["zeno_free_in_run"] is False and stopped["stop_kind"] == "zeno"
    assert stopped["verdict"].startswith("Not Zeno-free in this run: it stopped by Zeno detection")
    none = theory.add_run_measurements(letter_report, [None] * 4, [0] * 4, 1.0)
    assert none["theorem3"]["measured"]["zeno_free_in_run"] is None
    assert "No follower had two events" in none["theorem3"]["measured"]["verdict"]
    diverged = theory.add_run_measurements(
        letter_report, [0.5] * 4, [3] * 4, 0.2, ("divergence", "divergence: ...")
    )["theorem3"]["measured"]
    assert diverged["zeno_free_in_run"] is True
    assert (
        "The run stopped early (divergence): the measures cover [0, 0.2] s." in diverged["verdict"]
    )
