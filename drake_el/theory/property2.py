"""Property 2 of the letter (k_m-lower, k_m-upper, k_c, k_g of the nominal
models): the two-link closed forms, the searches on any nominal model, and
the report entries that hold one against the other.

It sits in theory/, not beside arms.py: arms.py keeps what the systems
need at run time (k_m by :func:`drake_el.arms.mass_bounds` for eq. (10));
the closed forms of k_c and k_g and the searches exist only to be held
against each other in the report, so they live with the report's other
conditions. Plain NumPy math (pydrake only through the plants arms.py
builds)."""

import copy
import math
from collections.abc import Callable

import numpy as np

from drake_el import arms
from drake_el.files import plain
from drake_el.names import cache_for_planar_arms
from drake_el.robot_files import robot_description
from drake_el.scenario import (
    ArmParameters,
    Scenario,
    validate_arm,
)
from drake_el.theory.common import golden_max

AGREEMENT_RTOL = 1e-6


def _agree(a: float, b: float, rtol: float = AGREEMENT_RTOL) -> bool:
    return bool(abs(a - b) <= rtol * max(1.0, abs(a), abs(b)))


def two_link_mass_bounds_exact(params: ArmParameters) -> tuple[float, float]:
    """Property 2's k_m-lower and k_m-upper for the two-link arm, exactly.

    M-hat(q) = M0 + cos(q2) M1 is affine in c = cos q2 in [-1, 1].
    lambda_min of an affine symmetric matrix function is concave in c (a
    minimum of linear functions x^T M(c) x) and lambda_max is convex, so
    both extremes over the segment sit at an end point c = +-1. (They are
    not monotone in c: for the nominal arm lambda_min is 0.264 at c = -1,
    0.325 at c = -0.5, 0.255 at c = 0 and 0.0663 at c = 1.)

    Args:
        params: The arm's parameters (two links).

    Returns:
        (k_m-lower, k_m-upper).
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

    Args:
        params: The arm's parameters (two links).

    Returns:
        k_g.
    """
    k = arms.TwoLinkConstants.from_parameters(params)
    return float(k.g * math.hypot(k.t4 + k.t5, k.t5))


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
        xs = golden_max(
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

    Args:
        params: The arm's parameters (two links).

    Returns:
        (k_c of the matrix, k_c of the vector).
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

    Args:
        coriolis: ``coriolis(q, v) = C(q, v) v``.
        q: The configuration.
        n: The number of joints.

    Returns:
        Gamma, shape (n, n, n).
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

    Args:
        model: A nominal model (``model.coriolis(q, v)``).
        num_joints: Its number of joints.
        samples: Random configurations searched (besides the grid).
        seed: The random generator's seed.

    Returns:
        ``{"k_c", "k_c_vector", "q_at_max"}``.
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
    nominal model (random + grid candidates, coordinate refinement).

    Args:
        model: A nominal model (``model.gravity(q)``).
        num_joints: Its number of joints.
        samples: Random configurations searched (besides the grid).
        seed: The random generator's seed.

    Returns:
        ``{"k_g", "q_at_max"}``.
    """
    rng = np.random.default_rng(seed)
    cands = _q_candidates(num_joints, samples, rng)
    kg, q = arms.maximize_over_q(lambda q: float(np.linalg.norm(model.gravity(q))), cands)
    return {"k_g": kg, "q_at_max": q.tolist()}


def _property2(masses: tuple, lengths: tuple, gravity: float, robot, arm_factory, key: str) -> dict:
    params = arms.arm_from_key((masses, lengths, gravity, robot))
    lo, hi = arms.mass_bounds(params, arm_factory, key)  # what eq. (10) uses
    return _property2_searches(masses, lengths, gravity, robot, lo, hi, arm_factory)


@cache_for_planar_arms(maxsize=32)
def _property2_searches(
    masses: tuple, lengths: tuple, gravity: float, robot, lo: float, hi: float, arm_factory
) -> dict:
    # A model file's key (robot) holds the file's hash: an edited file is
    # searched anew.
    params = arms.arm_from_key((masses, lengths, gravity, robot))
    model = arms.PlantNominalModel(arms.make_arm(params, arm_factory))
    n = model.num_joints
    source = arms.mass_bounds_source(params, arm_factory)
    # The plant search: held against the closed form where there is one;
    # otherwise it is what mass_bounds gave (not searched twice).
    lo_s, hi_s = arms.mass_matrix_bounds(model, n) if source == arms.CLOSED_FORM else (lo, hi)
    kc = coriolis_bounds(model, n)
    kg = gravity_bound(model, n)
    row = {
        "nominal": {"masses": list(masses), "lengths": list(lengths), "gravity": gravity}
        if robot is None
        else {"gravity": gravity, "robot": robot_description(params.robot)},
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
    k_m comes from).

    Args:
        params: The nominal arm's parameters.
        arm_factory: A user's arm factory, or None for the planar arms.
        key: The parameters' name in error messages.

    Returns:
        A JSON-serialisable dict of the constants, their sources and
        agreements.

    Raises:
        ScenarioError: ``params`` is refused.
    """
    validate_arm(params, key)
    return copy.deepcopy(_property2(*arms.params_key(params), arm_factory, key))


def property2_report(
    scenario: Scenario, norm_WH: float | None, arm_factory: arms.ArmFactory | None = None
) -> dict:
    """Property 2 for every follower's nominal model, the overall constants
    (k_m-lower = min over followers, as used by eq. (10)) and the trigger
    gain ||WH|| / k_m-lower of eq. (10).

    Args:
        scenario: The scenario (validated).
        norm_WH: ||WH|| of Lemma 1, or None where it is undefined.
        arm_factory: A user's arm factory (as for
            :func:`drake_el.builder.build_diagram`), or None for the planar arms.

    Returns:
        A JSON-serialisable dict: per-follower ``followers``, ``k_m_lower``,
        ``k_m_upper``, ``k_c``, ``k_g``, ``all_agree`` (None without a closed
        form), ``trigger_gain`` (None without ``norm_WH``) and a ``note``.
    """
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
