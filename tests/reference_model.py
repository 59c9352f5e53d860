"""An independent NumPy/SciPy reference of the letter's closed loop.

Written from the letter (eqs. (1)-(3), (5), (7), (8), (11)) and the
closed-form two-link model of uniform rods, without any of drake_el's systems or
laws; only the Scenario dataclasses are read. It models the baseline that
drake_el calls trigger mode ``continuous`` (nothing held: u_i is eq. (11)
with the current values), switching ``saturation`` (sat(s_i / boundary_layer)
componentwise in place of sign(s_i)) and the continuous-time HODO
(``observer.period = 0``).

Per follower i the state is q_i, v_i (the actual arm, eq. (1)) and
z_i = (z_i1, ..., z_im) (the HODO, eq. (5)); all N followers are integrated
together, vectorised over i, by scipy's DOP853.

Conventions (the project's choices, README): planar two-link arm of uniform rods in the vertical
plane, gravity along -y, q measured from +x, lc = l/2, I = m l^2 / 12;
a_ij > 0 means follower i receives from follower j; tau*_i is added to u_i.
"""

import numpy as np
from scipy.integrate import solve_ivp


class TwoLinkArms:
    """Closed-form M(q), C(q, v) v, G(q) of N two-link arms at once.

    ``masses``, ``lengths`` have shape (N, 2), ``gravity`` shape (N,).
    """

    def __init__(self, masses, lengths, gravity):
        m = np.asarray(masses, dtype=float).reshape(-1, 2)
        l = np.asarray(lengths, dtype=float).reshape(-1, 2)
        g = np.asarray(gravity, dtype=float).reshape(-1)
        m1, m2 = m[:, 0], m[:, 1]
        l1, l2 = l[:, 0], l[:, 1]
        lc1, lc2 = l1 / 2, l2 / 2
        I1, I2 = m1 * l1**2 / 12, m2 * l2**2 / 12
        self.t1 = m1 * lc1**2 + m2 * l1**2 + I1
        self.t2 = m2 * lc2**2 + I2
        self.t3 = m2 * l1 * lc2
        self.t4 = m1 * lc1 + m2 * l1
        self.t5 = m2 * lc2
        self.g = g

    @classmethod
    def from_params(cls, arms):
        """From a list of scenario ArmParameters."""
        return cls([a.masses for a in arms], [a.lengths for a in arms], [a.gravity for a in arms])

    @staticmethod
    def trig(q):
        """(cos q1, cos q2, sin q2, cos(q1 + q2)) for q of shape (N, 2)."""
        return np.cos(q[:, 0]), np.cos(q[:, 1]), np.sin(q[:, 1]), np.cos(q[:, 0] + q[:, 1])

    def terms(self, trig, v):
        """Components (M11, M12, M22, b1, b2) with b = C(q, v) v + G(q),
        each of shape (N,); ``trig`` from :meth:`trig`."""
        c1, c2, s2, c12 = trig
        m12 = self.t2 + self.t3 * c2
        m11 = m12 + self.t1 + self.t3 * c2
        h = self.t3 * s2
        v1, v2 = v[:, 0], v[:, 1]
        g2 = self.t5 * self.g * c12
        b1 = -h * (2 * v1 * v2 + v2 * v2) + self.t4 * self.g * c1 + g2
        b2 = h * v1 * v1 + g2
        return m11, m12, self.t2, b1, b2

    def mass(self, q):
        """M(q), shape (N, 2, 2), for q of shape (N, 2)."""
        c2 = np.cos(q[:, 1])
        m11 = self.t1 + self.t2 + 2 * self.t3 * c2
        m12 = self.t2 + self.t3 * c2
        out = np.empty((q.shape[0], 2, 2))
        out[:, 0, 0] = m11
        out[:, 0, 1] = out[:, 1, 0] = m12
        out[:, 1, 1] = self.t2
        return out

    def coriolis(self, q, v):
        """C(q, v) v, shape (N, 2)."""
        h = self.t3 * np.sin(q[:, 1])
        return np.column_stack((-h * (2 * v[:, 0] * v[:, 1] + v[:, 1] ** 2), h * v[:, 0] ** 2))

    def gravity(self, q):
        """G(q), shape (N, 2): the generalized force gravity demands (left
        side of eq. (1)), with potential V = g (t4 sin q1 + t5 sin(q1 + q2))."""
        c12 = np.cos(q[:, 0] + q[:, 1])
        g2 = self.t5 * self.g * c12
        return np.column_stack((self.t4 * self.g * np.cos(q[:, 0]) + g2, g2))

    def potential(self, q):
        """V(q) with G = dV/dq, shape (N,)."""
        return self.g * (self.t4 * np.sin(q[:, 0]) + self.t5 * np.sin(q[:, 0] + q[:, 1]))

    def bias(self, q, v):
        """C(q, v) v + G(q), shape (N, 2)."""
        return self.coriolis(q, v) + self.gravity(q)

    def acceleration(self, q, v, force):
        """qdd = M^-1 (force - C v - G) (eq. (1) with force = u + tau*)."""
        m11, m12, m22, b1, b2 = self.terms(self.trig(q), v)
        return np.column_stack(solve2(m11, m12, m22, force[:, 0] - b1, force[:, 1] - b2))


def solve2(m11, m12, m22, r1, r2):
    """Solves [[m11, m12], [m12, m22]] x = [r1, r2] componentwise (arrays
    of shape (N,)); returns (x1, x2)."""
    det = m11 * m22 - m12 * m12
    return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


class ReferenceModel:
    """The closed loop of the scenario as a first-order ODE y' = F(t, y).

    y = [q (N, n); v (N, n); z (N, m, n)] flattened in that order.
    """

    def __init__(self, scenario, *, held_control: bool = False):
        sc = scenario
        self.N = N = len(sc.followers)
        self.n = n = len(sc.leader.amplitude)
        if n != 2:
            raise ValueError("the reference model is the two-link arm (n = 2)")
        # held_control: the plant and the HODO only (rhs_with_control), for
        # a loop that holds u_i itself (tests/reference_network_model.py).
        if sc.trigger.mode != "continuous" and not held_control:
            raise ValueError("the reference models trigger.mode = continuous only")
        if sc.observer.period != 0:
            raise ValueError("the reference models the continuous-time HODO (period 0) only")
        self.switching = sc.controller.switching
        if self.switching not in ("saturation", "sign"):
            raise ValueError(f"unknown switching {self.switching!r}")

        # Graph: a_ij (row i = whom follower i receives from), b_i.
        self.A = np.asarray(sc.graph.adjacency, dtype=float).reshape(N, N)
        self.b = np.asarray(sc.graph.pinning, dtype=float).reshape(N)
        self.deg = self.A.sum(axis=1)

        # Leader q0_j(t) = amp_j sin(w_j t + ph_j) + off_j.
        self.l_amp = np.asarray(sc.leader.amplitude, dtype=float)
        self.l_w = np.asarray(sc.leader.frequency, dtype=float)
        self.l_ph = np.asarray(sc.leader.phase, dtype=float)
        self.l_off = np.asarray(sc.leader.offset, dtype=float)

        # Disturbances tau*_i: flattened list of sinusoid terms with a
        # (follower, joint) scatter matrix.
        terms = [
            (i, j, s.amplitude, s.frequency, s.phase)
            for i, f in enumerate(sc.followers)
            for j, joint in enumerate(f.disturbance)
            for s in joint
        ]
        self.d_amp = np.array([t[2] for t in terms], dtype=float)
        self.d_w = np.array([t[3] for t in terms], dtype=float)
        self.d_ph = np.array([t[4] for t in terms], dtype=float)
        self.d_scatter = np.zeros((N * n, len(terms)))
        for k, (i, j, *_rest) in enumerate(terms):
            self.d_scatter[i * n + j, k] = 1.0

        self.actual = TwoLinkArms.from_params([f.actual for f in sc.followers])
        self.nominal = TwoLinkArms.from_params([f.nominal for f in sc.followers])

        # Observer gains K_1..K_m (n x n each), shared by all followers.
        obs = sc.observer
        if obs.gain_matrices:
            K = np.array(obs.gain_matrices, dtype=float)
        else:
            K = np.array([float(k) * np.eye(n) for k in obs.gains])
        self.K = K  # (m, n, n)
        self.m = K.shape[0]
        # x (N, n) @ K_stacked_T = [K_1 x_i, ..., K_m x_i] per row, (N, m*n).
        self.K_stacked_T = K.reshape(-1, n).T.copy()

        self.kappa = float(sc.controller.kappa)
        self.k1 = float(sc.controller.k1)
        self.k2 = float(sc.controller.k2)
        self.phi = float(sc.controller.boundary_layer)

        self.q0 = np.array([f.q0 for f in sc.followers], dtype=float)
        self.v0 = np.array([f.v0 for f in sc.followers], dtype=float)

    # -- signals
    def leader(self, t):
        """(q0(t), q0'(t)), each shape (n,)."""
        arg = self.l_w * t + self.l_ph
        return self.l_amp * np.sin(arg) + self.l_off, self.l_amp * self.l_w * np.cos(arg)

    def tau_star(self, t):
        """External disturbances tau*_i(t), shape (N, n)."""
        if self.d_amp.size == 0:
            return np.zeros((self.N, self.n))
        vals = self.d_amp * np.sin(self.d_w * t + self.d_ph)
        return (self.d_scatter @ vals).reshape(self.N, self.n)

    def initial_state(self):
        # z_j(0) = -K_j v_i(0): every estimate starts at zero.
        z0 = -(self.v0 @ self.K_stacked_T).reshape(self.N, self.m, self.n)
        return np.concatenate((self.q0.ravel(), self.v0.ravel(), z0.ravel()))

    def unpack(self, y):
        N, n, m = self.N, self.n, self.m
        q = y[: N * n].reshape(N, n)
        v = y[N * n : 2 * N * n].reshape(N, n)
        z = y[2 * N * n :].reshape(N, m, n)
        return q, v, z

    def estimates(self, v, z):
        """tau-hat^(j-1) = z_j + K_j v, shape (N, m, n) (eq. (5))."""
        return z + (v @ self.K_stacked_T).reshape(z.shape)

    def sliding_surface(self, t, q, v):
        """s_i of eq. (8) from the local differences of eq. (7)."""
        q0, v0 = self.leader(t)
        # Eq. (7): sum_j a_ij (x_i - x_j) + b_i (x_i - x_0).
        x1r = self.deg[:, None] * q - self.A @ q + self.b[:, None] * (q - q0)
        x2r = self.deg[:, None] * v - self.A @ v + self.b[:, None] * (v - v0)
        return x2r + self.kappa * x1r

    def switching_term(self, s):
        if self.switching == "saturation":
            return np.clip(s / self.phi, -1.0, 1.0)
        return np.sign(s)

    def rhs(self, t, y):
        q, v, z = self.unpack(y)
        est = self.estimates(v, z)
        tau_hat = est[:, 0]
        s = self.sliding_surface(t, q, v)
        trig = TwoLinkArms.trig(q)
        # Controller, eq. (11), nothing held: with g^-1 = M-hat and
        # g^-1 f = -(C-hat v + G-hat),
        # u = M-hat (-kappa v - k1 s - k2 sw(s) - tau-hat) + C-hat v + G-hat.
        inner = -self.kappa * v - self.k1 * s - self.k2 * self.switching_term(s) - tau_hat
        h11, h12, h22, hb1, hb2 = self.nominal.terms(trig, v)
        u1 = h11 * inner[:, 0] + h12 * inner[:, 1] + hb1
        u2 = h12 * inner[:, 0] + h22 * inner[:, 1] + hb2
        return self.rhs_with_control(t, y, np.column_stack((u1, u2)))

    def rhs_with_control(self, t, y, u):
        """y' for the control ``u`` (N, n): the plant, eq. (1), and the
        HODO, eq. (5), given u_i (a held control, or the current one)."""
        q, v, z = self.unpack(y)
        est = self.estimates(v, z)
        tau_hat = est[:, 0]
        trig = TwoLinkArms.trig(q)
        u1, u2 = u[:, 0], u[:, 1]
        h11, h12, h22, hb1, hb2 = self.nominal.terms(trig, v)
        # Plant, eq. (1): M qdd + C qd + G = u + tau*.
        a11, a12, a22, ab1, ab2 = self.actual.terms(trig, v)
        d = self.tau_star(t)
        qdd1, qdd2 = solve2(a11, a12, a22, u1 + d[:, 0] - ab1, u2 + d[:, 1] - ab2)
        # HODO, eq. (5): z_j' = -K_j (f + g u + tau-hat) + tau-hat^(j),
        # with tau-hat^(m) = 0, and f + g u = M-hat^-1 (u - C-hat v - G-hat).
        n1, n2 = solve2(h11, h12, h22, u1 - hb1, u2 - hb2)
        innov = np.column_stack((n1 + tau_hat[:, 0], n2 + tau_hat[:, 1]))
        zdot = -(innov @ self.K_stacked_T).reshape(z.shape)
        zdot[:, :-1] += est[:, 1:]
        qdd = np.column_stack((qdd1, qdd2))
        return np.concatenate((v.ravel(), qdd.ravel(), zdot.ravel()))

    def control(self, t, q, v, tau_hat):
        """u_i of eq. (11) with current values (matrix form, for tests)."""
        s = self.sliding_surface(t, q, v)
        inner = -self.kappa * v - self.k1 * s - self.k2 * self.switching_term(s) - tau_hat
        Mh = self.nominal.mass(q)
        return (Mh @ inner[:, :, None])[:, :, 0] + self.nominal.bias(q, v)


def simulate_reference(scenario, t_eval, *, rtol=1e-10, atol=1e-12, method="DOP853"):
    """Integrates the scenario's closed loop from t = 0 to t_eval[-1].

    Returns dict(t=(K,), q=(K, N, n), v=(K, N, n), tau_hat=(K, N, n),
    z=(K, N, m, n), nfev=int).
    """
    model = ReferenceModel(scenario)
    t_eval = np.asarray(t_eval, dtype=float)
    sol = solve_ivp(
        model.rhs,
        (0.0, float(t_eval[-1])),
        model.initial_state(),
        method=method,
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")
    Y = sol.y.T
    N, n, m = model.N, model.n, model.m
    q = Y[:, : N * n].reshape(-1, N, n)
    v = Y[:, N * n : 2 * N * n].reshape(-1, N, n)
    z = Y[:, 2 * N * n :].reshape(-1, N, m, n)
    tau_hat = z[:, :, 0] + v @ model.K[0].T
    return dict(t=sol.t, q=q, v=v, tau_hat=tau_hat, z=z, nfev=int(sol.nfev))
