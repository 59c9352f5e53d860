"""An independent NumPy/SciPy reference of the letter's loop over a sampled,
delayed, lossy network, with periodic checks of eq. (10).

Written from the letter (eqs. (7)-(11)) and docs/modelling-choices.md ("The
network") on top of tests/reference_model.py's plant (1) and continuous
HODO (5), without any of drake_el's systems or laws; only the Scenario
dataclasses, the constant ||WH|| / k_m of eq. (10) (the theory's number,
passed in) and the fate of each packet (lost or not: the run's packet log)
are read. It models ``trigger.mode: periodic`` with ``observer.period: 0``
and ``network.transmit: periodic``, a constant delay that is a whole number
of samples, ``network.sample_period`` = ``trigger.period`` and a fixed or
switching graph (``graph.schedule``).

The loop, per check time t_k = k T (k = 1, 2, ... while t_k < t_final):

- every sender j (the leader 0 too) sends x_j(p T) at each p T; the packet
  of (j -> i, p), unless lost, is held by i from p T + delay on; follower i
  holds, per in-link, the newest such packet by send time, its own initial
  state x_i(0) before any;
- eq. (7) in the graph in force at t_k (the last phase start <= t_k within
  the cycle): x_i1r = sum_j w_ij (q_i(t_k) - q-hat_ij), likewise for v; s_i
  of eq. (8);
- the terms of eq. (9) now, g^-1 = M-hat_i(q_i):
  [M-hat v_i, M-hat s_i, M-hat sign(s_i), -(C-hat v_i + G-hat), M-hat tau-hat_i];
- eq. (10): h_i = gain (kappa |e_1| + k1 |e_2| + k2 |e_3| + |e_4| + |e_5|)
  - sigma |s_i| / 2 - a e^{-c t_k}, e = held - now; an event when h_i >= 0
  and t_k >= t_last + min_interval: the terms are held, and u_i of eq. (11)
  (u_i = -kappa T_1 - k1 T_2 - k2 T_3 - T_4 - T_5 on the held terms) with
  them, until the next event.

At t = 0 every follower samples once (not an event), with the packets sent
at 0 that have arrived (a zero delay) or its own initial state. Between two
checks u_i is constant and scipy's DOP853 integrates the plant and the HODO.
"""

import math

import numpy as np
from reference_model import ReferenceModel
from scipy.integrate import solve_ivp


def graph_phases(graph):
    """[(start, A, b)] of the graph's schedule (the fixed graph alone when
    it has none)."""
    if not graph.schedule:
        return [(0.0, np.asarray(graph.adjacency, float), np.asarray(graph.pinning, float))]
    return [
        (float(p.start), np.asarray(p.adjacency, float), np.asarray(p.pinning, float))
        for p in graph.schedule
    ]


def phase_in_force(t, phases, cycle):
    """The (A, b) of the last phase that started at or before t (t within
    the cycle when ``cycle`` > 0)."""
    if cycle > 0:
        t = t - cycle * math.floor(t / cycle)
    chosen = phases[0]
    for phase in phases:
        if phase[0] <= t:
            chosen = phase
    return chosen[1], chosen[2]


class SampledNetworkLoop:
    """The loop above for ``scenario``; ``lost(j, i, p)`` says whether the
    packet of sender j (0 the leader) to follower i sent at p T is lost."""

    def __init__(self, scenario, gain: float, lost):
        sc = scenario
        net = sc.network
        if sc.trigger.mode != "periodic" or sc.observer.period != 0:
            raise ValueError("the network reference models periodic checks, continuous HODO")
        if net is None or net.transmit != "periodic" or net.delay_max not in (None, net.delay):
            raise ValueError("the network reference models periodic sending, a constant delay")
        self.T = float(sc.trigger.period)
        if abs(float(net.sample_period) - self.T) > 1e-15:
            raise ValueError("the network reference needs sample_period = trigger.period")
        self.steps = round(float(net.delay) / self.T)  # the delay in samples
        if abs(self.steps * self.T - float(net.delay)) > 1e-12:
            raise ValueError("the network reference needs a delay of whole samples")
        self.plant = ReferenceModel(sc, held_control=True)
        self.N, self.n = self.plant.N, self.plant.n
        self.phases = graph_phases(sc.graph)
        self.cycle = float(sc.graph.schedule_period)
        # Every link (j, i) of any phase: a_ij > 0 (j a follower) or b_i > 0 (j = 0).
        self.links = sorted(
            {(j + 1, i + 1) for _, A, _ in self.phases for i, j in zip(*np.nonzero(A))}
            | {(0, i + 1) for _, _, b in self.phases for i in np.nonzero(b)[0]}
        )
        c = sc.controller
        self.kappa, self.k1, self.k2 = float(c.kappa), float(c.k1), float(c.k2)
        self.switching, self.phi = c.switching, float(c.boundary_layer)
        tr = sc.trigger
        self.gain, self.sigma, self.a, self.c = (
            float(gain),
            float(tr.sigma),
            float(tr.a),
            float(tr.c),
        )
        self.min_interval = float(tr.min_interval)
        self.lost = lost

    def held_state(self, j, i, k, history):
        """x_j(p T) of the newest packet (j -> i) arrived by k T and not
        lost; x_i(0) before any (``history[p]`` = (q, v) at p T)."""
        for p in range(k - self.steps, -1, -1):
            if not self.lost(j, i, p):
                if j == 0:
                    return self.plant.leader(p * self.T)
                q, v = history[p]
                return q[j - 1], v[j - 1]
        q, v = history[0]
        return q[i - 1], v[i - 1]

    def terms_now(self, t, k, q, v, tau_hat, history):
        """(terms of eq. (9) (N, 5, n), s (N, n)) at check k (time t)."""
        A, b = phase_in_force(t, self.phases, self.cycle)
        x1r, x2r = np.zeros((self.N, self.n)), np.zeros((self.N, self.n))
        for j, i in self.links:
            w = b[i - 1] if j == 0 else A[i - 1, j - 1]
            if w == 0:
                continue
            qh, vh = self.held_state(j, i, k, history)
            x1r[i - 1] += w * (q[i - 1] - qh)
            x2r[i - 1] += w * (v[i - 1] - vh)
        s = x2r + self.kappa * x1r
        sw = np.sign(s) if self.switching == "sign" else np.clip(s / self.phi, -1.0, 1.0)
        M = self.plant.nominal.mass(q)
        bias = self.plant.nominal.bias(q, v)
        g_inv = lambda x: (M @ x[:, :, None])[:, :, 0]  # noqa: E731
        terms = np.stack((g_inv(v), g_inv(s), g_inv(sw), -bias, g_inv(tau_hat)), axis=1)
        return terms, s

    def control(self, terms):
        """Eq. (11) on held terms (N, 5, n)."""
        weights = np.array([-self.kappa, -self.k1, -self.k2, -1.0, -1.0])
        return np.einsum("k,nkj->nj", weights, terms)

    def trigger(self, t, held, now, s):
        """Eq. (10) per follower."""
        e = np.linalg.norm(held - now, axis=2)  # (N, 5)
        weighted = e @ np.array([self.kappa, self.k1, self.k2, 1.0, 1.0])
        return (
            self.gain * weighted
            - 0.5 * self.sigma * np.linalg.norm(s, axis=1)
            - self.a * math.exp(-self.c * t)
        )

    def simulate(self, t_final, *, rtol=1e-12, atol=1e-12):
        """(times k T, q (K, N, n), v, event times per follower)."""
        model, T = self.plant, self.T
        y = model.initial_state()
        q, v, z = model.unpack(y)
        history = [(q.copy(), v.copy())]
        held, _ = self.terms_now(0.0, 0, q, v, model.estimates(v, z)[:, 0], history)
        u = self.control(held)
        t_last = np.zeros(self.N)
        events = [[] for _ in range(self.N)]
        K = int(math.floor(t_final / T + 1e-9))
        for k in range(1, K + 1):
            t0, t1 = (k - 1) * T, k * T
            sol = solve_ivp(
                model.rhs_with_control,
                (t0, t1),
                y,
                method="DOP853",
                rtol=rtol,
                atol=atol,
                args=(u,),
            )
            y = sol.y[:, -1]
            q, v, z = model.unpack(y)
            history.append((q.copy(), v.copy()))
            if k == K and t1 >= t_final - 1e-9 * T:
                break  # no check at t_final
            now, s = self.terms_now(t1, k, q, v, model.estimates(v, z)[:, 0], history)
            h = self.trigger(t1, held, now, s)
            for i in range(self.N):
                if h[i] >= 0 and t1 + 1e-9 * T >= t_last[i] + self.min_interval:
                    held[i] = now[i]
                    t_last[i] = t1
                    events[i].append(t1)
            u = self.control(held)
        times = np.arange(len(history)) * T
        return (
            times,
            np.array([h[0] for h in history]),
            np.array([h[1] for h in history]),
            [np.array(e) for e in events],
        )
