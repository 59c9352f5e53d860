"""The bar to beat: a plain, vectorized NumPy sampled-data model of the letter's loop.

    python benchmarks/numpy_bar.py [--t-final 100] [--scenario PATH]

Written from the letter (eqs. (1), (3), (5), (7)-(11)) and the closed-form
two-link model of uniform rods, independently of drake_el's pydrake systems and
of its ``laws``/``arms`` modules (only the scenario, the observer gains and
||WH|| of Lemma 1 are read from drake_el). It reproduces drake_el's
``trigger.mode: periodic`` with trigger.period = observer.period = T: at each
grid instant t_k = k T, the HODO takes one forward-Euler step of eq. (5) from
the values at t_k before any update, then h_i of eq. (10) is checked with the
new estimate (an event re-samples the terms of eq. (9), with that estimate,
and u_i of eq. (11); at t = 0 the initial sample is taken again, with it,
and is not an event), then the arms (eq. (1), actual parameters) are
integrated over [t_k, t_k + T] by one RK4 step with u_i held. All N followers
are advanced together (arrays of shape (N, n)).

With ``dynamic=(rate, theta, eta0)`` the check is the dynamic rule (Girard,
IEEE TAC 2015) in place of h_i >= 0: each follower integrates
d/dt eta_i = -lambda_i eta_i - h_i(t) by the same RK4 step as its arm (h_i at
each stage's state, with the held terms and tau-hat of that interval) and an
event comes when theta_i h_i - eta_i >= 0 at a check (drake_el's
``laws.dynamic_trigger_law`` given as trigger_law in periodic mode).
"""

import argparse
import math
import sys
import time

import numpy as np

from drake_el.errors import ScenarioError
from drake_el.graph import CommunicationGraph
from drake_el.scenario import Scenario, load_scenario, observer_gains


def arm_constants(arms) -> tuple[np.ndarray, ...]:
    """theta_1..theta_5 (uniform rods, lc = l/2, I = m l^2/12) and
    the gravity of N arms, each of shape (N,)."""
    m = np.array([a.masses for a in arms], dtype=float)
    l = np.array([a.lengths for a in arms], dtype=float)
    lc, inertia = l / 2, m * l**2 / 12
    t1 = m[:, 0] * lc[:, 0] ** 2 + m[:, 1] * l[:, 0] ** 2 + inertia[:, 0]
    t2 = m[:, 1] * lc[:, 1] ** 2 + inertia[:, 1]
    t3 = m[:, 1] * l[:, 0] * lc[:, 1]
    t4 = m[:, 0] * lc[:, 0] + m[:, 1] * l[:, 0]
    t5 = m[:, 1] * lc[:, 1]
    return t1, t2, t3, t4, t5, np.array([a.gravity for a in arms], dtype=float)


def mass_and_bias(th, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, ...]:
    """(M11, M12, M22, b1, b2) with b = C(q, v) v + G(q), for q, v of shape
    (..., N, 2); ``th`` from :func:`arm_constants`."""
    t1, t2, t3, t4, t5, g = th
    q1, q2, v1, v2 = q[..., 0], q[..., 1], v[..., 0], v[..., 1]
    c2 = np.cos(q2)
    m12 = t2 + t3 * c2
    h = t3 * np.sin(q2)
    g2 = t5 * g * np.cos(q1 + q2)
    b1 = -h * (2 * v1 * v2 + v2 * v2) + t4 * g * np.cos(q1) + g2
    return t1 + t2 + 2 * t3 * c2, m12, t2 + 0 * c2, b1, h * v1 * v1 + g2


def solve2(m11, m12, m22, r1, r2) -> np.ndarray:
    """[[m11, m12], [m12, m22]]^-1 [r1, r2] (Cramer), stacked on a last axis."""
    det = m11 * m22 - m12 * m12
    return np.stack(((m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det), axis=-1)


def k_m_lower(arms) -> float:
    """k_m of Property 2: min over arms and q of lambda_min(M-hat(q)). M is
    affine in c = cos q2, so lambda_min is concave in c: it is least at c = +-1."""
    t1, t2, t3, *_ = arm_constants(arms)
    lows = []
    for c in (-1.0, 1.0):
        a, b = t1 + t2 + 2 * t3 * c, t2 + t3 * c
        lows.append((a + t2) / 2 - np.sqrt(((a - t2) / 2) ** 2 + b**2))
    return float(np.min(lows))


def simulate_sampled(scenario: Scenario, t_final: float | None = None, dynamic=None) -> dict:
    """Simulates the closed loop on the grid t_k = k T up to t_final.

    Returns t (K+1,), q, v (K+1, N, n); tau_hat, u and the true lumped
    disturbance tau (eq. (3)) as they are at t_k before that instant's
    updates (as drake_el logs them); events: N arrays of event times (t = 0,
    the initial sample, is not an event). ``dynamic``: (lambda, theta,
    eta0), scalars or (N,) arrays, for the dynamic rule (see the module
    docstring); eta (K+1, N) is then returned too."""
    sc = scenario
    T = float(sc.trigger.period)
    if sc.observer.period != T:
        raise ValueError(f"observer.period ({sc.observer.period}) must equal trigger.period ({T})")
    if sc.num_joints != 2:
        raise ValueError("the closed-form model is the two-link arm (n = 2)")
    t_end = sc.t_final if t_final is None else float(t_final)
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_final: must be a finite number > 0, got {t_final!r}")
    steps = int(round(t_end / T))
    N, n = sc.num_followers, 2
    nom = arm_constants([f.nominal for f in sc.followers])
    act = arm_constants([f.actual for f in sc.followers])
    A = np.array(sc.graph.adjacency, dtype=float)
    b = np.array(sc.graph.pinning, dtype=float)[:, None]
    H = np.diag(A.sum(axis=1)) - A + np.diagflat(b)  # eq. (7): x_ir = H x_i - b x_0
    gain = CommunicationGraph(sc.graph.adjacency, sc.graph.pinning).lemma1().norm_WH
    gain /= k_m_lower([f.nominal for f in sc.followers])
    K = np.array(observer_gains(sc))  # (m, n, n)
    m = K.shape[0]
    KT = K.reshape(m * n, n).T  # v (N, n) @ KT = [K_1 v, ..., K_m v] per row
    K1T = K[0].T
    ctl, trg, lead = sc.controller, sc.trigger, sc.leader
    kappa, k1, k2 = float(ctl.kappa), float(ctl.k1), float(ctl.k2)
    weights = np.array([kappa, k1, k2, 1.0, 1.0])
    u_gain = -weights  # eq. (11) on the held terms (term 3 is -bias = g^-1 f)
    sigma, a, c = float(trg.sigma), float(trg.a), float(trg.c)
    blackout = math.ceil(trg.min_interval / T - 1e-9) if trg.min_interval > 0 else 0
    sat = ctl.switching == "saturation"
    phi = float(ctl.boundary_layer)
    l_amp, l_w, l_ph, l_off = (
        np.array(x, dtype=float) for x in (lead.amplitude, lead.frequency, lead.phase, lead.offset)
    )
    terms = [
        (i, j, s)
        for i, f in enumerate(sc.followers)
        for j, joint in enumerate(f.disturbance)
        for s in joint
    ]
    d_amp, d_w, d_ph = (
        np.array([getattr(s, k) for *_, s in terms], dtype=float)
        for k in ("amplitude", "frequency", "phase")
    )
    scatter = np.zeros((N * n, len(terms)))
    for k, (i, j, _) in enumerate(terms):
        scatter[i * n + j, k] = 1.0

    def tau_star(t):
        """tau*_i(t), (N, n) (or (len(t), N, n) for an array t)."""
        t = np.asarray(t, dtype=float)[..., None]
        return (d_amp * np.sin(d_w * t + d_ph) @ scatter.T).reshape(t.shape[:-1] + (N, n))

    def accel(q, v, force):
        """Eq. (1), actual arm: qdd = M^-1 (u + tau* - C v - G)."""
        m11, m12, m22, b1, b2 = mass_and_bias(act, q, v)
        return solve2(m11, m12, m22, force[..., 0] - b1, force[..., 1] - b2)

    def estimate(z, v):
        """tau-hat = z_1 + K_1 v, eq. (5), first line."""
        return z[:, 0] + v @ K1T

    def current_terms(t, q, v, z):
        """Eq. (9)'s terms now, (N, 5, n): [M v, M s, M sw(s), -bias, M tau-hat],
        with s, tau-hat, and the nominal M11, M12, M22, bias components."""
        arg = l_w * t + l_ph
        s = H @ v - b * (l_amp * l_w * np.cos(arg))  # eqs. (7)-(8)
        s += kappa * (H @ q - b * (l_amp * np.sin(arg) + l_off))
        sw = np.clip(s / phi, -1.0, 1.0) if sat else np.sign(s)
        tau_hat = estimate(z, v)
        m11, m12, m22, b1, b2 = mass_and_bias(nom, q, v)
        X = np.stack((v, s, sw, tau_hat, tau_hat), axis=1)
        out = np.empty((N, 5, n))
        out[..., 0] = m11[:, None] * X[..., 0] + m12[:, None] * X[..., 1]
        out[..., 1] = m12[:, None] * X[..., 0] + m22[:, None] * X[..., 1]
        out[:, 3, 0], out[:, 3, 1] = -b1, -b2
        return out, s, tau_hat, (m11, m12, m22, b1, b2)

    def trigger_h(t, q, v, z, held):
        """h_i of eq. (10), (N,), at time t for the state (q, v, z)."""
        cur, s, *_ = current_terms(t, q, v, z)
        e = np.sqrt(((held - cur) ** 2).sum(axis=2))
        return (
            gain * (e @ weights) - 0.5 * sigma * np.sqrt((s * s).sum(axis=1)) - a * math.exp(-c * t)
        )

    if dynamic is not None:
        lam, theta, eta = (np.broadcast_to(np.asarray(x, dtype=float), (N,)) for x in dynamic)
        eta = eta.copy()
        ETA = np.empty((steps + 1, N))
    q = np.array([f.q0 for f in sc.followers], dtype=float)
    v = np.array([f.v0 for f in sc.followers], dtype=float)
    z = -(v @ KT).reshape(N, m, n)  # z_j(0) = -K_j v(0): all estimates zero
    held = current_terms(0.0, q, v, z)[0]  # the initial sample (not an event)
    u = np.einsum("j,fjn->fn", u_gain, held)  # eq. (11)
    k_last = np.zeros(N, dtype=int)
    Q, V = np.empty((steps + 1, N, n)), np.empty((steps + 1, N, n))
    TH, U = np.empty((steps + 1, N, n)), np.empty((steps + 1, N, n))
    fired = np.zeros((steps + 1, N), dtype=bool)
    for k in range(steps + 1):
        t = k * T
        cur, s, tau_hat, (m11, m12, m22, b1, b2) = current_terms(t, q, v, z)
        Q[k], V[k], TH[k], U[k] = q, v, tau_hat, u
        if dynamic is not None:
            ETA[k] = eta
        if k == steps:
            break
        # HODO, eq. (5), forward Euler with the held u:
        # zdot_j = -K_j (f + g u + tau-hat) + tau-hat^(j), tau-hat^(m) = 0.
        est = z + (v @ KT).reshape(N, m, n)
        innov = solve2(m11, m12, m22, u[:, 0] - b1, u[:, 1] - b2) + tau_hat
        zdot = -(innov @ KT).reshape(N, m, n)
        zdot[:, :-1] += est[:, 1:]
        z = z + T * zdot
        # The check sees the estimate this update gives (drake_el's observer
        # update comes first at an instant): only M tau-hat changes in cur.
        th = estimate(z, v)
        cur[:, 4, 0] = m11 * th[:, 0] + m12 * th[:, 1]
        cur[:, 4, 1] = m12 * th[:, 0] + m22 * th[:, 1]
        # Trigger, eq. (10), with the blackout of trigger.min_interval.
        e = np.sqrt(((held - cur) ** 2).sum(axis=2))
        h = gain * (e @ weights) - 0.5 * sigma * np.sqrt((s * s).sum(axis=1)) - a * math.exp(-c * t)
        # Never at t_k itself (drake_el's rule): with blackout 0, k = 0 is
        # the initial sample's instant.
        w = h if dynamic is None else theta * h - eta  # the dynamic rule's w_i
        fire = (w >= 0) & (k >= k_last + blackout) & (k > k_last)
        if k == 0:
            # The initial sample again, with the estimate of the update just
            # made (drake_el's check at the initial sample's instant): not an
            # event.
            held = cur.copy()
            u = np.einsum("j,fjn->fn", u_gain, held)  # eq. (11)
        elif fire.any():
            held[fire] = cur[fire]
            u[fire] = np.einsum("j,fjn->fn", u_gain, cur[fire])  # eq. (11)
            k_last[fire] = k
            fired[k] = fire
        # Plant, eq. (1): one RK4 step over [t, t + T], u held.
        f0, fh, f1 = u + tau_star(t), u + tau_star(t + T / 2), u + tau_star(t + T)
        a1 = accel(q, v, f0)
        a2 = accel(q + T / 2 * v, v + T / 2 * a1, fh)
        a3 = accel(q + T / 2 * (v + T / 2 * a1), v + T / 2 * a2, fh)
        a4 = accel(q + T * (v + T / 2 * a2), v + T * a3, f1)
        if dynamic is not None:
            # d/dt eta = -lambda eta - h, RK4 on the arms' stages (z, held fixed).
            stages = (
                (t, q, v),
                (t + T / 2, q + T / 2 * v, v + T / 2 * a1),
                (t + T / 2, q + T / 2 * (v + T / 2 * a1), v + T / 2 * a2),
                (t + T, q + T * (v + T / 2 * a2), v + T * a3),
            )
            r, e_stage = [], eta
            for j, (ts, qs, vs) in enumerate(stages):
                if j:
                    e_stage = eta + (T if j == 3 else T / 2) * r[-1]
                r.append(-lam * e_stage - trigger_h(ts, qs, vs, z, held))
            eta = eta + T / 6 * (r[0] + 2 * r[1] + 2 * r[2] + r[3])
        q = q + T * v + T * T / 6 * (a1 + a2 + a3)
        v = v + T / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    t_grid = np.arange(steps + 1) * T
    # True lumped disturbance, eq. (3): tau = qdd - (f + g u).
    m11, m12, m22, b1, b2 = mass_and_bias(nom, Q, V)
    tau = accel(Q, V, U + tau_star(t_grid)) - solve2(m11, m12, m22, U[..., 0] - b1, U[..., 1] - b2)
    extra = {} if dynamic is None else {"eta": ETA}
    return dict(
        **extra,
        t=t_grid,
        q=Q,
        v=V,
        tau_hat=TH,
        u=U,
        tau=tau,
        events=[t_grid[fired[:, i]] for i in range(N)],
        trigger_gain=gain,
    )


def main(argv: list[str] | None = None) -> int:
    """Runs the scenario and prints the wall time and the events per follower."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--t-final", type=float, default=None, help="simulated seconds (default: the scenario's)"
    )
    parser.add_argument("--scenario", default=None, help="scenario YAML (default: the letter's)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        sc = load_scenario(args.scenario)
        t_final = sc.t_final if args.t_final is None else args.t_final
        wall0 = time.perf_counter()
        out = simulate_sampled(sc, t_final)
    except (ScenarioError, ValueError) as e:
        print(f"numpy_bar: error: {e}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - wall0
    samples = len(out["t"]) - 1
    print(
        f"numpy_bar: {t_final:g} s simulated in {wall:.2f} s wall "
        f"({samples} steps of {sc.trigger.period:g} s, N = {sc.num_followers})"
    )
    for i, ev in enumerate(out["events"]):
        print(
            f"  follower {i + 1}: {len(ev)} events ({100 * len(ev) / max(samples, 1):.1f} % of samples)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
