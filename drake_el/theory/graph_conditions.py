"""Assumption 1 (a directed spanning tree rooted at the leader) and
Lemma 1 (H = L + B nonsingular, T = H^-1 1, W = diag(1/t_i),
R = WH + H^T W), judged on raw matrices, also on graphs that
:func:`drake_el.scenario.validate` refuses. The algebra is
:mod:`drake_el.graph`'s; this module turns it into report entries."""

import numpy as np

from drake_el import graph
from drake_el.files import plain


def assumption1(adjacency, pinning) -> dict:
    """Assumption 1 of the letter: the graph G-tilde (leader 0 and followers)
    contains a directed spanning tree rooted at the leader, i.e. every
    follower is reachable from the leader along directed edges.

    Works on raw matrices (``adjacency[i][j] = a_ij > 0``: follower i+1
    receives from follower j+1; ``pinning[i] = b_i``), also on graphs that
    :func:`drake_el.scenario.validate` refuses. Returns
    ``{"holds": bool, "unreachable_followers": [1-based ints]}``.

    Args:
        adjacency: The N x N matrix a_ij.
        pinning: The N pinning gains b_i.

    Returns:
        ``{"holds": bool, "unreachable_followers": [1-based ints]}``.
    """
    A = np.asarray(adjacency, dtype=float)
    b = np.asarray(pinning, dtype=float).reshape(-1)
    missing = graph.unreachable_followers(A, b)
    return {"holds": not missing, "unreachable_followers": [int(i) for i in missing]}


def graph_matrix_H(adjacency, pinning) -> np.ndarray:
    """H = L + B with L = C - A, C = diag(sum_j a_ij), B = diag(b_i) (Lemma 1).

    Args:
        adjacency: The N x N matrix a_ij.
        pinning: The N pinning gains b_i.

    Returns:
        H, N x N.
    """
    A = np.asarray(adjacency, dtype=float)
    b = np.asarray(pinning, dtype=float).reshape(-1)
    return np.diag(A.sum(axis=1)) - A + np.diag(b)


def lemma1_report(adjacency, pinning) -> dict:
    """Lemma 1 of the letter on raw matrices: whether H = L + B is
    nonsingular, T = H^-1 1_N, W = diag(1/t_i), R = WH + H^T W, whether W
    and R are positive definite, lambda_min(R) and the spectral norm ||WH||.

    The letter claims (citing [18]) that Assumption 1 makes W and R positive
    definite. W > 0 does follow (H is then a nonsingular M-matrix, so
    H^-1 >= 0 entrywise with no zero row), but R > 0 does not in general:
    the chain leader -> 1 -> 2 with b_1 = 1, a_21 = 10 gives
    T = (1, 1.1), R = [[2, -100/11], [-100/11, 200/11]], det R < 0. The
    report then says so (``R_positive_definite`` False) and adds, for
    reference only, the standard repair of :func:`lemma1_repaired_W`.

    Args:
        adjacency: The N x N matrix a_ij.
        pinning: The N pinning gains b_i.

    Returns:
        A JSON-serialisable dict: ``H``, ``H_nonsingular``, ``T``,
        ``W_diagonal``, ``R``, ``W_positive_definite``,
        ``R_positive_definite``, ``lambda_min_R``, ``norm_WH``,
        ``repaired_W``, ``failure`` (None, or the value of the
        :class:`drake_el.graph.Lemma1Failure` that made Lemma 1's quantities
        undefined), ``condition_number`` (H's, with a failure other than
        singular) and a ``note``.
    """
    H = graph_matrix_H(adjacency, pinning)
    out = {
        "H": H,
        "H_nonsingular": False,
        "T": None,
        "W_diagonal": None,
        "R": None,
        "W_positive_definite": False,
        "R_positive_definite": False,
        "lambda_min_R": None,
        "norm_WH": None,
        "repaired_W": None,
        "failure": None,
        "condition_number": None,
        "note": "",
    }
    try:
        lem = graph.lemma1(H)
    except graph.Lemma1Error as e:
        out["H_nonsingular"] = e.failure is not graph.Lemma1Failure.SINGULAR
        out["failure"] = e.failure.value
        out["condition_number"] = e.condition_number
        out["note"] = f"{e}; Lemma 1's quantities are undefined."
        return plain(out)
    out.update(
        H_nonsingular=True,
        T=lem.T,
        W_diagonal=np.diag(lem.W),
        R=lem.R,
        W_positive_definite=lem.W_positive_definite,
        R_positive_definite=lem.R_positive_definite,
        lambda_min_R=lem.lambda_min_R,
        norm_WH=lem.norm_WH,
    )
    if not lem.W_positive_definite:
        out["note"] = (
            "W = diag(1/t_i) is NOT positive definite (T = H^-1 1 has a negative entry, "
            "which a graph of non-negative weights never gives): Lemma 1 does not apply."
        )
    elif lem.R_positive_definite:
        out["note"] = "H nonsingular, W and R positive definite, as Lemma 1 states"
    else:
        out["repaired_W"] = lemma1_repaired_W(H)
        out["note"] = (
            "R = WH + H^T W is NOT positive definite although Assumption 1 holds: Lemma 1's "
            "claim fails for this graph, and Theorem 2's k1 bound has no meaning. A diagonal "
            "W' = diag(xi_i / t_i), xi = H^-T 1, always gives W'H + H^T W' > 0 (shown under "
            "repaired_W for reference; it is not the letter's W)."
        )
    return plain(out)


def lemma1_repaired_W(H: np.ndarray) -> dict:
    """A diagonal W' for which W'H + H^T W' is positive definite whenever
    H is a nonsingular M-matrix (the conclusion Lemma 1 needs; not the
    letter's W).

    With t = H^-1 1 > 0 and xi = H^-T 1 > 0, W' = diag(xi_i / t_i) makes
    R' = W'H + H^T W' a symmetric Z-matrix (off-diagonal entries <= 0) with
    R' t = W' 1 + H^T xi = xi ./ t + 1 > 0 (using W' t = xi); a symmetric
    Z-matrix mapping a positive vector to a positive vector is a
    nonsingular M-matrix, hence positive definite.

    Args:
        H: A nonsingular M-matrix H = L + B.

    Returns:
        ``W_diagonal``, ``lambda_min_R``, ``R_positive_definite`` and
        ``norm_WH`` for W'.
    """
    H = np.asarray(H, dtype=float)
    ones = np.ones(H.shape[0])
    t = np.linalg.solve(H, ones)
    xi = np.linalg.solve(H.T, ones)
    w = xi / t
    R = np.diag(w) @ H + H.T @ np.diag(w)
    lam = float(np.linalg.eigvalsh(0.5 * (R + R.T)).min())
    return plain(
        {
            "W_diagonal": w,
            "lambda_min_R": lam,
            "R_positive_definite": lam > 0,
            "norm_WH": float(np.linalg.norm(np.diag(w) @ H, 2)),
        }
    )
