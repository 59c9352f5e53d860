"""Theorems 1-3 of the letter: Theorem 1 (A_i Hurwitz and
lambda_min(Q) - lambda_max(P)^2 > 0), the leader's bounds of Assumption 4
that Theorem 2 uses, Theorem 2 (k1 > (2 sigma + ||WH||^2) / lambda_min(R),
k2 > varphi02 + kappa phi02), the trigger's parameter ranges of eq. (10)
and Theorem 3's hypothesis (Assumption 3) and whether the usual argument
for it applies. Plain NumPy math; pydrake only inside :func:`lyapunov_P`."""

import math
from collections.abc import Sequence
from fractions import Fraction

import numpy as np

from drake_el import observer_laws
from drake_el.files import plain
from drake_el.scenario import (
    LeaderConfig,
    Scenario,
    observer_gains,
)
from drake_el.scenario_types import TriggerMode, event_keys
from drake_el.text import number
from drake_el.theory.common import golden_max


def lyapunov_P(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """P solving P A + A^T P = -Q (Theorem 1), via Drake's
    RealContinuousLyapunovEquation (A^T X + X A + Q = 0).

    Args:
        A: A Hurwitz matrix.
        Q: A symmetric positive definite matrix.

    Returns:
        P, symmetric.
    """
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

    Args:
        gains: K_1..K_m, each n x n.

    Returns:
        A JSON-serialisable dict: ``order_m``, ``gains``, ``A``,
        ``eigenvalues``, ``hurwitz``, ``P``, ``lambda_max_P``,
        ``condition_value_Q_identity``, ``holds_for_Q_identity``,
        ``alpha_max``, ``alpha_best`` and a ``note``.
    """
    gains = [np.atleast_2d(np.asarray(K, dtype=float)) for K in gains]
    A = observer_laws.observer_error_matrix(gains)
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
            f"A_i is Hurwitz. With Q = I, lambda_max(P) = {number(lmax)} and "
            f"lambda_min(Q) - lambda_max(P)^2 = {number(1 - lmax**2)}"
            + (" > 0." if lmax**2 < 1 else " <= 0: fails for Q = I.")
            + f" With Q = alpha I, P = alpha P1, the condition holds iff alpha < "
            f"1/lambda_max(P1)^2 = {number(1 / lmax**2)}. The condition is not scale-invariant: "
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
    ``scenario.observer``'s gains, so there is one set).

    Args:
        scenario: The scenario (validated).

    Returns:
        ``gain_sets`` (each as :func:`theorem1_gain_set`, with ``followers``
        and the zero-order hold's spectral radius), ``hurwitz``,
        ``can_be_met`` and a ``note``.
    """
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
            zoh_spectral_radius=observer_laws.observer_step_spectral_radius(gains, period)
            if zoh
            else None,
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
        ts = golden_max(lambda s: float(f(s)[0]), t[i] - h, t[i] + h)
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

    Args:
        leader: The leader's sinusoids.
        max_cycles: The longest common period searched, in cycles of the
            fastest joint.

    Returns:
        A JSON-serialisable dict: ``phi02``, ``varphi02``, ``method``, the
        plain upper bounds, ``common_period`` and a ``note``.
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
            note=f"sup over t by a dense search over the common period {number(T)} s "
            f"(the plain bounds would give {number(phi_ub)} and {number(varphi_ub)}).",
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
    bound is then None and ``holds`` False.

    Args:
        lambda_min_R: lambda_min(R) of Lemma 1, or None.
        norm_WH: ||WH|| of Lemma 1, or None.
        sigma: max_i sigma_i of eq. (10).
        phi02: The leader's velocity bound (Assumption 4).
        varphi02: The leader's acceleration bound (Assumption 4).
        kappa: The surface's slope.
        k1: The controller's k1.
        k2: The controller's k2.

    Returns:
        A JSON-serialisable dict: ``k1`` and ``k2`` rows (``bound``,
        ``value``, ``margin``, ``holds``, ``formula``), ``holds`` and a ``note``.
    """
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
    by the scenario as a study variant but lies outside the letter.

    Args:
        scenario: The scenario (validated).

    Returns:
        Rows ``sigma``, ``a``, ``c``, ``kappa`` (``value``, ``range``,
        ``holds``) and ``holds``.
    """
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
    report = {**rows, "holds": all(r["holds"] for r in rows.values())}
    if trg.mode is TriggerMode.DYNAMIC:
        report["dynamic"] = dynamic_rule_report(scenario)
        report["holds"] = report["holds"] and report["dynamic"]["holds"]
    return plain(report)


def dynamic_rule_report(scenario: Scenario) -> dict:
    """The conditions the dynamic rule (trigger.mode: dynamic; Girard, IEEE
    TAC 2015) needs beyond the static one: lambda_i > 0, theta_i > 0,
    eta0_i >= 0 for every follower, and whether eta_i >= 0 is guaranteed
    (w_i = theta_i h_i - eta_i monitored continuously: min_interval 0).

    Args:
        scenario: The scenario (validated, trigger.mode dynamic).

    Returns:
        Rows ``rate``, ``theta``, ``eta0`` (``value``: the list given,
        ``range``, ``holds``), ``eta_nonnegative_guaranteed``, ``holds`` and
        ``note``.
    """
    trg = scenario.trigger
    rows = {
        "rate": {"value": list(trg.rate), "range": "lambda_i > 0", "holds": min(trg.rate) > 0},
        "theta": {"value": list(trg.theta), "range": "theta_i > 0", "holds": min(trg.theta) > 0},
        "eta0": {"value": list(trg.eta0), "range": "eta0_i >= 0", "holds": min(trg.eta0) >= 0},
    }
    continuous = trg.min_interval == 0
    note = (
        "d/dt eta_i = -lambda_i eta_i - h_i, event when theta_i h_i >= eta_i. While "
        "theta_i h_i < eta_i, d/dt eta_i > -(lambda_i + 1/theta_i) eta_i, so eta_i >= 0 "
        "and the dynamic event implies the static one: from the same state each "
        "inter-event time is no shorter than the static rule's (Girard), and a lower bound "
        "of the static rule's inter-event times carries over; theta_i -> infinity gives the "
        "static rule back. "
        + (
            "min_interval = 0: w_i is monitored continuously and eta_i >= 0 holds "
            "(to the witness isolation accuracy)."
            if continuous
            else f"min_interval = {number(trg.min_interval)} s: in the blackout w_i may pass 0 "
            "unseen, and eta_i may then dip below 0 until the next event."
        )
    )
    return plain(
        {
            **rows,
            "eta_nonnegative_guaranteed": continuous,
            "holds": all(r["holds"] for r in rows.values()),
            "note": note,
        }
    )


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

    Args:
        scenario: The scenario (validated).

    Returns:
        ``assumption3``, ``hypothesis_holds``, ``usual_argument_applies``,
        the switching, trigger mode and min_interval, a ``note`` and
        ``measured`` (None: see :func:`add_run_measurements`).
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
            f"switching = saturation (boundary layer {number(ctl.boundary_layer)}): sat(s/eps) is "
            "Lipschitz, e_i is continuous and starts from 0 after each event, so the usual "
            "argument applies (it bounds inter-event times away from 0, not by a useful "
            "amount). The law is no longer the letter's (11); Theorem 2 then gives at best "
            "practical consensus (s_i ultimately in an O(eps) layer)."
        )
    if event_keys(trg).min_interval > 0:
        notes.append(
            f"min_interval = {number(event_keys(trg).min_interval)} s enforces inter-event times >= "
            "that floor by construction (time regularization)."
        )
    if trg.mode is TriggerMode.PERIODIC:
        notes.append(
            f"mode = periodic: events only at multiples of {number(trg.period)} s; Zeno "
            "behaviour is excluded by construction."
        )
    elif trg.mode is TriggerMode.CONTINUOUS:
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
        "trigger_mode": trg.mode.value,
        "min_interval": float(event_keys(trg).min_interval),
        "note": " ".join(notes),
        "measured": None,
    }
