"""The theory report ("drake-el check"): the letter's conditions, judged for
a :class:`~drake_el.scenario.Scenario` before (and, for Theorem 3, after) a run.

Every condition of the letter that can be evaluated from the scenario alone
is computed here as plain NumPy math, each function citing the letter's
statement it checks:

- Assumption 1 (directed spanning tree rooted at the leader),
- Lemma 1 (H = L + B nonsingular, T = H^-1 1, W = diag(1/t_i), R = WH + H^T W),
- Property 2 (k_m-lower, k_m-upper, k_c, k_g of the nominal models),
- Assumption 2 (the m-th derivative of the disturbance in L2),
- Theorem 1 (A_i Hurwitz and lambda_min(Q) - lambda_max(P)^2 > 0),
- Assumption 4 (phi02 >= ||x02||, varphi02 >= ||xdot02|| for the leader),
- Theorem 2 (k1 > (2 sigma + ||WH||^2) / lambda_min(R), k2 > varphi02 + kappa phi02),
- the trigger's parameter ranges of eq. (10),
- Theorem 3's hypothesis (Assumption 3) and whether the usual argument for
  it (a continuous e_i) applies, plus what a run measured
  (:func:`add_run_measurements`).

The report is a JSON-serialisable dict (:func:`theory_report`);
:func:`failed_conditions` lists the sufficient conditions that fail and
:func:`format_report` renders the whole report in words.

This module prints nothing, never exits, and has no import-time side
effects; pydrake is imported inside the functions that need it.
"""

import copy
import math
from collections.abc import Callable, Sequence
from fractions import Fraction

import numpy as np

from drake_el import arms, graph, laws
from drake_el.files import plain
from drake_el.names import cache_for_planar_arms, callable_name
from drake_el.scenario import (
    LETTER_ACTUAL_MASSES,
    LETTER_DISTURBANCES,
    ArmParameters,
    GraphConfig,
    LeaderConfig,
    Scenario,
    Sinusoid,
    observer_gains,
    validate,
    validate_arm,
)

#: Relative tolerance for "the closed form and the search agree".
AGREEMENT_RTOL = 1e-6


def choices_text(
    scenario: Scenario, robot: str | None = None, trigger_law: str | None = None
) -> str:
    """The choices that are ours, not the letter's, in ``scenario`` (for
    summaries and reports): what it takes of our defaults where the letter
    is silent, and its departures from the letter. ``robot`` and
    ``trigger_law`` name a user's arm_factory and trigger law."""
    out = []
    if scenario.graph == GraphConfig():
        out.append(
            "Fig. 2's graph is lost: ours is a ring 1->2->3->4->1 with unit weights, the "
            "leader pinning followers 1 and 3"
        )
    else:
        out.append("the graph is the scenario's (Fig. 2 is lost)")
    if robot is not None:
        out.append(f"the arms are built by {robot}")
    elif _arms_are_our_default(scenario):
        out.append(
            "the letter gives no arm parameters: ours are planar two-link arms of uniform rods "
            "(nominal 1 kg, 1 m), actual masses (1.2, 1.1), (0.9, 1.2), (1.1, 0.9), (1.3, 1.25)"
        )
    else:
        out.append(
            f"the arms are planar {scenario.num_joints}-link arms of uniform rods with the "
            "scenario's masses and lengths"
        )
    if scenario.leader != LeaderConfig():
        out.append("the leader is the scenario's, not the letter's (sin t, cos t)")
    if [f.disturbance for f in scenario.followers] == LETTER_DISTURBANCES:
        out.append("the letter's cos terms are written as sin terms with phase pi/2")
    else:
        out.append("the disturbances are the scenario's, not the letter's")
    if scenario.observer.period > 0:
        held = (
            ""
            if scenario.trigger.mode == "continuous"
            else "; its first step is at t = 0, and the initial sample holds its estimate"
        )
        out.append(
            f"the HODO is a {_g(scenario.observer.period)} s zero-order hold (forward Euler"
            f"{held}), where the letter's is continuous"
        )
    out.append("tau-hat(0) = 0 and its derivatives too (z_j(0) = -K_ij v(0))")
    if scenario.controller.switching == "sign":
        out.append("sign(0) = 0")
    else:
        out.append(
            f"sat(s / {_g(scenario.controller.boundary_layer)}) replaces the letter's sign(s)"
        )
    mode = scenario.trigger.mode
    if mode == "continuous":
        out.append(
            "trigger.mode = continuous: no event trigger at all (u_i of eq. (11) on the "
            "current values), a baseline outside the letter"
        )
    else:
        if mode == "periodic":
            out.append(
                f"trigger.mode = periodic: h_i is checked every {_g(scenario.trigger.period)} s, "
                "where the letter monitors it continuously"
            )
        if trigger_law is not None:
            out.append(f"the trigger law is {trigger_law}, not eq. (10)")
        if scenario.trigger.min_interval > 0:
            out.append(
                f"min_interval = {_g(scenario.trigger.min_interval)} s (time regularization), "
                "which the letter does not have"
            )
            # Witness events fall between checks, and a min_interval off the
            # check grid ends between checks: either way the blackout lasts
            # until the next check.
            ratio = scenario.trigger.min_interval / scenario.trigger.period
            on_grid = abs(ratio - round(ratio)) <= laws.GRID_SLACK * max(1.0, ratio)
            if mode == "witness" or not on_grid:
                out.append(
                    "the blackout after an event ends at the first check at or after "
                    f"t_k + min_interval, up to trigger.period = {_g(scenario.trigger.period)} s "
                    "later"
                )
    return "Choices that are ours, not the letter's (see README): " + "; ".join(out) + "."


def _arms_are_our_default(scenario: Scenario) -> bool:
    return (
        scenario.num_followers == len(LETTER_ACTUAL_MASSES)
        and all(f.nominal == ArmParameters() for f in scenario.followers)
        and [list(f.actual.masses) for f in scenario.followers] == LETTER_ACTUAL_MASSES
        and all(f.actual.lengths == ArmParameters().lengths for f in scenario.followers)
        and all(f.actual.gravity == ArmParameters().gravity for f in scenario.followers)
    )


# ------------------------------------------------------------------ helpers


def _plural(count: int, word: str) -> str:
    return f"{count} {word}" if count == 1 else f"{count} {word}s"


def _g(x, digits: int = 4) -> str:
    """A number with ``digits`` significant digits (``n/a`` for None)."""
    if x is None:
        return "n/a"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_g(v, digits) for v in x) + "]"
    return f"{float(x):.{digits}g}"


def _names(followers: Sequence[int]) -> str:
    return ", ".join(str(i) for i in followers)


def _agree(a: float, b: float, rtol: float = AGREEMENT_RTOL) -> bool:
    return bool(abs(a - b) <= rtol * max(1.0, abs(a), abs(b)))


# ------------------------------------------------------ Assumption 1, Lemma 1


def assumption1(adjacency, pinning) -> dict:
    """Assumption 1 of the letter: the graph G-tilde (leader 0 and followers)
    contains a directed spanning tree rooted at the leader, i.e. every
    follower is reachable from the leader along directed edges.

    Works on raw matrices (``adjacency[i][j] = a_ij > 0``: follower i+1
    receives from follower j+1; ``pinning[i] = b_i``), also on graphs that
    :func:`drake_el.scenario.validate` refuses. Returns
    ``{"holds": bool, "unreachable_followers": [1-based ints]}``.
    """
    A = np.asarray(adjacency, dtype=float)
    b = np.asarray(pinning, dtype=float).reshape(-1)
    missing = graph.unreachable_followers(A, b)
    return {"holds": not missing, "unreachable_followers": [int(i) for i in missing]}


def graph_matrix_H(adjacency, pinning) -> np.ndarray:
    """H = L + B with L = C - A, C = diag(sum_j a_ij), B = diag(b_i) (Lemma 1)."""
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
        "note": "",
    }
    try:
        lem = graph.lemma1(H)
    except graph.GraphError as e:
        out["H_nonsingular"] = "is singular" not in str(e)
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
    if lem.R_positive_definite:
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


# ------------------------------------------------------------- Property 2


def two_link_mass_bounds_exact(params: ArmParameters) -> tuple[float, float]:
    """Property 2's k_m-lower and k_m-upper for the two-link arm, exactly.

    M-hat(q) = M0 + cos(q2) M1 is affine in c = cos q2 in [-1, 1].
    lambda_min of an affine symmetric matrix function is concave in c (a
    minimum of linear functions x^T M(c) x) and lambda_max is convex, so
    both extremes over the segment sit at an end point c = +-1. (They are
    not monotone in c: for the nominal arm lambda_min is 0.264 at c = -1,
    0.325 at c = -0.5, 0.255 at c = 0 and 0.0663 at c = 1.)
    """
    k = arms.TwoLinkConstants.from_parameters(params)
    lo, hi = math.inf, -math.inf
    for c in (-1.0, 1.0):
        m12 = k.t2 + k.t3 * c
        w = np.linalg.eigvalsh(np.array([[k.t1 + k.t2 + 2 * k.t3 * c, m12], [m12, k.t2]]))
        lo, hi = min(lo, float(w[0])), max(hi, float(w[-1]))
    return lo, hi


def two_link_gravity_bound(params: ArmParameters) -> float:
    """Property 2's k_g = max_q ||G-hat(q)|| for the two-link arm, closed form.

    G = g (t4 cos q1 + t5 cos(q1+q2), t5 cos(q1+q2)); with a = cos q1 and
    b = cos(q1+q2) ranging independently over [-1, 1], ||G||^2 / g^2 =
    (t4 a + t5 b)^2 + (t5 b)^2 is convex in (a, b), so its maximum is at a
    corner, a = b = +-1 (t4, t5 > 0): k_g = g sqrt((t4 + t5)^2 + t5^2),
    reached at q = (0, 0).
    """
    k = arms.TwoLinkConstants.from_parameters(params)
    return float(k.g * math.hypot(k.t4 + k.t5, k.t5))


def _golden_max(fun: Callable[[float], float], lo: float, hi: float, iters: int = 80) -> float:
    """Maximizer of a unimodal scalar function on [lo, hi] (golden section)."""
    r = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    x1, x2 = b - r * (b - a), a + r * (b - a)
    f1, f2 = fun(x1), fun(x2)
    for _ in range(iters):
        if f1 < f2:
            a, x1, f1 = x1, x2, f2
            x2 = a + r * (b - a)
            f2 = fun(x2)
        else:
            b, x2, f2 = x2, x1, f1
            x1 = b - r * (b - a)
            f1 = fun(x1)
    return 0.5 * (a + b)


def _max_1d(
    fun_vec: Callable[[np.ndarray], np.ndarray], lo: float, hi: float, samples: int = 20001
) -> float:
    """max of a smooth scalar function on [lo, hi]: dense grid, then golden
    section around the best few grid points."""
    x = np.linspace(lo, hi, samples)
    y = fun_vec(x)
    h = x[1] - x[0]
    best = float(y.max())
    for i in np.argsort(y)[-5:]:
        xs = _golden_max(
            lambda s: float(fun_vec(np.array([s]))[0]), max(lo, x[i] - h), min(hi, x[i] + h)
        )
        best = max(best, float(fun_vec(np.array([xs]))[0]))
    return best


def two_link_coriolis_bounds(params: ArmParameters) -> tuple[float, float]:
    """Property 2's k_c for the two-link arm, closed form up to a 1-D maximum.

    C-hat v = h (-(2 v1 v2 + v2^2), v1^2) with h = t3 sin q2. Its Christoffel
    matrix is C(q, v) = h [[-v2, -(v1 + v2)], [v1, 0]], linear in v, so
    ||C(q, v)|| / ||v|| = |h| ||N(u)|| with u = v / ||v|| = (cos th, sin th)
    and N(u) = [[-u2, -(u1 + u2)], [u1, 0]]. Hence

        k_c (matrix)  = t3 max_th sigma_max(N(u)),
        k_c (vector)  = t3 max_th ||N(u) u||    (sup ||C v|| / ||v||^2),

    at |sin q2| = 1. Returns (matrix, vector); the maxima over th come from
    a dense grid refined by golden section. (Both constants are 1.6445.)
    """
    k = arms.TwoLinkConstants.from_parameters(params)

    def sigma(th):
        c, s = np.cos(th), np.sin(th)
        N = np.stack([np.stack([-s, -(c + s)], -1), np.stack([c, 0 * c], -1)], -2)
        return np.linalg.norm(N, 2, axis=(-2, -1))

    def vector(th):
        c, s = np.cos(th), np.sin(th)
        return np.hypot(2 * c * s + s * s, c * c)

    return k.t3 * _max_1d(sigma, 0.0, math.pi), k.t3 * _max_1d(vector, 0.0, math.pi)


def christoffel_tensor(coriolis: Callable, q: np.ndarray, n: int) -> np.ndarray:
    """Gamma[i, j, k] with C(q, v)_ij = sum_k Gamma[i, j, k] v_k, from calls
    of ``coriolis(q, v) = C(q, v) v`` only (Property 2 needs the matrix).

    C v is a quadratic form in v whose symmetric coefficient tensor is
    unique; polarization recovers it:
    Gamma[:, j, k] = (c(e_j + e_k) - c(e_j - e_k)) / 4 and Gamma[:, j, j] =
    c(e_j). For a rigid-body model this is exactly the Christoffel-symbol
    factorization (c_ijk symmetric in j, k), the one for which
    dM/dt - 2C is skew-symmetric.
    """
    E = np.eye(n)
    G = np.empty((n, n, n))
    for j in range(n):
        G[:, j, j] = coriolis(q, E[j])
        for k in range(j + 1, n):
            b = 0.25 * (np.asarray(coriolis(q, E[j] + E[k])) - coriolis(q, E[j] - E[k]))
            G[:, j, k] = b
            G[:, k, j] = b
    return G


def _unit_vectors(n: int, rng: np.random.Generator, count: int = 180) -> np.ndarray:
    """Unit vectors covering the sphere up to sign (the functions searched
    are even in v): an angle grid on the half circle for n = 2, random
    directions plus basis and diagonal vectors otherwise."""
    if n == 1:
        return np.ones((1, 1))
    if n == 2:
        th = np.linspace(0.0, math.pi, count, endpoint=False)
        return np.stack([np.cos(th), np.sin(th)], -1)
    E = np.eye(n)
    extra = [E[i] + s * E[j] for i in range(n) for j in range(i + 1, n) for s in (1.0, -1.0)]
    V = np.vstack([rng.normal(size=(count * n, n)), E, np.array(extra)])
    return V / np.linalg.norm(V, axis=1, keepdims=True)


def _refine_on_sphere(
    fun_batch: Callable[[np.ndarray], np.ndarray], v: np.ndarray, best: float
) -> tuple[float, np.ndarray]:
    """Coordinate search on the unit sphere (moves +-step along each axis,
    then renormalizes), maximizing a vectorized ``fun_batch``."""
    n = v.shape[0]
    E = np.vstack([np.eye(n), -np.eye(n)])
    for step in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        for _ in range(50):
            cand = v + step * E
            cand /= np.linalg.norm(cand, axis=1, keepdims=True)
            vals = fun_batch(cand)
            j = int(np.argmax(vals))
            if vals[j] <= best:
                break
            best, v = float(vals[j]), cand[j]
    return best, v


def _q_candidates(n: int, samples: int, rng: np.random.Generator) -> np.ndarray:
    """Configurations to search over: random in [-pi, pi]^n, plus a full 10
    degree grid for n <= 2 (or a grid on each axis otherwise)."""
    qs = [rng.uniform(-math.pi, math.pi, size=(samples, n))]
    grid = np.linspace(-math.pi, math.pi, 37)
    if n <= 2:
        mesh = np.meshgrid(*([grid] * n), indexing="ij")
        qs.append(np.stack([m.ravel() for m in mesh], -1))
    else:
        for axis in range(n):
            Q = np.zeros((grid.size, n))
            Q[:, axis] = grid
            qs.append(Q)
    return np.vstack(qs)


def coriolis_bounds(model, num_joints: int, samples: int = 1000, seed: int = 0) -> dict:
    """Search estimates of Property 2's k_c for any nominal model.

    Property 2 asks ||C-hat(q, qdot)|| <= k_c ||qdot|| for the *matrix*
    C-hat. The model only gives the vector C v (``model.coriolis(q, v)``),
    so the matrix is rebuilt by polarization (:func:`christoffel_tensor`,
    the Christoffel factorization). Since C(q, v) is linear in v,

        k_c = sup_q sup_{||u|| = 1} ||C(q, u)||_2            ("k_c"),

    searched over q (random + grid, then coordinate refinement) and unit u
    (grid on the sphere, then refinement). Also reported:

        k_c_vector = sup_q sup_{||u|| = 1} ||coriolis(q, u)||

    i.e. sup ||C v|| / ||v||^2. Because ||C(q, u) u|| <= ||C(q, u)||, it is
    only a lower bound on the matrix constant in general (and it does not
    depend on which factorization C is meant); for the two-link arm the
    two coincide (1.6445 t3). Both are search estimates: the true suprema
    are at least as large.
    """
    rng = np.random.default_rng(seed)
    # Fewer directions per dimension beyond three joints: the direction grid
    # is what each trial q costs, and the directions are refined at the end.
    V0 = _unit_vectors(num_joints, rng, count=180 if num_joints <= 3 else 40)

    def batch_matrix(G):
        return lambda V: np.linalg.norm(np.einsum("ijk,pk->pij", G, V), 2, axis=(-2, -1))

    def batch_vector(G):
        return lambda V: np.linalg.norm(np.einsum("ijk,pj,pk->pi", G, V, V), axis=-1)

    def make(kind, refine):
        def fun(q):
            G = christoffel_tensor(model.coriolis, q, num_joints)
            fb = batch_matrix(G) if kind == "matrix" else batch_vector(G)
            vals = fb(V0)
            i = int(np.argmax(vals))
            if not refine:
                return float(vals[i])
            return _refine_on_sphere(fb, V0[i], float(vals[i]))[0]

        return fun

    cands = _q_candidates(num_joints, samples, rng)
    # q by the coordinate search on the direction grid V0; the directions
    # refined once, at the best q (refining them at every trial q costs
    # minutes for five or six joints and moved no estimate).
    _, q_kc = arms.maximize_over_q(make("matrix", False), cands)
    _, q_kv = arms.maximize_over_q(make("vector", False), cands)
    kc = make("matrix", True)(q_kc)
    kv = make("vector", True)(q_kv)
    return {"k_c": kc, "k_c_vector": kv, "q_at_max": q_kc.tolist()}


def gravity_bound(model, num_joints: int, samples: int = 1000, seed: int = 0) -> dict:
    """Search estimate of Property 2's k_g = max_q ||G-hat(q)|| for any
    nominal model (random + grid candidates, coordinate refinement)."""
    rng = np.random.default_rng(seed)
    cands = _q_candidates(num_joints, samples, rng)
    kg, q = arms.maximize_over_q(lambda q: float(np.linalg.norm(model.gravity(q))), cands)
    return {"k_g": kg, "q_at_max": q.tolist()}


def _property2(masses: tuple, lengths: tuple, gravity: float, arm_factory, key: str) -> dict:
    params = ArmParameters(masses=list(masses), lengths=list(lengths), gravity=gravity)
    lo, hi = arms.mass_bounds(params, arm_factory, key)  # what eq. (10) uses
    return _property2_searches(masses, lengths, gravity, lo, hi, arm_factory)


@cache_for_planar_arms(maxsize=32)
def _property2_searches(
    masses: tuple, lengths: tuple, gravity: float, lo: float, hi: float, arm_factory
) -> dict:
    params = ArmParameters(masses=list(masses), lengths=list(lengths), gravity=gravity)
    model = arms.PlantNominalModel(arms.make_arm(params, arm_factory))
    n = model.num_joints
    source = arms.mass_bounds_source(params, arm_factory)
    # The plant search: held against the closed form where there is one;
    # otherwise it is what mass_bounds gave (not searched twice).
    lo_s, hi_s = arms.mass_matrix_bounds(model, n) if source == arms.CLOSED_FORM else (lo, hi)
    kc = coriolis_bounds(model, n)
    kg = gravity_bound(model, n)
    row = {
        "nominal": {"masses": list(masses), "lengths": list(lengths), "gravity": gravity},
        "k_m_lower": lo,
        "k_m_upper": hi,
        "k_m_lower_search": lo_s,
        "k_m_upper_search": hi_s,
        "k_m_search_difference": max(abs(lo - lo_s), abs(hi - hi_s)),
        "k_c": kc["k_c"],
        "k_c_vector": kc["k_c_vector"],
        "k_g": kg["k_g"],
    }
    if source != arms.CLOSED_FORM:
        # No closed form to hold the search against: k_m, k_c, k_g are the
        # plant search's estimates (exact for k_m of one rod).
        row.update(
            k_m_source=source,
            k_m_lower_endpoints=None,
            k_m_upper_endpoints=None,
            k_m_agree=None,
            k_c_closed_form=None,
            k_c_vector_closed_form=None,
            k_c_agree=None,
            k_g_closed_form=None,
            k_g_agree=None,
        )
        return plain(row)
    lo_x, hi_x = two_link_mass_bounds_exact(params)
    kc_m, kc_v = two_link_coriolis_bounds(params)
    kg_x = two_link_gravity_bound(params)
    row.update(
        k_m_source=arms.CLOSED_FORM,
        k_m_lower_endpoints=lo_x,
        k_m_upper_endpoints=hi_x,
        k_m_agree=_agree(lo, lo_s) and _agree(hi, hi_s) and _agree(lo, lo_x) and _agree(hi, hi_x),
        k_c_closed_form=kc_m,
        k_c_vector_closed_form=kc_v,
        k_c_agree=_agree(kc["k_c"], kc_m) and _agree(kc["k_c_vector"], kc_v),
        k_g_closed_form=kg_x,
        k_g_agree=_agree(kg["k_g"], kg_x),
    )
    return plain(row)


def property2_follower(
    params: ArmParameters, arm_factory: arms.ArmFactory | None = None, key: str = "params"
) -> dict:
    """Property 2 for one nominal arm. Two links: k_m-lower/upper in closed
    form (:func:`drake_el.arms.two_link_mass_bounds`, checked against the
    end-point formula :func:`two_link_mass_bounds_exact`) and by search on
    the MultibodyPlant (:func:`drake_el.arms.mass_matrix_bounds`); k_c
    (:func:`coriolis_bounds`) and k_g (:func:`gravity_bound`) by search on
    the plant, each checked against the two-link closed form. Other link
    counts and a user's ``arm_factory``: the plant searches alone
    (``*_agree`` and the closed forms are None; ``k_m_source`` says where
    k_m comes from)."""
    validate_arm(params, key)
    return copy.deepcopy(_property2(*arms.params_key(params), arm_factory, key))


def property2_report(
    scenario: Scenario, norm_WH: float | None, arm_factory: arms.ArmFactory | None = None
) -> dict:
    """Property 2 for every follower's nominal model, the overall constants
    (k_m-lower = min over followers, as used by eq. (10)) and the trigger
    gain ||WH|| / k_m-lower of eq. (10)."""
    per_follower = arms.per_distinct_nominal_arm(
        scenario.followers, lambda params, key: property2_follower(params, arm_factory, key)
    )
    rows = [{"follower": i + 1, **copy.deepcopy(r)} for i, r in enumerate(per_follower)]
    km = min(r["k_m_lower"] for r in rows)
    return plain(
        {
            "followers": rows,
            "k_m_lower": km,
            "k_m_upper": max(r["k_m_upper"] for r in rows),
            "k_c": max(r["k_c"] for r in rows),
            "k_g": max(r["k_g"] for r in rows),
            # None: no closed form to compare with (a search alone).
            "all_agree": None
            if all(r["k_m_agree"] is None for r in rows)
            else all(
                r[key] is not False for r in rows for key in ("k_m_agree", "k_c_agree", "k_g_agree")
            ),
            "trigger_gain": None if norm_WH is None else norm_WH / km,
            "note": (
                "Two links: k_m from the closed form (M-hat depends on cos q2 only; extremes at "
                "cos q2 = +-1), held against the plant search; other link counts: the plant "
                "search's estimates (k_m_source). k_c is sup ||C-hat(q, u)|| over q and unit u for the "
                "Christoffel matrix rebuilt from C-hat v by polarization; k_c_vector = "
                "sup ||C-hat(q, u) u|| is a lower bound on it in general. k_g = max ||G-hat(q)||, "
                "closed form (two links) g sqrt((t4 + t5)^2 + t5^2) at q = 0. trigger_gain = ||WH|| / k_m-lower "
                "(eq. (10))."
            ),
        }
    )


# ----------------------------------------------------------- Assumption 2


def _joint_amplitudes(terms: Sequence[Sinusoid], m: int) -> float:
    """Amplitude of the persistent part of d^m/dt^m of sum A sin(w t + p):
    terms are grouped by |w| (complex amplitudes summed, so cancelling terms
    cancel); returns the largest resulting amplitude times |w|^m (0 when the
    m-th derivative vanishes, i.e. is in L2)."""
    groups: dict[float, complex] = {}
    for s in terms:
        w = float(s.frequency)
        if w == 0.0 or s.amplitude == 0.0:
            continue
        # A sin(w t + p) with w < 0 equals -A sin(|w| t - p).
        a, p = (
            (float(s.amplitude), float(s.phase))
            if w > 0
            else (-float(s.amplitude), -float(s.phase))
        )
        key = round(abs(w), 12)
        groups[key] = groups.get(key, 0j) + a * complex(math.cos(p), math.sin(p))
    amps = [abs(z) * w**m for w, z in groups.items() if abs(z) > 1e-12]
    return max(amps, default=0.0)


def _model_error(fol, arm_factory) -> bool:
    """Whether follower ``fol``'s actual arm differs from its nominal one:
    by their parameters for the planar arms of rods; for a user's robot by
    the two plants it builds (M-hat and the bias at 20 sampled states), since
    a factory may ignore the parameters."""
    if arm_factory is None:
        return fol.actual != fol.nominal
    nominal = arms.nominal_model(fol.nominal, arm_factory)
    actual = arms.nominal_model(fol.actual, arm_factory)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, v = (
            rng.uniform(-math.pi, math.pi, nominal.num_joints),
            rng.normal(size=nominal.num_joints),
        )
        Mn, bn = nominal.mass_and_bias(q, v)
        Ma, ba = actual.mass_and_bias(q, v)
        if not (
            np.allclose(Mn, Ma, rtol=1e-12, atol=1e-12)
            and np.allclose(bn, ba, rtol=1e-12, atol=1e-12)
        ):
            return True
    return False


def assumption2_report(scenario: Scenario, arm_factory=None) -> dict:
    """Assumption 2 of the letter: tau_i and its derivative are bounded,
    tau_i is m times differentiable and d^m tau_i / dt^m is in L2
    (m = observer order). Theorems 1 and 2 rest on it (Theorem 1's error
    e_i is driven by omega_i = d^m tau_i / dt^m, eq. (6)).

    Only the external part tau*_i can be judged before a run. A sum of
    sinusoids is smooth and bounded, but its m-th derivative is a
    persistent sinusoid, not square-integrable on [0, inf), unless every
    non-zero frequency cancels. The model-error part of the lumped tau_i
    (Delta M qddot + Delta C qdot + Delta G along a leader that never stops)
    is persistent too whenever actual and nominal arms differ. So for the
    letter's own simulation Assumption 2 fails: the observer error can only
    be expected to become small (higher gains, smaller error), not to reach
    zero."""
    m = int(scenario.observer.order)
    rows, failing = [], []
    for i, fol in enumerate(scenario.followers, start=1):
        amp = max((_joint_amplitudes(terms, m) for terms in fol.disturbance), default=0.0)
        model_error = _model_error(fol, arm_factory)
        rows.append(
            {
                "follower": i,
                "persistent_mth_derivative_amplitude": amp,
                "external_in_L2": amp == 0.0,
                "model_error": model_error,
            }
        )
        if amp > 0.0:
            failing.append(i)
    lead = scenario.leader
    leader_moves = any(a != 0 and w != 0 for a, w in zip(lead.amplitude, lead.frequency))
    model_error = [r["follower"] for r in rows if r["model_error"]]
    # Along a leader that never stops, a follower that tracks it moves
    # periodically for ever; its model-error torque (Delta M qddot + Delta C
    # qdot + Delta G) then persists, and its m-th derivative is not in L2
    # unless it vanishes along the motion; with a held u_i it also jumps at
    # every event (the note says so).
    model_failing = model_error if leader_moves else []
    return plain(
        {
            "order_m": m,
            "followers": rows,
            "external_holds": not failing,
            "failing_followers": failing,
            "model_error_followers": model_error,
            "model_error_failing_followers": model_failing,
            "holds": not failing and not model_failing,
            "note": (
                "Bounded and smooth: yes (sums of sinusoids). d^m tau*/dt^m in L2: only if it "
                "vanishes; a persistent sinusoid is not square-integrable. The lumped tau_i also "
                "contains the model error (actual != nominal arm); along a leader that never "
                "stops it persists, so its m-th derivative is not in L2 either, and with a "
                "held u_i (event-triggered or periodic control) it jumps at every event, so it "
                "is not even continuous (M^-1 - M-hat^-1 multiplies u_i). Where Assumption 2 fails, Theorem 1's 'observer error -> 0' is not "
                "guaranteed (only an ultimately small error)."
            ),
        }
    )


# ------------------------------------------------------------- Theorem 1


def lyapunov_P(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """P solving P A + A^T P = -Q (Theorem 1), via Drake's
    RealContinuousLyapunovEquation (A^T X + X A + Q = 0)."""
    from pydrake.math import RealContinuousLyapunovEquation

    P = np.asarray(RealContinuousLyapunovEquation(np.asarray(A, float), np.asarray(Q, float)))
    return 0.5 * (P + P.T)


def theorem1_gain_set(gains: Sequence[np.ndarray]) -> dict:
    """Theorem 1 of the letter for one set of HODO gains K_1..K_m (each
    n x n): A_i of eq. (6), its eigenvalues, whether it is Hurwitz, P with
    P A + A^T P = -Q for Q = I, and the condition
    lambda_min(Q) - lambda_max(P)^2 > 0.

    Scaling: with Q = alpha I, P = alpha P1 (the equation is linear), so the
    condition reads alpha - alpha^2 lambda_max(P1)^2 > 0, true iff
    0 < alpha < 1 / lambda_max(P1)^2 = ``alpha_max`` (largest margin at
    alpha_max / 2). For any Q > 0 likewise beta Q works iff
    beta < lambda_min(Q) / lambda_max(P_Q)^2. Since A Hurwitz gives P > 0
    for every Q > 0, the condition can always be met by scaling Q down: it
    adds nothing beyond "A_i Hurwitz". (It comes from bounding
    2 e^T P B omega <= lambda_max(P)^2 ||e||^2 + ||omega||^2 with a fixed
    Young weight; a free weight removes it.) If A is not Hurwitz no
    P > 0 exists for Q > 0 (Lyapunov), whatever the inequality says about
    the indefinite P the equation may still have.
    """
    gains = [np.atleast_2d(np.asarray(K, dtype=float)) for K in gains]
    A = laws.observer_error_matrix(gains)
    eig = np.linalg.eigvals(A)
    eig = eig[np.lexsort((eig.imag, eig.real))]
    hurwitz = bool(np.max(eig.real) < 0)
    out = {
        "order_m": len(gains),
        "gains": [K.tolist() for K in gains],
        "A": A,
        "eigenvalues": [[float(z.real), float(z.imag)] for z in eig],
        "hurwitz": hurwitz,
        "P": None,
        "P_positive_definite": False,
        "lambda_min_Q": 1.0,
        "lambda_max_P": None,
        "condition_value_Q_identity": None,
        "holds_for_Q_identity": False,
        "can_be_met": hurwitz,
        "alpha_max": None,
        "alpha_best": None,
    }
    if hurwitz:
        P = lyapunov_P(A, np.eye(A.shape[0]))
        w = np.linalg.eigvalsh(P)
        lmax = float(w[-1])
        out.update(
            P=P,
            P_positive_definite=bool(w[0] > 0),
            lambda_max_P=lmax,
            condition_value_Q_identity=1.0 - lmax**2,
            holds_for_Q_identity=bool(1.0 - lmax**2 > 0),
            alpha_max=1.0 / lmax**2,
            alpha_best=0.5 / lmax**2,
        )
        out["note"] = (
            f"A_i is Hurwitz. With Q = I, lambda_max(P) = {_g(lmax)} and "
            f"lambda_min(Q) - lambda_max(P)^2 = {_g(1 - lmax**2)}"
            + (" > 0." if lmax**2 < 1 else " <= 0: fails for Q = I.")
            + f" With Q = alpha I, P = alpha P1, the condition holds iff alpha < "
            f"1/lambda_max(P1)^2 = {_g(1 / lmax**2)}. The condition is not scale-invariant: "
            "for any Q > 0 it holds after scaling Q down, so it adds nothing beyond Hurwitz."
        )
    else:
        out["note"] = (
            "A_i is not Hurwitz: no P > 0 solves P A + A^T P = -Q with Q > 0, so Theorem 1 "
            "does not apply (the observer error need not decay)."
        )
    return plain(out)


def theorem1_report(scenario: Scenario) -> dict:
    """Theorem 1 per distinct gain set (all followers share
    ``scenario.observer``'s gains, so there is one set)."""
    gains, period = observer_gains(scenario), scenario.observer.period
    gain_set = theorem1_gain_set(gains)
    # Ours: the zero-order-hold HODO steps eq. (5) by forward Euler; its
    # error map I + T A_i must be stable too (validate refuses >= 1).
    zoh = period > 0 and gain_set["hurwitz"]
    sets = [
        dict(
            gain_set,
            followers=list(range(1, scenario.num_followers + 1)),
            zoh_period=period if period > 0 else None,
            zoh_spectral_radius=laws.observer_step_spectral_radius(gains, period) if zoh else None,
        )
    ]
    return {
        "gain_sets": sets,
        "hurwitz": all(s["hurwitz"] for s in sets),
        "can_be_met": all(s["can_be_met"] for s in sets),
        "note": sets[0]["note"],
    }


# ----------------------------------------------------------- Assumption 4


def _common_period(
    freqs: Sequence[float], max_den: int = 1000, rtol: float = 1e-9
) -> tuple[float, int] | None:
    """(T, r): T = a common period of sin(w_j t + p_j) for all w_j != 0 and
    r = T times the fastest frequency / 2 pi (cycles of the fastest term
    in T); None when the ratios w_j / w_1 are not rationals with
    denominator <= ``max_den`` (treated as incommensurate)."""
    w = [abs(float(x)) for x in freqs if x != 0]
    if not w:
        return None
    ref = w[0]
    fracs = []
    for x in w:
        r = Fraction(x / ref).limit_denominator(max_den)
        if abs(float(r) - x / ref) > rtol * (x / ref):
            return None
        fracs.append(r)
    D = math.lcm(*(f.denominator for f in fracs))
    ints = [f.numerator * (D // f.denominator) for f in fracs]
    g = math.gcd(*ints)
    omega0 = ref * g / D
    return 2 * math.pi / omega0, max(ints) // g


def _sup_sinusoid_norm(
    amp: np.ndarray,
    freq: np.ndarray,
    phase: np.ndarray,
    period: float,
    cycles: int,
    per_cycle: int = 512,
) -> float:
    """sup_t ||(amp_j sin(freq_j t + phase_j))_j|| over one common period:
    f = ||.||^2 sampled densely, then every sampled local maximum within
    the sampling error K h^2 / 8 of the best (K >= sup |f''|) refined by
    golden section."""

    def f(t):
        t = np.atleast_1d(t)
        return ((amp[None, :] * np.sin(freq[None, :] * t[:, None] + phase[None, :])) ** 2).sum(1)

    n = max(4096, per_cycle * cycles)
    t = np.linspace(0.0, period, n, endpoint=False)
    h = t[1] - t[0]
    y = f(t)
    K = float(2 * np.sum(amp**2 * freq**2))
    tol = K * h * h / 8 + 1e-15
    is_peak = (y >= np.roll(y, 1)) & (y >= np.roll(y, -1)) & (y >= y.max() - tol)
    peaks = np.flatnonzero(is_peak)
    peaks = peaks[np.argsort(y[peaks])[::-1][:50]]
    best = float(y.max())
    for i in peaks:
        ts = _golden_max(lambda s: float(f(s)[0]), t[i] - h, t[i] + h)
        best = max(best, float(f(ts)[0]))
    return math.sqrt(max(best, 0.0))


def leader_bounds(leader: LeaderConfig, max_cycles: int = 4000) -> dict:
    """Assumption 4 of the letter for q0_j(t) = A_j sin(w_j t + p_j) + o_j:
    phi02 >= ||x02(t)|| (x02 = qdot0, the leader's velocity) and
    varphi02 >= ||xdot02(t)|| (the leader's acceleration). Theorem 2 then
    asks k2 > varphi02 + kappa phi02.

    Velocity_j = A_j w_j sin(w_j t + p_j + pi/2), acceleration_j =
    A_j w_j^2 sin(w_j t + p_j + pi). When the frequencies are commensurate
    the sup over t is found by a dense search over one common period
    (method ``dense_search``); otherwise (or when the common period spans
    more than ``max_cycles`` cycles of the fastest joint) the upper bounds
    sqrt(sum (A_j w_j)^2) and sqrt(sum (A_j w_j^2)^2) are used (method
    ``upper_bound``). For the letter's leader (sin t, cos t) both are
    exactly 1 (the bounds would give sqrt 2).
    """
    A = np.array(leader.amplitude, dtype=float)
    w = np.array(leader.frequency, dtype=float)
    p = np.array(leader.phase, dtype=float)
    vel_amp, acc_amp = A * w, A * w**2
    phi_ub = float(np.linalg.norm(vel_amp))
    varphi_ub = float(np.linalg.norm(acc_amp))
    active = (A != 0) & (w != 0)
    out = {
        "holds": True,
        "phi02_upper_bound": phi_ub,
        "varphi02_upper_bound": varphi_ub,
        "phi02_is": "sup_t ||x02(t)||, the leader's velocity",
        "varphi02_is": "sup_t ||xdot02(t)||, the leader's acceleration",
        "common_period": None,
    }
    if not active.any():
        out.update(
            phi02=0.0,
            varphi02=0.0,
            method="static",
            note="The leader does not move: phi02 = varphi02 = 0.",
        )
        return plain(out)
    cp = _common_period(w[active])
    if cp is not None and cp[1] <= max_cycles:
        T, cycles = cp
        phi = _sup_sinusoid_norm(vel_amp[active], w[active], p[active] + math.pi / 2, T, cycles)
        varphi = _sup_sinusoid_norm(acc_amp[active], w[active], p[active] + math.pi, T, cycles)
        out.update(
            phi02=phi,
            varphi02=varphi,
            method="dense_search",
            common_period=T,
            note=f"sup over t by a dense search over the common period {_g(T)} s "
            f"(the plain bounds would give {_g(phi_ub)} and {_g(varphi_ub)}).",
        )
    else:
        why = "incommensurate frequencies" if cp is None else f"common period spans {cp[1]} cycles"
        out.update(
            phi02=phi_ub,
            varphi02=varphi_ub,
            method="upper_bound",
            note=f"{why}: upper bounds sqrt(sum (A_j w_j)^2) and sqrt(sum (A_j w_j^2)^2) used.",
        )
    return plain(out)


# ------------------------------------------------------------- Theorem 2


def theorem2_bounds(
    lambda_min_R: float | None,
    norm_WH: float | None,
    sigma: float,
    phi02: float,
    varphi02: float,
    kappa: float,
    k1: float,
    k2: float,
) -> dict:
    """Theorem 2's gain conditions: k1 > (2 sigma + ||WH||^2) / lambda_min(R)
    and k2 > varphi02 + kappa phi02 (sigma = max_i sigma_i). When R is not
    positive definite (Lemma 1 failing) no k1 satisfies the first; its
    bound is then None and ``holds`` False."""
    if lambda_min_R is None or norm_WH is None or lambda_min_R <= 0:
        b1 = None
        k1_row = {
            "bound": None,
            "value": k1,
            "margin": None,
            "holds": False,
            "note": "lambda_min(R) <= 0 or undefined: the bound has no meaning.",
        }
    else:
        b1 = (2 * sigma + norm_WH**2) / lambda_min_R
        k1_row = {"bound": b1, "value": k1, "margin": k1 - b1, "holds": k1 > b1}
    k1_row["formula"] = "(2 sigma + ||WH||^2) / lambda_min(R)"
    b2 = varphi02 + kappa * phi02
    k2_row = {
        "bound": b2,
        "value": k2,
        "margin": k2 - b2,
        "holds": k2 > b2,
        "formula": "varphi02 + kappa phi02",
    }
    return plain(
        {
            "sigma": sigma,
            "kappa": kappa,
            "k1": k1_row,
            "k2": k2_row,
            "holds": bool(k1_row["holds"] and k2_row["holds"]),
            "note": "Sufficient, not necessary: a run may reach consensus with gains below the "
            "bounds. Theorem 2 also assumes Assumptions 1, 2 and 4.",
        }
    )


# ---------------------------------------------------- trigger, Theorem 3


def trigger_parameters_report(scenario: Scenario) -> dict:
    """The ranges of eq. (10) and Theorem 2: 0 < sigma_i < 1, a_i > 0,
    0 < c_i < 1 (and kappa > 0). ``c = 0`` (constant threshold) is allowed
    by the scenario as a study variant but lies outside the letter."""
    trg, ctl = scenario.trigger, scenario.controller
    rows = {
        "sigma": {"value": trg.sigma, "range": "0 < sigma < 1", "holds": 0 < trg.sigma < 1},
        "a": {"value": trg.a, "range": "a > 0", "holds": trg.a > 0},
        "c": {"value": trg.c, "range": "0 < c < 1", "holds": 0 < trg.c < 1},
        "kappa": {"value": ctl.kappa, "range": "kappa > 0", "holds": ctl.kappa > 0},
    }
    if trg.c == 0:
        rows["c"]["note"] = (
            "c = 0 gives the constant threshold a: a study variant, outside the letter's 0 < c < 1."
        )
    return plain({**rows, "holds": all(r["holds"] for r in rows.values())})


def departures_from_letter(scenario: Scenario) -> list[str]:
    """Settings of the scenario that change the letter's scheme itself."""
    out = []
    trg, ctl = scenario.trigger, scenario.controller
    if trg.min_interval > 0:
        out.append(
            f"trigger.min_interval = {_g(trg.min_interval)} s: time regularization (no "
            "event sooner than that after the previous one), not in the letter."
        )
    if trg.mode == "periodic":
        out.append(
            f"trigger.mode = periodic: h_i checked every {_g(trg.period)} s, not continuously."
        )
    elif trg.mode == "continuous":
        out.append("trigger.mode = continuous: no holding (continuous-communication baseline).")
    if ctl.switching == "saturation":
        out.append(
            f"controller.switching = saturation: sat(s / {_g(ctl.boundary_layer)}) in "
            "place of sign(s)."
        )
    if trg.c == 0:
        out.append("trigger.c = 0: constant threshold, outside 0 < c < 1.")
    if scenario.observer.period > 0:
        out.append(
            f"observer.period = {_g(scenario.observer.period)} s: the HODO is sampled "
            "(forward Euler), not continuous."
        )
    return out


def theorem3_report(scenario: Scenario) -> dict:
    """Theorem 3 before a run: its hypothesis, and whether the usual argument
    for it applies.

    The letter states Theorem 3 under Assumption 3 alone (M-hat, C-hat,
    G-hat differentiable and locally Lipschitz) and prints no proof. For
    rigid-body arms (the planar arms of rods, any MultibodyPlant of revolute
    joints) M-hat, C-hat, G-hat are smooth in q (C-hat linear in qdot), so
    the hypothesis holds and the letter claims no Zeno behaviour.

    The usual argument for such a claim needs every e_i of eq. (9) to start
    from 0 at t_k and grow continuously, so that h_i needs a positive time
    to climb from -a e^{-c t_k} (or below) to 0. With ``sign`` switching
    e_i3 = M(t_k) sign(s_i(t_k)) - M(t) sign(s_i(t)) jumps by about twice a
    column of M-hat when a component of s_i changes sign, h_i can jump above
    0 at once, and that argument does not apply: a run tests the claim (the
    letter's scenario as written stops by Zeno detection). With
    ``saturation`` the switching term is Lipschitz in s and the argument
    applies (but the control is no longer the letter's eq. (11)).
    """
    ctl, trg = scenario.controller, scenario.trigger
    sign = ctl.switching == "sign"
    notes = [
        "Its hypothesis, Assumption 3, holds, so the letter claims no Zeno behaviour here; "
        "the letter prints no proof."
    ]
    if sign:
        notes.append(
            "switching = sign: e_i3 jumps whenever a component of s_i changes sign, so the "
            "usual argument (e_i starts from 0 after each event and grows continuously, so "
            "h_i needs a positive time to reach 0) does not apply; a run tests the claim."
        )
    else:
        notes.append(
            f"switching = saturation (boundary layer {_g(ctl.boundary_layer)}): sat(s/eps) is "
            "Lipschitz, e_i is continuous and starts from 0 after each event, so the usual "
            "argument applies (it bounds inter-event times away from 0, not by a useful "
            "amount). The law is no longer the letter's (11); Theorem 2 then gives at best "
            "practical consensus (s_i ultimately in an O(eps) layer)."
        )
    if trg.min_interval > 0:
        notes.append(
            f"min_interval = {_g(trg.min_interval)} s enforces inter-event times >= "
            "that floor by construction (time regularization)."
        )
    if trg.mode == "periodic":
        notes.append(
            f"mode = periodic: events only at multiples of {_g(trg.period)} s; Zeno "
            "behaviour is excluded by construction."
        )
    elif trg.mode == "continuous":
        notes.append("mode = continuous: no events (baseline); Theorem 3 does not apply.")
    return {
        "assumption3": {
            "holds": True,
            "note": "M-hat, C-hat, G-hat of a rigid-body arm are smooth in q (trigonometric "
            "polynomials for the planar arms of rods; C-hat linear in qdot), hence "
            "differentiable and locally Lipschitz.",
        },
        "hypothesis_holds": True,
        "proof_in_letter": False,
        "usual_argument_applies": not sign,
        "switching": ctl.switching,
        "trigger_mode": trg.mode,
        "min_interval": float(trg.min_interval),
        "note": " ".join(notes),
        "measured": None,
    }


# ------------------------------------------------------------ the report


def _scenario_section(scenario: Scenario, arm_factory=None) -> dict:
    robot = None if arm_factory is None else callable_name(arm_factory)
    return {
        "num_followers": scenario.num_followers,
        "num_joints": scenario.num_joints,
        "graph_is_our_default": scenario.graph == GraphConfig(),
        "arms_are_our_default": arm_factory is None and _arms_are_our_default(scenario),
        "arm_factory": robot,
        "disturbances_are_letter": [f.disturbance for f in scenario.followers]
        == LETTER_DISTURBANCES,
        "choices_note": choices_text(scenario, robot),
    }


def theory_report(scenario: Scenario, arm_factory: arms.ArmFactory | None = None) -> dict:
    """The whole theory report of the letter's conditions for ``scenario``
    (see the module docstring; ``arm_factory`` as for
    :func:`drake_el.builder.build_diagram`): a JSON-serialisable dict with the sections
    ``scenario``, ``assumption1``, ``lemma1``, ``property2``,
    ``assumption2``, ``theorem1``, ``assumption4``, ``theorem2``,
    ``trigger_parameters``, ``theorem3`` (``measured`` None until
    :func:`add_run_measurements`) and ``departures``. Raises ScenarioError
    for a scenario :func:`drake_el.scenario.validate` refuses (the report
    would describe a system drake_el does not build)."""
    validate(scenario)
    adj, pin = scenario.graph.adjacency, scenario.graph.pinning
    lem = lemma1_report(adj, pin)
    a4 = leader_bounds(scenario.leader)
    ctl = scenario.controller
    report = {
        "scenario": _scenario_section(scenario, arm_factory),
        "assumption1": assumption1(adj, pin),
        "lemma1": lem,
        "property2": property2_report(scenario, lem["norm_WH"], arm_factory),
        "assumption2": assumption2_report(scenario, arm_factory),
        "theorem1": theorem1_report(scenario),
        "assumption4": a4,
        "theorem2": theorem2_bounds(
            lem["lambda_min_R"],
            lem["norm_WH"],
            float(scenario.trigger.sigma),
            a4["phi02"],
            a4["varphi02"],
            float(ctl.kappa),
            float(ctl.k1),
            float(ctl.k2),
        ),
        "trigger_parameters": trigger_parameters_report(scenario),
        "theorem3": theorem3_report(scenario),
        "departures": departures_from_letter(scenario),
    }
    return plain(report)


def add_run_measurements(
    report: dict,
    min_inter_event_times: Sequence[float | None],
    events_per_follower: Sequence[int],
    t_final: float,
    stop: tuple[str, str] | None = None,
) -> dict:
    """A copy of ``report`` whose ``theorem3["measured"]`` holds, per
    follower, the smallest inter-event time (None: fewer than two events)
    and the number of events of a run that ended at ``t_final``, and a
    verdict. The run is Zeno-free in its own sense iff every measured
    minimum is > 0. A positive minimum over a finite run cannot prove the
    absence of Zeno behaviour (Theorem 3's claim), and any
    ``trigger.min_interval`` > 0 enforces a floor by construction.
    ``stop`` = (stop_kind, reason) of a run that stopped early: a run stopped
    by Zeno detection is not Zeno-free, whatever its recorded intervals."""
    mins, events = list(min_inter_event_times), list(events_per_follower)
    if len(mins) != len(events):
        raise ValueError(
            f"add_run_measurements: {len(mins)} minimum intervals but {len(events)} event counts"
        )
    N = report.get("scenario", {}).get("num_followers")
    if N is not None and len(mins) != N:
        raise ValueError(f"add_run_measurements: expected {N} followers, got {len(mins)}")
    out = copy.deepcopy(report)
    t3 = out.setdefault("theorem3", {})
    floor = float(t3.get("min_interval") or 0.0)
    rows, zero, at_floor = [], [], []
    for i, (dt, k) in enumerate(zip(mins, events), start=1):
        dt = None if dt is None else float(dt)
        rows.append(
            {
                "follower": i,
                "min_inter_event_time": dt,
                "events": int(k),
                "events_per_second": int(k) / t_final if t_final > 0 else None,
            }
        )
        if dt is not None and dt <= 0:
            zero.append(i)
        if dt is not None and floor > 0 and 0 < dt <= floor * (1 + 1e-6) + 1e-12:
            at_floor.append(i)
    measured_mins = [
        r["min_inter_event_time"] for r in rows if r["min_inter_event_time"] is not None
    ]
    smallest = min(measured_mins, default=None)
    zeno_free = not zero
    stop_kind, stop_reason = stop if stop is not None else ("finished", "")
    if stop_kind == "zeno":
        zeno_free = False
        verdict = f"Not Zeno-free in this run: it stopped by {stop_reason}."
    elif zeno_free and smallest is None:
        zeno_free = None
        verdict = "No follower had two events: no inter-event time to judge."
    elif zeno_free:
        verdict = (
            "Zeno-free in this run's sense: every follower's smallest inter-event time is "
            f"positive (smallest {_g(smallest)} s over {_g(t_final)} s)."
        )
    else:
        verdict = (
            f"Not Zeno-free in this run: follower(s) {_names(zero)} had a zero inter-event time."
        )
    if any(r["min_inter_event_time"] is None for r in rows):
        few = [r["follower"] for r in rows if r["min_inter_event_time"] is None]
        verdict += f" Follower(s) {_names(few)} had fewer than two events (no interval)."
    verdict += " A positive minimum over a finite run cannot prove the absence of Zeno behaviour."
    if floor > 0:
        verdict += (
            f" trigger.min_interval = {_g(floor)} s enforces inter-event times >= "
            "that floor by construction"
        )
        verdict += (
            f"; follower(s) {_names(at_floor)} reached it (their trigger asked to fire sooner)."
            if at_floor
            else "."
        )
    if stop_kind not in ("finished", "zeno"):
        verdict += f" The run stopped early ({stop_kind}): the measures cover [0, {_g(t_final)}] s."
    t3["measured"] = plain(
        {
            "t_final": float(t_final),
            "stop_kind": stop_kind,
            "followers": rows,
            "smallest_inter_event_time": smallest,
            "zeno_free_in_run": zeno_free,
            "at_regularization_floor": at_floor,
            "verdict": verdict,
        }
    )
    return out


def failed_conditions(report: dict) -> list[str]:
    """One short line per sufficient condition of the letter that fails in
    ``report`` (empty when all hold)."""
    out = []
    a1 = report.get("assumption1", {})
    if a1 and not a1.get("holds", True):
        out.append(
            "Assumption 1: the leader cannot reach follower(s) "
            f"{_names(a1['unreachable_followers'])}"
        )
    lem = report.get("lemma1", {})
    if lem:
        if not lem.get("H_nonsingular", True):
            out.append("Lemma 1: H = L + B is singular")
        elif "ill-conditioned" in lem.get("note", ""):
            out.append(lem["note"].split("; ")[0])
        elif not lem.get("W_positive_definite", True):
            out.append("Lemma 1: W is not positive definite")
        elif not lem.get("R_positive_definite", True):
            out.append(
                "Lemma 1: R = WH + H^T W is not positive definite "
                f"(lambda_min(R) = {_g(lem['lambda_min_R'])})"
            )
    a2 = report.get("assumption2", {})
    if a2 and not a2.get("external_holds", True):
        out.append(
            f"Assumption 2: d^m tau*_i/dt^m (m = {a2['order_m']}) is a persistent "
            f"sinusoid, not in L2, for follower(s) {_names(a2['failing_followers'])}"
        )
    only_model = [
        i for i in a2.get("model_error_failing_followers", []) if i not in a2["failing_followers"]
    ]
    if only_model:
        out.append(
            f"Assumption 2: the model error (actual != nominal) of follower(s) "
            f"{_names(only_model)} is persistent along the moving leader: its m-th derivative "
            "is not in L2"
        )
    t1 = report.get("theorem1", {})
    for s in t1.get("gain_sets", []):
        if not s["hurwitz"]:
            out.append(
                f"Theorem 1: A_i is not Hurwitz (max Re eigenvalue "
                f"{_g(max(e[0] for e in s['eigenvalues']))}) for follower(s) "
                f"{_names(s.get('followers', []))}"
            )
    t2 = report.get("theorem2", {})
    if t2:
        k1 = t2["k1"]
        if not k1["holds"]:
            if k1["bound"] is None:
                out.append(
                    "Theorem 2: no k1 satisfies k1 > (2 sigma + ||WH||^2)/lambda_min(R) "
                    "since lambda_min(R) <= 0"
                )
            else:
                out.append(
                    f"Theorem 2: k1 = {_g(k1['value'])} <= {_g(k1['bound'])} = "
                    "(2 sigma + ||WH||^2)/lambda_min(R)"
                )
        k2 = t2["k2"]
        if not k2["holds"]:
            out.append(
                f"Theorem 2: k2 = {_g(k2['value'])} <= {_g(k2['bound'])} = varphi02 + kappa phi02"
            )
    tp = report.get("trigger_parameters", {})
    for name in ("sigma", "a", "c", "kappa"):
        row = tp.get(name)
        if row and not row["holds"]:
            out.append(f"Trigger parameters: {name} = {_g(row['value'])} is outside {row['range']}")
    # Theorem 3 is not listed: its one hypothesis (Assumption 3) holds; what
    # a run shows about its claim is in theorem3["measured"].
    return out


def format_report(report: dict) -> str:
    """The whole report in words, a few lines per section, numbers with 4
    significant digits."""
    L: list[str] = ["Theory report of the letter's conditions (drake-el check)"]
    sc = report.get("scenario", {})
    if sc:
        L.append(
            f"  {_plural(sc['num_followers'], 'follower')}, {_plural(sc['num_joints'], 'joint')}; "
            "graph: "
            + (
                "our default reading of Fig. 2"
                if sc["graph_is_our_default"]
                else "from the scenario"
            )
            + "; arms: "
            + (
                "our default choice"
                if sc["arms_are_our_default"]
                else "from the scenario"
                if not sc.get("arm_factory")
                else f"built by {sc['arm_factory']}"
            )
            + "."
        )
        L.append("  " + sc["choices_note"])

    a1 = report["assumption1"]
    L += [
        "",
        "Assumption 1 (directed spanning tree rooted at the leader): "
        + (
            "holds."
            if a1["holds"]
            else f"FAILS: the leader cannot reach follower(s) {_names(a1['unreachable_followers'])}."
        ),
    ]

    lem = report["lemma1"]
    L.append("")
    if lem["H_nonsingular"] and lem["T"] is not None:
        L.append(
            f"Lemma 1: H = L + B nonsingular; T = H^-1 1 = {_g(lem['T'])}; "
            f"W = diag{_g(lem['W_diagonal'])}."
        )
        L.append(
            f"  lambda_min(R) = {_g(lem['lambda_min_R'])} (R "
            + ("positive definite" if lem["R_positive_definite"] else "NOT positive definite")
            + f"), ||WH|| = {_g(lem['norm_WH'])}."
        )
        if not lem["R_positive_definite"]:
            L.append("  " + lem["note"])
    else:
        L.append(f"Lemma 1: {lem['note']}")

    p2 = report["property2"]
    L += ["", "Property 2 (nominal models):"]
    for r in p2["followers"]:
        if r["k_m_agree"] is None:  # no closed form: the plant search alone
            L.append(
                f"  follower {r['follower']}: k_m in [{_g(r['k_m_lower'])}, "
                f"{_g(r['k_m_upper'])}] ({r['k_m_source']}), k_c = {_g(r['k_c'])}, "
                f"k_g = {_g(r['k_g'])} (plant search, estimates)."
            )
            continue
        L.append(
            f"  follower {r['follower']}: k_m in [{_g(r['k_m_lower'])}, "
            f"{_g(r['k_m_upper'])}] (closed form; plant search differs by "
            f"{_g(r['k_m_search_difference'], 2)}), k_c = {_g(r['k_c'])} "
            f"(closed form {_g(r['k_c_closed_form'])}), k_g = {_g(r['k_g'])} "
            f"(closed form {_g(r['k_g_closed_form'])})"
            + (
                ""
                if r["k_m_agree"] and r["k_c_agree"] and r["k_g_agree"]
                else " -- search and closed form DISAGREE"
            )
            + "."
        )
    L.append(
        f"  Used by eq. (10): k_m-lower = {_g(p2['k_m_lower'])}, trigger gain ||WH||/k_m = "
        f"{_g(p2['trigger_gain'])}."
    )

    a2 = report.get("assumption2")
    if a2:
        L += [
            "",
            f"Assumption 2 (d^m tau_i/dt^m in L2, m = {a2['order_m']}): "
            + (
                "holds for the external disturbances."
                if a2["external_holds"]
                else f"FAILS for the external disturbances of follower(s) "
                f"{_names(a2['failing_followers'])} (persistent sinusoids)."
            ),
        ]
        if a2["model_error_failing_followers"]:
            L.append(
                f"  Follower(s) {_names(a2['model_error_failing_followers'])} carry a model "
                "error (actual != nominal), persistent along the moving leader: FAILS for the "
                "lumped tau_i too."
            )
        elif a2["model_error_followers"]:
            L.append(
                f"  Follower(s) {_names(a2['model_error_followers'])} carry a model error "
                "(actual != nominal); the leader does not move, so it need not persist."
            )
        if not a2["holds"]:
            L.append(
                "  So Theorem 1's 'observer error -> 0' is not guaranteed; expect a small, "
                "not vanishing, error."
            )

    L.append("")
    for s in report["theorem1"]["gain_sets"]:
        eig = ", ".join(
            _g(re) if abs(im) < 1e-12 else f"{_g(re)}{im:+.4g}j" for re, im in s["eigenvalues"]
        )
        flat = [
            K[0][0]
            if all(
                K[i][j] == (K[0][0] if i == j else 0) for i in range(len(K)) for j in range(len(K))
            )
            else K
            for K in s["gains"]
        ]
        L.append(
            f"Theorem 1 (HODO of order {s['order_m']}, gains {_g(flat)} x I): A_i "
            + ("is Hurwitz" if s["hurwitz"] else "is NOT Hurwitz")
            + f"; eigenvalues {eig}."
        )
        if s["hurwitz"]:
            L.append(
                f"  Q = I: lambda_max(P) = {_g(s['lambda_max_P'])}, lambda_min(Q) - "
                f"lambda_max(P)^2 = {_g(s['condition_value_Q_identity'])} ("
                + ("holds" if s["holds_for_Q_identity"] else "fails")
                + ")."
            )
            L.append(
                f"  Q = alpha I: holds iff alpha < {_g(s['alpha_max'])}; the condition is "
                "scale-dependent and can always be met by scaling Q down, so it adds "
                "nothing beyond A_i Hurwitz."
            )
            if s.get("zoh_spectral_radius") is not None:
                L.append(
                    f"  Ours, the {_g(s['zoh_period'])} s zero-order hold (forward Euler): "
                    f"spectral radius of I + T A_i = {s['zoh_spectral_radius']:.6g} (< 1: stable)."
                )
        else:
            L.append("  " + s["note"])

    a4 = report["assumption4"]
    L += [
        "",
        f"Assumption 4 (leader): phi02 = sup ||x02|| (velocity) = {_g(a4['phi02'])}, "
        f"varphi02 = sup ||xdot02|| (acceleration) = {_g(a4['varphi02'])}; {a4['method']}: "
        f"{a4['note']}",
    ]

    t2 = report["theorem2"]
    L += [
        "",
        f"Theorem 2 (sigma = {_g(t2['sigma'])}, kappa = {_g(t2['kappa'])}; sufficient, "
        "not necessary):",
    ]
    for name in ("k1", "k2"):
        r = t2[name]
        if r["bound"] is None:
            L.append(
                f"  {name} = {_g(r['value'])}: bound {r['formula']} undefined "
                "(lambda_min(R) <= 0): FAILS."
            )
        else:
            L.append(
                f"  {name} = {_g(r['value'])} vs {r['formula']} = {_g(r['bound'])}: "
                + ("holds" if r["holds"] else "FAILS")
                + f" (margin {_g(r['margin'])})."
            )

    tp = report["trigger_parameters"]
    parts = [
        f"{k} = {_g(tp[k]['value'])} "
        + ("(ok)" if tp[k]["holds"] else f"(outside {tp[k]['range']})")
        for k in ("sigma", "a", "c", "kappa")
    ]
    L += ["", "Trigger parameters of eq. (10): " + ", ".join(parts) + "."]
    if "note" in tp.get("c", {}):
        L.append("  " + tp["c"]["note"])

    t3 = report["theorem3"]
    L += [
        "",
        "Theorem 3 (no Zeno behaviour): Assumption 3 "
        + ("holds" if t3["assumption3"]["holds"] else "fails")
        + "; the usual argument "
        + ("applies" if t3["usual_argument_applies"] else "does NOT apply (sign switching)")
        + ".",
    ]
    L.append("  " + t3["note"])
    m = t3.get("measured")
    if m:
        per = "; ".join(
            f"follower {r['follower']}: {r['events']} events, min {_g(r['min_inter_event_time'])} s"
            for r in m["followers"]
        )
        L.append(f"  Measured over {_g(m['t_final'])} s: {per}.")
        L.append("  " + m["verdict"])
    else:
        L.append("  Measured: not yet (no run).")

    dep = report.get("departures", [])
    if dep:
        L += ["", "Departures from the letter in this scenario:"] + [f"  - {d}" for d in dep]

    failed = failed_conditions(report)
    L += [
        "",
        "Sufficient conditions that fail:"
        if failed
        else "All sufficient conditions that can be judged hold.",
    ]
    L += [f"  - {f}" for f in failed]
    return "\n".join(L)
