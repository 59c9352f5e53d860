"""The laws of drake_el.laws and drake_el.observer_laws batched over a team
of N followers (simulation.layout: team): row i of every array is follower
i. Plain NumPy; no pydrake here. Each function gives, row by row, the value
of the per-follower law it names (to rounding; tests/test_team.py).
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drake_el import laws

# -- eq. (7) from the graph's edges


@dataclass(frozen=True)
class GraphEdges:
    """A graph as its edges: follower ``rows[e]`` hears ``cols[e]`` with
    weight ``weights[e]`` (a_ij > 0); ``degree`` c_i = sum_j a_ij and the
    pinning gains b_i, each (N,)."""

    rows: np.ndarray
    cols: np.ndarray
    weights: np.ndarray
    degree: np.ndarray
    pinning: np.ndarray

    @property
    def num_followers(self) -> int:
        return self.pinning.shape[0]

    @staticmethod
    def from_matrix(adjacency, pinning) -> "GraphEdges":
        """The edges of an N x N adjacency matrix (row i: whom i hears)."""
        A = np.asarray(adjacency, dtype=float)
        rows, cols = np.nonzero(A)
        return GraphEdges(
            rows=rows,
            cols=cols,
            weights=A[rows, cols],
            degree=A.sum(axis=1),
            pinning=np.asarray(pinning, dtype=float),
        )


def edge_local_differences(edges: GraphEdges, X: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Eq. (7) for every follower from the edges (O(edges), no N x N gain):
    x_ir = sum_j a_ij (x_i - x_j) + b_i (x_i - x_0), for the stacked
    x_i = [q_i; v_i] (``X`` (N, 2n)) and x_0 = [q_0; v_0] (``x0`` (2n,)).

    Returns:
        [x_i1r; x_i2r] per follower, shape (N, 2n).
    """
    N, width = X.shape
    heard = np.empty_like(X)
    w = edges.weights
    for k in range(width):
        heard[:, k] = np.bincount(edges.rows, weights=w * X[edges.cols, k], minlength=N)
    c, b = edges.degree[:, None], edges.pinning[:, None]
    return c * X - heard + b * (X - x0)


# -- the two-link nominal models of a team, closed form (arms.TwoLinkNominalModel)


@dataclass(frozen=True)
class TwoLinkTeamConstants:
    """theta_1..theta_5 and g of each follower's nominal two-link model, (N,) each."""

    t1: np.ndarray
    t2: np.ndarray
    t3: np.ndarray
    t4: np.ndarray
    t5: np.ndarray
    g: np.ndarray

    @staticmethod
    def of(models: Sequence) -> "TwoLinkTeamConstants":
        """From the followers' arms.TwoLinkNominalModel objects."""
        k = [m.k for m in models]
        return TwoLinkTeamConstants(
            *(
                np.array([getattr(x, name) for x in k])
                for name in ("t1", "t2", "t3", "t4", "t5", "g")
            )
        )


def two_link_terms(k: TwoLinkTeamConstants, Q: np.ndarray, V: np.ndarray):
    """(M11, M12, M22, b1, b2), each (N,), b = C v + G: TwoLinkNominalModel.terms_2
    row by row, for positions and velocities ``Q``, ``V`` (N, 2)."""
    q1, q2, v1, v2 = Q[:, 0], Q[:, 1], V[:, 0], V[:, 1]
    c2 = np.cos(q2)
    m12 = k.t2 + k.t3 * c2
    h = k.t3 * np.sin(q2)
    g2 = k.t5 * k.g * np.cos(q1 + q2)
    b1 = -h * (2 * v1 * v2 + v2 * v2) + k.t4 * k.g * np.cos(q1) + g2
    return k.t1 + k.t2 + 2 * k.t3 * c2, m12, k.t2, b1, h * v1 * v1 + g2


def two_link_nominal_acceleration(
    k: TwoLinkTeamConstants, Q: np.ndarray, V: np.ndarray, U: np.ndarray
) -> np.ndarray:
    """f_i + g_i u_i = M-hat^-1 (u - C-hat v - G-hat) per follower, (N, 2)
    (TwoLinkNominalModel.nominal_acceleration_2 row by row)."""
    m11, m12, m22, b1, b2 = two_link_terms(k, Q, V)
    r1, r2 = U[:, 0] - b1, U[:, 1] - b2
    det = m11 * m22 - m12 * m12
    return np.stack(((m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det), axis=1)


def nominal_acceleration(models: Sequence, Q: np.ndarray, V: np.ndarray, U: np.ndarray):
    """f_i + g_i u_i per follower for any nominal models (one call each), (N, n)."""
    return np.array([m.nominal_acceleration(q, v, u) for m, q, v, u in zip(models, Q, V, U)])


# -- eqs. (8)-(11), batched


def held_terms(
    M: np.ndarray,
    V: np.ndarray,
    S: np.ndarray,
    switch: np.ndarray,
    bias: np.ndarray,
    tau_hat: np.ndarray,
) -> np.ndarray:
    """:func:`drake_el.laws.held_terms` per follower: ``M`` (N, n, n), the
    others (N, n); returns (N, 5n) in HELD_TERMS order."""
    X = np.stack((V, S, switch, bias, tau_hat), axis=1)  # (N, 5, n)
    terms = np.einsum("fkj,fij->fki", X, M)
    terms[:, 3] = -bias
    return terms.reshape(M.shape[0], -1)


def held_terms_2(m11, m12, m22, V, S, switch, bias1, bias2, tau_hat) -> np.ndarray:
    """:func:`drake_el.laws.held_terms_2` per follower, (N, 10): the
    symmetric M by its three entries (N,) each, the others (N, 2)."""
    v1, v2 = V[:, 0], V[:, 1]
    s1, s2 = S[:, 0], S[:, 1]
    w1, w2 = switch[:, 0], switch[:, 1]
    t1, t2 = tau_hat[:, 0], tau_hat[:, 1]
    return np.stack(
        (
            v1 * m11 + v2 * m12,
            v1 * m12 + v2 * m22,
            s1 * m11 + s2 * m12,
            s1 * m12 + s2 * m22,
            w1 * m11 + w2 * m12,
            w1 * m12 + w2 * m22,
            -bias1,
            -bias2,
            t1 * m11 + t2 * m12,
            t1 * m12 + t2 * m22,
        ),
        axis=1,
    )


def control_from_held_terms_2(held: np.ndarray, kappa: float, k1: float, k2: float):
    """Eq. (11) per follower from the held terms of :func:`held_terms_2`, (N, 2)
    (:func:`drake_el.laws.control_from_held_terms_2` row by row)."""
    h = held
    return np.stack(
        (
            -kappa * h[:, 0] - k1 * h[:, 2] - k2 * h[:, 4] - h[:, 6] - h[:, 8],
            -kappa * h[:, 1] - k1 * h[:, 3] - k2 * h[:, 5] - h[:, 7] - h[:, 9],
        ),
        axis=1,
    )


def control_from_held_terms(held: np.ndarray, kappa: float, k1: float, k2: float):
    """Eq. (11) per follower for any n, (N, n) (:func:`drake_el.laws.control_gain_matrix`)."""
    U = laws.control_gain_matrix(kappa, k1, k2, held.shape[1] // 5)
    return held @ U.T


def trigger_function(
    held: np.ndarray, current: np.ndarray, S: np.ndarray, t: float, p: laws.TriggerParameters
) -> np.ndarray:
    """Eq. (10) per follower, (N,): :func:`drake_el.laws.trigger_function`
    row by row (``held``, ``current`` (N, 5n), ``S`` (N, n))."""
    N = held.shape[0]
    e = (held - current).reshape(N, 5, -1)
    if e.shape[2] == 2:
        norms = np.hypot(e[:, :, 0], e[:, :, 1])
        s_norm = np.hypot(S[:, 0], S[:, 1])
    else:
        norms = np.sqrt(np.einsum("fkj,fkj->fk", e, e))
        s_norm = np.sqrt(np.einsum("fj,fj->f", S, S))
    weighted = (
        p.kappa * norms[:, 0] + p.k1 * norms[:, 1] + p.k2 * norms[:, 2] + norms[:, 3] + norms[:, 4]
    )
    return p.gain * weighted - 0.5 * p.sigma * s_norm - p.a * math.exp(-p.c * t)


def blackout_end(t_last: np.ndarray, min_interval: float, period: float) -> np.ndarray:
    """:func:`drake_el.laws.blackout_end` per follower (``t_last`` (N,))."""
    if min_interval <= 0:
        return t_last.copy()
    x = (t_last + min_interval) / period
    return period * np.ceil(x - laws.GRID_SLACK * np.minimum(1.0, x))


# -- eq. (5), batched


def observer_estimates(Z: np.ndarray, V: np.ndarray, K1: np.ndarray) -> np.ndarray:
    """tau-hat_i = z_i1 + K_1 x_i2 per follower (eq. (5), first line), (N, n);
    ``Z`` (N, m n), ``V`` (N, n), K_1 (n, n) shared by the team."""
    n = V.shape[1]
    return Z[:, :n] + V @ K1.T


def observer_update(W: np.ndarray, Z: np.ndarray, V: np.ndarray, A: np.ndarray) -> np.ndarray:
    """[Phi Gv Ga] @ [z_i; v_i; f_i + g_i u_i] per follower (N, m n)
    (:func:`drake_el.observer_laws.observer_update_matrix`; the team shares W)."""
    return np.concatenate((Z, V, A), axis=1) @ W.T


def observer_initial_state(V0: np.ndarray, gains: Sequence[np.ndarray]) -> np.ndarray:
    """z_ij(0) = -K_j x_i2(0) per follower, (N, m n)."""
    return -np.concatenate([V0 @ K.T for K in gains], axis=1)
