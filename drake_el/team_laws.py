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

#: Up to this many followers eq. (10) goes row by row through
#: laws.trigger_function_2 (cheaper than the batched one for a few rows);
#: both give math.hypot's bits, the per-follower layout's.
ROWS_BY_LIST = 24

#: Up to this many followers the ``team`` layout computes what the per-follower
#: layout computes with the same bits: the HODO's update is one BLAS call
#: per row, the disturbances one Sine per follower (team_builder). Above,
#: one matrix product and one Sine (rounding-level differences, ~1e-16
#: relative; the error-controlled integrator's steps then differ by as much).
SAME_BITS_UP_TO = 64

# -- eq. (7) from the graph's edges


@dataclass(frozen=True)
class GraphEdges:
    """A graph as its edges: follower ``rows[e]`` hears ``cols[e]`` with
    weight ``weights[e]`` (a_ij > 0); ``degree`` c_i = sum_j a_ij and the
    pinning gains b_i, each (N,).

    ``terms`` and ``coefficients`` (N, L) are eq. (7) row by row, as the
    per-follower layout's C++ MatrixGain (graph.mux_matrix) sums it: the
    nonzero entries of row i of [H, -b] in column order (follower j, then
    the leader, index N), padded with zero coefficients; ``new_block``
    (N, L, 2n) marks the entries where Eigen's matrix-vector product starts
    a new block of columns (its partial sums are added block by block).
    :func:`edge_local_differences` adds the terms in that order, so both
    layouts get the same bits (the same rounding, hence the same steps)."""

    rows: np.ndarray
    cols: np.ndarray
    weights: np.ndarray
    degree: np.ndarray
    pinning: np.ndarray
    terms: np.ndarray | None = None
    coefficients: np.ndarray | None = None
    new_block: np.ndarray | None = None

    @property
    def num_followers(self) -> int:
        return self.pinning.shape[0]

    @staticmethod
    def from_matrix(adjacency, pinning, n: int = 2) -> "GraphEdges":
        """The edges of an N x N adjacency matrix (row i: whom i hears), for
        followers of ``n`` joints."""
        A = np.asarray(adjacency, dtype=float)
        b = np.asarray(pinning, dtype=float)
        N = A.shape[0]
        rows, cols = np.nonzero(A)
        degree = A.sum(axis=1)
        # Row i of [H, -b], H = (C - A) + B as CommunicationGraph.H builds it.
        self_coef = (degree - np.diag(A)) + b
        entries = [[] for _ in range(N)]
        for r, c in zip(rows.tolist(), cols.tolist()):
            if r != c:
                entries[r].append((c, -A[r, c]))
        for i in range(N):
            if self_coef[i] != 0:
                entries[i].append((i, self_coef[i]))
            entries[i].sort()
            if b[i] != 0:
                entries[i].append((N, -b[i]))
        L = max(1, max(len(e) for e in entries))
        terms = np.zeros((N, L), dtype=int)
        coefficients = np.zeros((N, L))
        for i, e in enumerate(entries):
            terms[i] = i  # padding: a zero coefficient adds nothing
            for k, (c, w) in enumerate(e):
                terms[i, k], coefficients[i, k] = c, w
            if e:
                terms[i, len(e) :] = e[-1][0]
        # Eigen 3.4's column-major GEMV: all columns in one block below 128
        # columns, else blocks of 16 (4 when the matrix's column is >= 32000 bytes).
        width = 2 * n
        mux_rows, mux_cols = N * width, N * width + width
        block = mux_cols if mux_cols < 128 else (16 if mux_rows * 8 < 32000 else 4)
        column = terms[:, :, None] * width + np.arange(width)  # the mux column of each term
        which = column // block
        new_block = np.zeros(which.shape, dtype=bool)
        new_block[:, 1:] = which[:, 1:] != which[:, :-1]
        return GraphEdges(
            rows=rows,
            cols=cols,
            weights=A[rows, cols],
            degree=degree,
            pinning=b,
            terms=terms,
            coefficients=coefficients,
            new_block=new_block if new_block.any() else None,
        )


def edge_local_differences(edges: GraphEdges, X: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Eq. (7) for every follower from the edges (O(edges), no N x N gain):
    x_ir = sum_j a_ij (x_i - x_j) + b_i (x_i - x_0), for the stacked
    x_i = [q_i; v_i] (``X`` (N, 2n)) and x_0 = [q_0; v_0] (``x0`` (2n,)),
    summed in the order of the per-follower layout's MatrixGain (see
    :class:`GraphEdges`): the same values to the bit.

    Returns:
        [x_i1r; x_i2r] per follower, shape (N, 2n).
    """
    if edges.terms is None:  # built by hand: the plain sum
        N = X.shape[0]
        heard = np.empty_like(X)
        for k in range(X.shape[1]):
            heard[:, k] = np.bincount(
                edges.rows, weights=edges.weights * X[edges.cols, k], minlength=N
            )
        c, b = edges.degree[:, None], edges.pinning[:, None]
        return c * X - heard + b * (X - x0)
    Xe = np.vstack((X, x0))
    T = edges.coefficients[:, :, None] * Xe[edges.terms]  # (N, L, 2n)
    L = T.shape[1]
    if edges.new_block is None:
        acc = T[:, 0]
        for k in range(1, L):
            acc = acc + T[:, k]
        return acc
    total, part = np.zeros_like(T[:, 0]), T[:, 0]
    for k in range(1, L):
        new = edges.new_block[:, k]
        total = np.where(new, total + part, total)
        part = np.where(new, T[:, k], part + T[:, k])
    return total + part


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
    symmetric M by its three entries (N,) each, the others (N, 2). The same
    law on columns, so the same bits row by row."""
    columns = laws.held_terms_2((m11, m12, m22), V.T, S.T, switch.T, (bias1, bias2), tau_hat.T)
    return np.stack(columns, axis=1)


def control_from_held_terms_2(held: np.ndarray, kappa: float, k1: float, k2: float):
    """Eq. (11) per follower from the held terms of :func:`held_terms_2`, (N, 2)
    (:func:`drake_el.laws.control_from_held_terms_2` on columns)."""
    return np.stack(laws.control_from_held_terms_2(held.T, kappa, k1, k2), axis=1)


def control_from_held_terms(held: np.ndarray, kappa: float, k1: float, k2: float):
    """Eq. (11) per follower for any n, (N, n) (:func:`drake_el.laws.control_gain_matrix`)."""
    U = laws.control_gain_matrix(kappa, k1, k2, held.shape[1] // 5)
    return held @ U.T


def edge_local_difference_row(edges: GraphEdges, i: int, rows: Sequence, x0: Sequence):
    """Eq. (7) of follower ``i`` alone on Python floats, the sums of
    :func:`edge_local_differences` (the same bits): ``rows`` gives x_j
    (a sequence of 2n floats) of follower j, ``x0`` the leader's [q_0; v_0].

    Returns:
        [x_i1r; x_i2r], a list of 2n floats.
    """
    width = len(x0)
    starts = None if edges.new_block is None else edges.new_block[i].tolist()
    total = part = None
    for k, (j, c) in enumerate(zip(edges.terms[i].tolist(), edges.coefficients[i].tolist())):
        x = x0 if j == edges.num_followers else rows[j]
        term = [c * x[d] for d in range(width)]
        if k == 0:
            total, part = [0.0] * width, term
            continue
        for d in range(width):
            if starts is not None and starts[k][d]:
                total[d] = total[d] + part[d]
                part[d] = term[d]
            else:
                part[d] = part[d] + term[d]
    if starts is None:
        return part
    return [total[d] + part[d] for d in range(width)]


_SPLIT = 134217729.0  # 2**27 + 1, Veltkamp's splitting constant


def _square_error(x: np.ndarray) -> np.ndarray:
    """The rounding error of x * x, exactly (Dekker's product)."""
    c = _SPLIT * x
    hi = c - (c - x)
    lo = x - hi
    return ((hi * hi - x * x) + 2.0 * hi * lo) + lo * lo


def _product_error(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The rounding error of x * y, exactly (Dekker's product)."""
    cx, cy = _SPLIT * x, _SPLIT * y
    xh, yh = cx - (cx - x), cy - (cy - y)
    xl, yl = x - xh, y - yh
    return (((xh * yh - x * y) + xh * yl) + xl * yh) + xl * yl


def hypot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """math.hypot(x, y) elementwise, to the bit: CPython's algorithm (a
    lossless scaling by a power of 2, exact squares and sums in two parts,
    one differential correction of the square root). np.hypot (the C
    library's) differs from it in the last bit now and then, and the
    per-follower layout's eq. (10) (laws.trigger_function_2) uses math.hypot;
    the dynamic rule integrates h_i, whose last bits then steer the
    integrator's error control: the same bits give the same steps."""
    ax, ay = np.abs(x), np.abs(y)
    top = np.maximum(ax, ay)
    with np.errstate(all="ignore"):
        scale = np.ldexp(1.0, -np.frexp(top)[1])
        csum, frac1, frac2 = np.ones_like(top), np.zeros_like(top), np.zeros_like(top)
        for a in (ax, ay):
            a = a * scale
            hi = a * a
            frac1 = frac1 + _square_error(a)
            total = csum + hi
            frac2 = frac2 + (hi - (total - csum))
            csum = total
        h = np.sqrt(csum - 1.0 + (frac1 + frac2))
        hi = -h * h
        frac1 = frac1 + _product_error(-h, h)
        total = csum + hi
        frac2 = frac2 + (hi - (total - csum))
        csum = total
        h = h + (csum - 1.0 + (frac1 + frac2)) / (2.0 * h)
        out = h / scale
    odd = ~np.isfinite(out) | (top < 2.0**-1000) | ~np.isfinite(top)
    if odd.any():  # zeros, subnormals, inf, nan: CPython's own special cases
        out = np.where(odd, 0.0, out)
        for i in zip(*np.nonzero(odd)):
            out[i] = math.hypot(float(x[i]), float(y[i]))
    return out


def trigger_function(
    held: np.ndarray, current: np.ndarray, S: np.ndarray, t: float, p: laws.TriggerParameters
) -> np.ndarray:
    """Eq. (10) per follower, (N,): :func:`drake_el.laws.trigger_function`
    row by row (``held``, ``current`` (N, 5n), ``S`` (N, n))."""
    N = held.shape[0]
    if held.shape[1] == 10 and N <= ROWS_BY_LIST:
        h2 = laws.trigger_function_2
        S_rows = S.tolist()
        return np.array(
            [h2(a, b, s, t, p) for a, b, s in zip(held.tolist(), current.tolist(), S_rows)]
        )
    e = (held - current).reshape(N, 5, -1)
    if e.shape[2] == 2:
        norms = hypot(e[:, :, 0], e[:, :, 1])
        s_norm = hypot(S[:, 0], S[:, 1])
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
    ``Z`` (N, m n), ``V`` (N, n), K_1 (n, n) shared by the whole team."""
    n = V.shape[1]
    return Z[:, :n] + V @ K1.T


def observer_update(W: np.ndarray, Z: np.ndarray, V: np.ndarray, A: np.ndarray) -> np.ndarray:
    """[Phi Gv Ga] @ [z_i; v_i; f_i + g_i u_i] per follower (N, m n)
    (:func:`drake_el.observer_laws.observer_update_matrix`; the whole team shares W)."""
    C = np.concatenate((Z, V, A), axis=1)
    if C.shape[0] <= SAME_BITS_UP_TO:
        # The per-follower observer's own product, row by row: the same bits
        # (one matrix product sums in another order, with other roundings).
        return np.array([W @ row for row in C])
    return C @ W.T


def observer_initial_state(V0: np.ndarray, gains: Sequence[np.ndarray]) -> np.ndarray:
    """z_ij(0) = -K_j x_i2(0) per follower, (N, m n)."""
    return -np.concatenate([V0 @ K.T for K in gains], axis=1)
