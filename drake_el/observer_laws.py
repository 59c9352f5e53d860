"""The high-order disturbance observer (HODO) of eq. (5) as plain NumPy
functions: its estimates, its rates, their matrices for a zero-order hold,
the checks of its gains, and the error dynamics of Theorem 1. No pydrake
here.
"""

from collections.abc import Sequence

import numpy as np

from drake_el.text import shown


def observer_estimates(z: np.ndarray, v: np.ndarray, gains: Sequence[np.ndarray]) -> np.ndarray:
    """Eq. (5), first lines: tau-hat^(j-1) = z_j + K_j x_i2, j = 1..m.

    ``z`` has shape (m*n,); returns shape (m*n,) = [tau-hat, tau-hat', ...].

    Args:
        z: The observer's state, shape (m n,).
        v: x_i2 (the velocity), shape (n,).
        gains: K_1..K_m, each n x n.

    Returns:
        The estimates [tau-hat, tau-hat', ...], shape (m n,).
    """
    return z + np.concatenate([K @ v for K in gains])


def observer_rates(
    z: np.ndarray, v: np.ndarray, nominal_acceleration: np.ndarray, gains: Sequence[np.ndarray]
) -> np.ndarray:
    """Eq. (5), rates: dz_j/dt = -K_j (f + g u + tau-hat) + tau-hat^(j), with
    tau-hat^(m) = 0. ``nominal_acceleration`` is f_i + g_i u_i.

    Args:
        z: The observer's state, shape (m n,).
        v: x_i2 (the velocity), shape (n,).
        nominal_acceleration: f_i + g_i u_i, shape (n,).
        gains: K_1..K_m, each n x n.

    Returns:
        dz/dt, shape (m n,).
    """
    m = len(gains)
    n = v.shape[0]
    est = observer_estimates(z, v, gains)
    innovation = nominal_acceleration + est[:n]
    rates = np.empty_like(z)
    for j in range(m):
        nxt = est[(j + 1) * n : (j + 2) * n] if j + 1 < m else 0.0
        rates[j * n : (j + 1) * n] = -gains[j] @ innovation + nxt
    return rates


def observer_rate_matrices(
    gains: Sequence[np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (5) is linear in (z, v, f + g u): dz/dt = Az z + Bv v + Ba (f + g u).

    With Kc = [K_1; ...; K_m], E1 z = z_1 and S the block shift
    (S est)_j = est_{j+1} (0 for j = m): est = z + Kc v, so
    Az = S - Kc E1, Bv = S Kc - Kc K_1, Ba = -Kc.

    Args:
        gains: K_1..K_m, each n x n.

    Returns:
        (Az, Bv, Ba).
    """
    m = len(gains)
    n = gains[0].shape[0]
    Kc = np.vstack(gains)
    S = np.zeros((m * n, m * n))
    for j in range(m - 1):
        S[j * n : (j + 1) * n, (j + 1) * n : (j + 2) * n] = np.eye(n)
    E1 = np.hstack([np.eye(n), np.zeros((n, (m - 1) * n))])
    return S - Kc @ E1, S @ Kc - Kc @ gains[0], -Kc


def observer_update_matrix(gains: Sequence[np.ndarray], period: float) -> np.ndarray:
    """[Phi Gv Ga], applied to [z; v; f + g u], of eq. (5) in one product:
    the rates (Az, Bv, Ba of :func:`observer_rate_matrices`) for
    ``period == 0``, else their forward-Euler step over ``period``,
    z+ = (I + T Az) z + T Bv v + T Ba (f + g u).

    Args:
        gains: K_1..K_m, each n x n.
        period: The zero-order hold's step, or 0 for the rates.

    Returns:
        [Phi Gv Ga], shape (m n, m n + 2 n).
    """
    Az, Bv, Ba = observer_rate_matrices(gains)
    if period > 0:
        Az, Bv, Ba = np.eye(Az.shape[0]) + period * Az, period * Bv, period * Ba
    return np.hstack((Az, Bv, Ba))


def estimate_matrix(gains: Sequence[np.ndarray]) -> np.ndarray:
    """E with tau-hat = E @ [z; q; v]: eq. (5)'s first line, z_1 + K_1 x_i2,
    as one matrix (for a C++ MatrixGain).

    Args:
        gains: K_1..K_m, each n x n.

    Returns:
        E, shape (n, m n + 2 n).
    """
    m, n = len(gains), gains[0].shape[0]
    E = np.zeros((n, m * n + 2 * n))
    E[:, :n] = np.eye(n)
    E[:, m * n + n :] = gains[0]
    return E


def observer_initial_state(v0: np.ndarray, gains: Sequence[np.ndarray]) -> np.ndarray:
    """z_ij(0) = -K_ij x_i2(0): all estimates start at zero.

    Args:
        v0: x_i2(0), shape (n,).
        gains: K_1..K_m, each n x n.

    Returns:
        z(0), shape (m n,).
    """
    return -np.concatenate([K @ v0 for K in gains])


def checked_observer_gains(gains: Sequence, n: int, period: float = 0.0) -> list[np.ndarray]:
    """Gains K_i1..K_im (a list, tuple or array of them) as n x n matrices
    (a scalar k means k I); raises
    ValueError when one is malformed, when A_i of eq. (6) is not Hurwitz,
    or, for a zero-order-hold observer (``period`` > 0), when its forward
    Euler step is unstable: spectral radius of I + period A_i >= 1.

    Args:
        gains: One gain per order: a scalar or an n x n matrix each.
        n: The number of joints.
        period: The zero-order hold's step, or 0 for the continuous observer.

    Returns:
        The gains as n x n float matrices.

    Raises:
        ValueError: As said above.
    """
    # A list, tuple or array only: a dict has a len, and its keys would be
    # taken as the gains.
    if not isinstance(gains, (list, tuple, np.ndarray)) or (
        isinstance(gains, np.ndarray) and gains.ndim == 0
    ):
        raise ValueError(f"gains: expected a list of gains (one per order), got {shown(gains)}")
    if len(gains) < 1:
        raise ValueError("gains: the HODO needs at least one gain (order m >= 1)")
    out = []
    for j, K in enumerate(gains):
        bad = ValueError(
            f"gains[{j}]: expected a finite scalar or {n} x {n} matrix, got {shown(K)}"
        )
        try:
            raw = np.asarray(K)
        except (TypeError, ValueError, OverflowError):
            raise bad from None
        if raw.dtype.kind not in "iuf":  # bool, complex, str, object (huge ints)
            raise bad
        K = raw.astype(float)
        K = K * np.eye(n) if K.ndim == 0 else K
        if K.shape != (n, n) or not np.all(np.isfinite(K)):
            raise bad
        out.append(K)
    A = observer_error_matrix(out)
    eig = np.linalg.eigvals(A)
    if np.max(eig.real) >= 0:
        raise ValueError(
            "gains: A_i of eq. (6) is not Hurwitz (Theorem 1 needs it); eigenvalues "
            + ", ".join(f"{z.real:.4g}{z.imag:+.4g}j" for z in eig)
        )
    if period > 0:
        rho = _step_spectral_radius(A, period)
        if rho >= 1.0:
            raise ValueError(
                f"gains: the zero-order-hold HODO (forward Euler of eq. (5) every {period:g} s) "
                f"is unstable with these gains: spectral radius of I + T A_i = {rho:.4g} >= 1 "
                "(lower the gains or observer.period)"
            )
    return out


def observer_step_spectral_radius(gains: Sequence[np.ndarray], period: float) -> float:
    """Spectral radius of I + period A_i: the estimate error's map over one
    forward-Euler step of the zero-order-hold HODO (< 1: stable).

    Args:
        gains: K_1..K_m, each n x n.
        period: The zero-order hold's step.

    Returns:
        The spectral radius.
    """
    return _step_spectral_radius(observer_error_matrix(gains), period)


def _step_spectral_radius(A: np.ndarray, period: float) -> float:
    with np.errstate(over="ignore", invalid="ignore"):  # huge gains: inf, refused by the caller
        return float(np.max(np.abs(np.linalg.eigvals(np.eye(A.shape[0]) + period * A))))


def observer_error_matrix(gains: Sequence[np.ndarray]) -> np.ndarray:
    """A_i of eq. (6) for gains K_i1..K_im (each n x n).

    Args:
        gains: K_1..K_m, each n x n.

    Returns:
        A_i, shape (m n, m n).
    """
    m = len(gains)
    n = gains[0].shape[0]
    A = np.zeros((m * n, m * n))
    for j, K in enumerate(gains):
        A[j * n : (j + 1) * n, :n] = -K
        if j + 1 < m:
            A[j * n : (j + 1) * n, (j + 1) * n : (j + 2) * n] = np.eye(n)
    return A
