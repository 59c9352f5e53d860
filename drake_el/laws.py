"""The letter's controller and trigger, eqs. (7)-(11), as plain NumPy functions
(the observer of eq. (5) is in drake_el.observer_laws). No pydrake here.

Notation: n joints; ``M`` is the nominal inertia matrix M-hat_i(q) = g_i^-1,
``bias`` is C-hat_i(q, v) v + G-hat_i(q), so that f_i = -M^-1 bias and
g_i^-1 f_i = -bias (eq. (3)).
"""

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from drake_el.text import shown

# Order of the sampled terms of eq. (9) inside a held-term vector.
HELD_TERMS = ("M_v", "M_s", "M_switch", "M_f", "M_tau_hat")


def local_differences(
    adjacency: np.ndarray,
    pinning: np.ndarray,
    x1: np.ndarray,
    x2: np.ndarray,
    x01: np.ndarray,
    x02: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (7): x_i1r, x_i2r for all followers.

    ``x1``, ``x2`` have shape (N, n); ``x01``, ``x02`` shape (n,). Returns
    two (N, n) arrays.

    Args:
        adjacency: The N x N matrix a_ij.
        pinning: The N pinning gains b_i.
        x1: The followers' positions, shape (N, n).
        x2: The followers' velocities, shape (N, n).
        x01: The leader's position, shape (n,).
        x02: The leader's velocity, shape (n,).

    Returns:
        (x1r, x2r), each of shape (N, n).
    """
    A = np.asarray(adjacency, dtype=float)
    b = np.asarray(pinning, dtype=float)
    c = A.sum(axis=1)
    x1r = c[:, None] * x1 - A @ x1 + b[:, None] * (x1 - x01)
    x2r = c[:, None] * x2 - A @ x2 + b[:, None] * (x2 - x02)
    return x1r, x2r


def sliding_surface(x1r: np.ndarray, x2r: np.ndarray, kappa: float) -> np.ndarray:
    """Eq. (8): s_i = x_i2r + kappa x_i1r.

    Args:
        x1r: The position local difference x_i1r.
        x2r: The velocity local difference x_i2r.
        kappa: The surface's slope.

    Returns:
        s_i, of the shape of ``x1r``.
    """
    return x2r + kappa * x1r


def switching_term(s: np.ndarray, kind: str, boundary_layer: float) -> np.ndarray:
    """The switching term of eqs. (9) and (11): sign(s_i) (the letter, with
    sign(0) = 0) or sat(s_i / boundary_layer) (a boundary layer).

    Args:
        s: The sliding variable s_i.
        kind: ``"sign"`` or ``"saturation"``.
        boundary_layer: The layer's width (``saturation`` only).

    Returns:
        The switching term, of the shape of ``s``.

    Raises:
        ValueError: ``kind`` is neither.
    """
    if kind == "sign":
        return np.sign(s)
    if kind == "saturation":
        return np.clip(s / boundary_layer, -1.0, 1.0)
    raise ValueError(f"switching: {shown(kind)} is not one of sign, saturation")


def held_terms(
    M: np.ndarray,
    v: np.ndarray,
    s: np.ndarray,
    switch: np.ndarray,
    bias: np.ndarray,
    tau_hat: np.ndarray,
) -> np.ndarray:
    """The terms of eq. (9) at one instant, stacked (see HELD_TERMS):
    [g^-1 x_i2, g^-1 s_i, g^-1 sign(s_i), g^-1 f_i, g^-1 tau-hat_i].

    Args:
        M: M-hat_i(q), n x n.
        v: x_i2 (the velocity), shape (n,).
        s: s_i, shape (n,).
        switch: The switching term of ``s``, shape (n,).
        bias: C-hat_i v + G-hat_i, shape (n,).
        tau_hat: tau-hat_i, shape (n,).

    Returns:
        The five terms stacked, shape (5n,).
    """
    # One product for the four g^-1-weighted terms (row k of X @ M^T is
    # M @ X[k]); row 3 holds bias only to be overwritten.
    terms = np.array((v, s, switch, bias, tau_hat)) @ M.T
    terms[3] = -bias
    return terms.reshape(-1)


def control_from_held_terms(held: np.ndarray, kappa: float, k1: float, k2: float) -> np.ndarray:
    """Eq. (11): u_i = g^-1(t_k)(-kappa x_i2 - k1 s_i - k2 sign(s_i) - f_i - tau-hat_i)(t_k).

    A system applying it often precomputes :func:`control_gain_matrix`.

    Args:
        held: The held terms of :func:`held_terms`, shape (5n,).
        kappa: The surface's slope.
        k1: The gain on s_i.
        k2: The gain on the switching term.

    Returns:
        u_i, shape (n,).
    """
    return control_gain_matrix(kappa, k1, k2, held.shape[0] // 5) @ held


def control_gain_matrix(kappa: float, k1: float, k2: float, n: int) -> np.ndarray:
    """Eq. (11) as a linear map: u_i = U @ held for the held terms of
    :func:`held_terms`, U = [-kappa I, -k1 I, -k2 I, -I, -I] (n x 5n).

    Args:
        kappa: The surface's slope.
        k1: The gain on s_i.
        k2: The gain on the switching term.
        n: The number of joints.

    Returns:
        U, shape (n, 5n).
    """
    return np.kron(np.array([[-kappa, -k1, -k2, -1.0, -1.0]]), np.eye(n))


@dataclass(frozen=True)
class TriggerParameters:
    """Constants of eq. (10). ``gain`` is ||WH|| / k_m (Lemma 1, Property 2)."""

    gain: float
    kappa: float
    k1: float
    k2: float
    sigma: float
    a: float
    c: float


def trigger_function(
    held: np.ndarray, current: np.ndarray, s: np.ndarray, t: float, p: TriggerParameters
) -> float:
    """Eq. (10): h_i(t) from the held terms at t_k and the current terms
    (both as built by :func:`held_terms`); the errors e_i1..e_i5 of eq. (9)
    are ``held - current``.

    Args:
        held: The terms of eq. (9) held since t_k, shape (5n,).
        current: The same terms now, shape (5n,).
        s: s_i now, shape (n,).
        t: The time.
        p: The constants of eq. (10).

    Returns:
        h_i(t); an event comes where it reaches 0.
    """
    e = (held - current).tolist()
    n = len(e) // 5
    # Python floats: for these few numbers math.hypot beats NumPy's reductions.
    norms = [math.hypot(*e[k * n : (k + 1) * n]) for k in range(5)]
    weighted = p.kappa * norms[0] + p.k1 * norms[1] + p.k2 * norms[2] + norms[3] + norms[4]
    return p.gain * weighted - 0.5 * p.sigma * math.hypot(*s.tolist()) - decay_term(t, p)


# -- Two joints on Python floats. For n = 2 the 2x2 products and the norms of
# eqs. (9)-(11) cost less on plain floats than the NumPy calls around them;
# these give the values of the generic functions above (to rounding, tested in
# tests/test_math.py) on tuples of floats.


def switching_term_2(s1: float, s2: float, kind: str, boundary_layer: float) -> tuple[float, float]:
    """:func:`switching_term` for two joints, on floats (sign(0) = 0; NaN
    stays NaN, as NumPy's).

    Args:
        s1: s_i, first joint.
        s2: s_i, second joint.
        kind: ``"sign"`` or ``"saturation"``.
        boundary_layer: The layer's width (``saturation`` only).

    Returns:
        The switching term of both joints.

    Raises:
        ValueError: ``kind`` is neither.
    """
    if kind == "sign":
        return _sign(s1), _sign(s2)
    if kind == "saturation":
        return _clip1(s1 / boundary_layer), _clip1(s2 / boundary_layer)
    raise ValueError(f"switching: {kind!r} is not one of sign, saturation")


def _sign(x: float) -> float:
    return 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))


def _clip1(x: float) -> float:
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


def held_terms_2(
    M: tuple[float, float, float],
    v: Sequence[float],
    s: Sequence[float],
    switch: Sequence[float],
    bias: Sequence[float],
    tau_hat: Sequence[float],
) -> list[float]:
    """:func:`held_terms` for two joints, on floats.

    Args:
        M: (M11, M12, M22) of the symmetric M-hat_i(q).
        v: x_i2, two floats.
        s: s_i, two floats.
        switch: The switching term of ``s``, two floats.
        bias: C-hat_i v + G-hat_i, two floats.
        tau_hat: tau-hat_i, two floats.

    Returns:
        The ten floats of the five terms (HELD_TERMS order).
    """
    m11, m12, m22 = M
    v1, v2 = v
    s1, s2 = s
    w1, w2 = switch
    t1, t2 = tau_hat
    return [
        v1 * m11 + v2 * m12,
        v1 * m12 + v2 * m22,
        s1 * m11 + s2 * m12,
        s1 * m12 + s2 * m22,
        w1 * m11 + w2 * m12,
        w1 * m12 + w2 * m22,
        -bias[0],
        -bias[1],
        t1 * m11 + t2 * m12,
        t1 * m12 + t2 * m22,
    ]


def control_from_held_terms_2(
    held: Sequence[float], kappa: float, k1: float, k2: float
) -> tuple[float, float]:
    """:func:`control_from_held_terms` for two joints, on floats.

    Args:
        held: The ten floats of :func:`held_terms_2`.
        kappa: The surface's slope.
        k1: The gain on s_i.
        k2: The gain on the switching term.

    Returns:
        u_i, two floats.
    """
    h = held
    return (
        -kappa * h[0] - k1 * h[2] - k2 * h[4] - h[6] - h[8],
        -kappa * h[1] - k1 * h[3] - k2 * h[5] - h[7] - h[9],
    )


def trigger_function_2(
    held: Sequence[float],
    current: Sequence[float],
    s: Sequence[float],
    t: float,
    p: "TriggerParameters",
) -> float:
    """:func:`trigger_function` for two joints, on floats.

    Args:
        held: The ten held floats (as :func:`held_terms_2` builds them).
        current: The same terms now.
        s: s_i now, two floats.
        t: The time.
        p: The constants of eq. (10).

    Returns:
        h_i(t).
    """
    hy = math.hypot
    e = [a - b for a, b in zip(held, current)]
    weighted = (
        p.kappa * hy(e[0], e[1])
        + p.k1 * hy(e[2], e[3])
        + p.k2 * hy(e[4], e[5])
        + hy(e[6], e[7])
        + hy(e[8], e[9])
    )
    return p.gain * weighted - 0.5 * p.sigma * hy(s[0], s[1]) - p.a * math.exp(-p.c * t)


# A trigger law: h(held, current, s, t, params) -> float, the signature of
# :func:`trigger_function`. An event comes when it reaches 0 from below.
TriggerLaw = Callable[[np.ndarray, np.ndarray, np.ndarray, float, TriggerParameters], float]


def decay_term(t: float, p: TriggerParameters) -> float:
    """The decaying part a e^{-c t} of eq. (10)'s threshold.

    Args:
        t: The time.
        p: The constants of eq. (10).

    Returns:
        a e^{-c t}.
    """
    return p.a * math.exp(-p.c * t)


# -- Dynamic triggering (Girard, IEEE TAC 2015, "Dynamic triggering mechanisms
# for event-triggered control"), in drake_el's sign convention: h_i of eq. (10)
# is negative while the static threshold holds and an event of the static
# rule comes where h_i reaches 0, so the static rule's slack is r_i = -h_i.


@dataclass(frozen=True)
class DynamicTriggerParameters:
    """Constants of the dynamic rule of one follower: ``rate`` lambda_i > 0,
    ``theta`` theta_i > 0, ``eta0`` eta_i(0) >= 0 (see
    :func:`dynamic_trigger_rate`)."""

    rate: float
    theta: float
    eta0: float


def dynamic_trigger_rate(eta: float, h: float, rate: float) -> float:
    """The derivative of the dynamic variable eta_i:

        d/dt eta_i = -lambda_i eta_i + r_i,   r_i = -h_i(t),

    with h_i the static trigger function (eq. (10), or a user's law) and
    r_i its slack (>= 0 while the static threshold holds).

    Args:
        eta: eta_i(t).
        h: h_i(t).
        rate: lambda_i > 0.

    Returns:
        d/dt eta_i.
    """
    return -rate * eta - h


def dynamic_trigger_function(eta: float, h: float, theta: float) -> float:
    """The dynamic rule's trigger function:

        w_i(t) = theta_i h_i(t) - eta_i(t),

    an event when w_i reaches 0 from below, i.e. when
    eta_i + theta_i r_i <= 0 with r_i = -h_i (Girard's condition). Since
    eta_i >= 0, w_i >= 0 implies h_i >= 0: the static rule's event comes
    first (from the same state, the dynamic rule's next event comes no
    sooner); theta_i -> infinity gives back the static rule h_i >= 0. Before
    the event w_i < 0, so r_i > -eta_i / theta_i and d/dt eta_i >
    -(lambda_i + 1 / theta_i) eta_i: eta_i stays >= 0 (eta_i(t) >=
    eta_i(t_k) e^{-(lambda_i + 1/theta_i)(t - t_k)}) while w_i is monitored
    continuously.

    Args:
        eta: eta_i(t) >= 0.
        h: h_i(t).
        theta: theta_i > 0.

    Returns:
        w_i(t).
    """
    return theta * h - eta


# Rounding slack, in periods, for times meant to lie on a grid k * period.
GRID_SLACK = 1e-9


def blackout_end(t_last: float, min_interval: float, period: float) -> float:
    """The first check time (a multiple of ``period``) at or after
    t_k + ``min_interval``: with time regularization no event comes before
    it. ``t_last`` itself when ``min_interval`` <= 0. The GRID_SLACK periods of
    slack keep a sum that rounds just above a grid point on that point; below
    one period the slack is relative (GRID_SLACK of the sum), so that a
    period far longer than t_k + min_interval still ends the blackout at
    the first grid point after 0, not at 0.

    Args:
        t_last: The time of the last event t_k.
        min_interval: The time regularization (0: none).
        period: The check period.

    Returns:
        The end of the blackout.
    """
    if min_interval <= 0:
        return t_last
    x = (t_last + min_interval) / period
    return period * math.ceil(x - GRID_SLACK * min(1.0, x))


@dataclass(frozen=True)
class StatefulTriggerLaw:
    """A trigger law with an internal state x (continuous state of the
    controller, in the Context, integrated by the simulator), for
    ``run(..., trigger_law=StatefulTriggerLaw(...))`` in witness or periodic
    mode:

        d/dt x = derivative(held, current, s, t, params, x),   x(0) = initial,
        an event where event(held, current, s, t, params, x) reaches 0
        (from below for the witness; >= 0 at a periodic check).

    The arguments are those of :func:`trigger_function` and x (a read-only
    array of ``size`` floats); ``derivative`` returns ``size`` floats,
    ``event`` one. x is not reset at events. Both must be pure functions of
    their arguments (witness isolation calls them at times out of order).
    :func:`dynamic_trigger_law` gives the built-in dynamic mode this way.
    """

    size: int
    initial: Sequence[float]
    derivative: Callable[..., Sequence[float]]
    event: Callable[..., float]


def dynamic_trigger_law(
    p: DynamicTriggerParameters, law: Callable | None = None
) -> StatefulTriggerLaw:
    """The dynamic rule (trigger.mode: dynamic) as a :class:`StatefulTriggerLaw`
    on the static law ``law`` (default: eq. (10)): x = [eta_i],
    d/dt eta_i = -lambda_i eta_i - h_i, event w_i = theta_i h_i - eta_i."""
    h_of = trigger_function if law is None else law

    def derivative(held, current, s, t, params, x):
        return [dynamic_trigger_rate(float(x[0]), h_of(held, current, s, t, params), p.rate)]

    def event(held, current, s, t, params, x):
        return dynamic_trigger_function(float(x[0]), h_of(held, current, s, t, params), p.theta)

    return StatefulTriggerLaw(size=1, initial=[p.eta0], derivative=derivative, event=event)
