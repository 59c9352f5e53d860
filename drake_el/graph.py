"""Graph algebra of the letter: adjacency, pinning, L, H, Assumption 1 and
Lemma 1 (T, W, R). NumPy only.

Convention (the letter's): ``adjacency[i, j] = a_ij > 0`` means follower i
receives from follower j; ``pinning[i] = b_i > 0`` means follower i receives
from the leader. Followers are numbered from 1 in messages.
"""

import enum
from collections import deque
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike


class GraphError(ValueError):
    """The graph is malformed or violates Assumption 1."""


class Lemma1Failure(enum.Enum):
    """Why Lemma 1's quantities cannot be computed from H."""

    SINGULAR = "singular"
    ILL_CONDITIONED = "ill_conditioned"
    T_HAS_ZERO_ENTRY = "T_has_zero_entry"


class Lemma1Error(GraphError):
    """H admits no T, W, R of Lemma 1; ``failure`` says why (a
    :class:`Lemma1Failure`), the message says it in words, and
    ``condition_number`` is H's (None when singular)."""

    def __init__(self, failure: Lemma1Failure, message: str, condition_number: float | None):
        super().__init__(message)
        self.failure = failure
        self.condition_number = condition_number


def _as_matrix(adjacency: ArrayLike) -> np.ndarray:
    try:
        A = np.array(adjacency, dtype=float)
    except (TypeError, ValueError):
        raise GraphError("adjacency: expected a square matrix of numbers") from None
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise GraphError(f"adjacency: expected a non-empty square matrix, got shape {A.shape}")
    return A


def unreachable_followers(adjacency: np.ndarray, pinning: np.ndarray) -> list[int]:
    """Followers (1-based) with no directed path from the leader (Assumption 1).

    Args:
        adjacency: The N x N matrix a_ij (a_ij > 0: follower i receives from j).
        pinning: The N pinning gains b_i.

    Returns:
        The 1-based followers the leader cannot reach, in order.
    """
    N = len(pinning)
    reached = [bool(pinning[i] > 0) for i in range(N)]
    queue = deque(i for i in range(N) if reached[i])
    while queue:
        j = queue.popleft()
        for i in range(N):
            if not reached[i] and adjacency[i, j] > 0:
                reached[i] = True
                queue.append(i)
    return [i + 1 for i in range(N) if not reached[i]]


@dataclass(frozen=True)
class Lemma1:
    """The quantities of Lemma 1: T = H^-1 1, W = diag(1/t_i), R = WH + H^T W.

    Note: the letter states that R is positive definite; that is not true for
    every graph satisfying Assumption 1 (``R_positive_definite`` says which;
    drake_el.theory reports it). ``W_positive_definite`` is computed too:
    for a :class:`CommunicationGraph` (weights >= 0, Assumption 1) H is a
    nonsingular M-matrix, T > 0 and W is always positive definite; an H
    with a negative weight may give a t_i < 0 and W indefinite."""

    T: np.ndarray
    W: np.ndarray
    R: np.ndarray
    W_positive_definite: bool
    R_positive_definite: bool
    lambda_min_R: float
    norm_WH: float


class CommunicationGraph:
    """A validated directed graph among N followers, pinned by the leader.

    Refuses a matrix that is not square, has a negative or non-finite
    weight or a non-zero diagonal, a pinning vector of the wrong length or
    with negative entries, and a graph that breaks Assumption 1 (the error
    names the followers the leader cannot reach).

    Args:
        adjacency: The N x N matrix a_ij (a_ij > 0: follower i receives
            from follower j).
        pinning: The N pinning gains b_i (b_i > 0: the leader pins i).

    Raises:
        GraphError: The graph is refused (as said above).
    """

    def __init__(self, adjacency: ArrayLike, pinning: ArrayLike):
        A = _as_matrix(adjacency)
        try:
            b = np.array(pinning, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise GraphError("pinning: expected a vector of numbers") from None
        N = A.shape[0]
        if not np.all(np.isfinite(A)):
            raise GraphError("adjacency: weights must be finite")
        if np.any(A < 0):
            i, j = np.argwhere(A < 0)[0]
            raise GraphError(f"adjacency: negative weight a_{i + 1}{j + 1} = {A[i, j]:g}")
        if np.any(np.diag(A) != 0):
            i = int(np.flatnonzero(np.diag(A))[0])
            raise GraphError(f"adjacency: self-loop a_{i + 1}{i + 1} = {A[i, i]:g} (must be 0)")
        if b.shape[0] != N:
            raise GraphError(f"pinning: expected {N} entries (one per follower), got {b.shape[0]}")
        if not np.all(np.isfinite(b)) or np.any(b < 0):
            raise GraphError("pinning: entries must be finite and >= 0")
        missing = unreachable_followers(A, b)
        if missing:
            names = ", ".join(str(i) for i in missing)
            raise GraphError(f"Assumption 1 fails: the leader cannot reach follower(s) {names}")
        self.adjacency = A
        self.pinning = b

    @property
    def num_followers(self) -> int:
        return self.adjacency.shape[0]

    @property
    def in_degree(self) -> np.ndarray:
        """c_i = sum_j a_ij."""
        return self.adjacency.sum(axis=1)

    @property
    def laplacian(self) -> np.ndarray:
        """L = C - A."""
        return np.diag(self.in_degree) - self.adjacency

    @property
    def H(self) -> np.ndarray:
        """H = L + B (Lemma 1)."""
        return self.laplacian + np.diag(self.pinning)

    def lemma1(self) -> Lemma1:
        """T, W, R of Lemma 1 and the two numbers the controller needs.

        Returns:
            :func:`lemma1` of :attr:`H`.

        Raises:
            Lemma1Error: As :func:`lemma1`.
        """
        return lemma1(self.H)

    def local_difference_matrix(self, n: int) -> np.ndarray:
        """The matrix D of eq. (7) in stacked form.

        With X = [x_11; ...; x_N1; x_12; ...; x_N2; x_01; x_02] (each block
        of size n), ``D @ X`` is [x_11r; x_12r; x_21r; x_22r; ...]: for each
        follower its position and velocity local differences.

        Args:
            n: The number of joints.

        Returns:
            D, shape (2 N n, 2 N n + 2 n).
        """
        N = self.num_followers
        Hn = np.kron(self.H, np.eye(n))
        bn = np.kron(self.pinning.reshape(-1, 1), np.eye(n))
        D = np.zeros((2 * N * n, 2 * N * n + 2 * n))
        for i in range(N):
            rows_p = slice(2 * i * n, 2 * i * n + n)
            rows_v = slice(2 * i * n + n, 2 * (i + 1) * n)
            D[rows_p, : N * n] = Hn[i * n : (i + 1) * n]
            D[rows_v, N * n : 2 * N * n] = Hn[i * n : (i + 1) * n]
            D[rows_p, 2 * N * n : 2 * N * n + n] = -bn[i * n : (i + 1) * n]
            D[rows_v, 2 * N * n + n :] = -bn[i * n : (i + 1) * n]
        return D


MAX_CONDITION = 1e12  # of H: beyond it Lemma 1's T = H^-1 1 is not trusted


def lemma1(H: np.ndarray) -> Lemma1:
    """Lemma 1 for a given H = L + B: T = H^-1 1, W = diag(1/t_i),
    R = WH + H^T W, whether W and R are positive definite (eigenvalues of
    their symmetric parts), lambda_min(R) and ||WH||.

    Args:
        H: The N x N matrix H = L + B.

    Returns:
        The :class:`Lemma1` quantities.

    Raises:
        Lemma1Error: H is singular, or so ill-conditioned (condition number
            > MAX_CONDITION) that T and W computed from it are meaningless,
            or T has a zero entry (W undefined); its ``failure`` says which.
    """
    H = np.asarray(H, dtype=float)
    key = (H.shape, H.tobytes())
    if key not in _LEMMA1_CACHE:
        _LEMMA1_CACHE.clear()  # the last graph only (validate, then build)
        _LEMMA1_CACHE[key] = _lemma1(H)
    found = _LEMMA1_CACHE[key]
    if isinstance(found, Lemma1Error):
        raise Lemma1Error(found.failure, str(found), found.condition_number)
    values = {f.name: getattr(found, f.name) for f in fields(found)}
    return Lemma1(**{k: v.copy() if isinstance(v, np.ndarray) else v for k, v in values.items()})


_LEMMA1_CACHE: dict = {}


def _lemma1(H: np.ndarray):
    """:func:`lemma1` computed (its Lemma1, or the Lemma1Error it raises).

    The dense algebra at most once per kind, with the values of NumPy's own
    calls: one SVD gives np.linalg.cond and np.linalg.matrix_rank (their
    formulas on the same singular values); W H and H^T W scale rows and
    columns (a diagonal matrix's product, to the bit, without O(N^3)); the
    eigenvalues of the diagonal W are its entries."""
    s = np.linalg.svd(H, compute_uv=False)
    with np.errstate(all="ignore"):
        cond = s[0] / s[-1]  # np.linalg.cond(H)
    if np.isnan(cond) and not np.isnan(H).any():
        cond = np.inf
    rank = np.count_nonzero(s > s.max(initial=0) * (max(H.shape) * np.finfo(s.dtype).eps))
    # An exactly singular H has a finite condition number in floating point
    # (about 1e16 for the letter's sizes); its numerical rank tells.
    if not np.isfinite(cond) or rank < H.shape[0]:
        return Lemma1Error(Lemma1Failure.SINGULAR, "Lemma 1: H = L + B is singular", None)
    if cond > MAX_CONDITION:
        return Lemma1Error(
            Lemma1Failure.ILL_CONDITIONED,
            f"Lemma 1: H = L + B is ill-conditioned "
            f"(condition number {cond:.2g} > {MAX_CONDITION:g})",
            float(cond),
        )
    T = np.linalg.solve(H, np.ones(H.shape[0]))
    if np.any(np.abs(T) <= 1e-12 * np.abs(T).max()):
        return Lemma1Error(
            Lemma1Failure.T_HAS_ZERO_ENTRY,
            "Lemma 1: T = H^-1 1 has a zero entry (W = diag(1/t_i) is undefined)",
            float(cond),
        )
    w = 1.0 / T
    W = np.diag(w)
    WH = w[:, None] * H + 0.0  # W @ H (+ 0.0: no negative zeros)
    R = WH + (H.T * w[None, :] + 0.0)  # W H + H^T W
    eig_R = np.linalg.eigvalsh(0.5 * (R + R.T))
    return Lemma1(
        T=T,
        W=W,
        R=R,
        W_positive_definite=bool(w.min() > 0),
        R_positive_definite=bool(eig_R.min() > 0),
        lambda_min_R=float(eig_R.min()),
        norm_WH=float(np.linalg.norm(WH, 2)),
    )


def directed_ring(
    N: int, pinned: tuple[int, ...] = (1,), weight: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Adjacency and pinning of a ring 1 -> 2 -> ... -> N -> 1 (follower i
    receives from i-1), with the leader pinning the 1-based ``pinned``.

    Args:
        N: The number of followers.
        pinned: The 1-based followers the leader pins.
        weight: The weight of every edge of the ring.

    Returns:
        (adjacency, pinning).
    """
    A = np.zeros((N, N))
    for i in range(N if N > 1 else 0):
        A[i, (i - 1) % N] = weight
    b = np.zeros(N)
    b[[p - 1 for p in pinned]] = 1.0
    return A, b


def mux_matrix(graph: CommunicationGraph, n: int) -> np.ndarray:
    """The map from the mux input [x_1; x_2; ...; x_N; x_01; x_02] (x_i =
    [q_i; v_i]) to [x_11r; x_12r; x_21r; x_22r; ...] (eq. (7)): the local
    difference matrix with the inputs reordered from per-follower states.

    Args:
        graph: The communication graph.
        n: The number of joints.

    Returns:
        The matrix, shape (2 N n, 2 N n + 2 n).
    """
    N = graph.num_followers
    D = graph.local_difference_matrix(n)  # expects [q_1..q_N; v_1..v_N; x01; x02]
    P = np.zeros((2 * N * n + 2 * n, 2 * N * n + 2 * n))
    for i in range(N):
        for k in range(n):
            P[i * n + k, 2 * i * n + k] = 1.0  # q_i
            P[N * n + i * n + k, 2 * i * n + n + k] = 1.0  # v_i
    P[2 * N * n :, 2 * N * n :] = np.eye(2 * n)
    return D @ P
