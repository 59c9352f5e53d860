"""The Drake diagram against an independent NumPy/SciPy reference.

tests/reference_model.py writes the letter's closed loop (plant (1), HODO
(5), controller (7), (8), (11) with nothing held, sat in place of sign) from
the letter and the closed-form two-link model alone; here it is checked on its own and then
compared with ``drake_el.simulate.run`` in trigger mode ``continuous``.

Drake side: runge_kutta5 at accuracy 1e-8 (max_step 0.01; with the default
1e-3 the errors were as below, 3x slower) is the fastest of runge_kutta3,
runge_kutta5 and radau3 here. Measured
max abs errors against the reference (on a loaded 2-core machine):

  letter, 4 followers, 10 s   runge_kutta5 (28-34 s): q 8.4e-8, v 1.1e-7,
                              tau-hat 1.1e-6; runge_kutta3 (56 s): q 2.6e-11;
                              radau3 (98 s): q 7.4e-10
  custom, 2 followers, 3 s    runge_kutta5 (5 s): q 4.5e-8, v 2.6e-7,
                              tau-hat 3.4e-6 (|tau-hat| peaks at 18)

For scale: k1 changed by 0.1 % moves the reference's q by 1e-4 to 2e-4.
"""

import math

import numpy as np
import pytest
from reference_model import ReferenceModel, TwoLinkArms, simulate_reference
from scipy.integrate import solve_ivp

from drake_el.scenario import (
    ArmParameters,
    FollowerConfig,
    Sinusoid,
    load_scenario,
    replace,
)
from drake_el.simulate import run

CONTINUOUS = {
    "trigger.mode": "continuous",
    "controller.switching": "saturation",
    "observer.period": 0.0,
    "simulation.accuracy": 1e-8,
    "simulation.integrator": "runge_kutta5",
    "simulation.max_step": 0.01,  # error control at 1e-8 sets the steps; 3x faster than 1 ms
    "simulation.log_period": 0.01,
}

# Absolute tolerances. q: the requirement (1e-6 rad). v and tau-hat: about
# 3-10 times the largest errors measured (see above).
ATOL = {"q": 1e-6, "v": 1e-6, "tau_hat": 1e-5}


def letter_scenario():
    """The letter's defaults in the continuous baseline."""
    return replace(load_scenario(), **CONTINUOUS)


def two_follower_scenario():
    """Two followers on a weighted two-cycle (follower 1 pinned, 2 not), a
    leader with offsets, nominal != actual masses, lengths and gravity,
    non-diagonal observer gains, other controller gains."""
    followers = [
        FollowerConfig(
            nominal=ArmParameters(masses=[1.0, 0.8], lengths=[1.0, 0.8], gravity=9.81),
            actual=ArmParameters(masses=[1.15, 0.7], lengths=[1.05, 0.75], gravity=9.8),
            q0=[0.3, -0.4],
            v0=[0.1, 0.2],
            disturbance=[
                [Sinusoid(0.3, 0.7, 0.0)],
                [Sinusoid(0.2, 1.3, 0.4), Sinusoid(0.1, 0.0, math.pi / 2)],
            ],
        ),
        FollowerConfig(
            actual=ArmParameters(masses=[0.8, 1.3]),
            q0=[-0.5, 0.9],
            v0=[0.0, -0.3],
            disturbance=[[], [Sinusoid(0.25, 0.9, 1.0)]],
        ),
    ]
    return replace(
        load_scenario(),
        **CONTINUOUS,
        **{
            "followers": followers,
            "graph.adjacency": [[0.0, 0.4], [0.7, 0.0]],
            "graph.pinning": [1.5, 0.0],
            "leader.amplitude": [0.8, 0.5],
            "leader.frequency": [0.7, 1.3],
            "leader.phase": [0.2, -0.5],
            "leader.offset": [0.3, -0.2],
            "observer.gain_matrices": [
                [[20.0, 1.0], [0.5, 18.0]],
                [[100.0, 0.0], [5.0, 90.0]],
                [[50.0, 0.0], [0.0, 40.0]],
            ],
            "controller.kappa": 0.5,
            "controller.k1": 1.5,
            "controller.k2": 0.8,
            "controller.boundary_layer": 0.1,
        },
    )


# ------------------------------------------------- the reference on its own


def test_nominal_mass_matrix_closed_form():
    # Nominal arm (1 kg, 1 m rods): t1 = 4/3, t2 = 1/3, t3 = 1/2.
    arm = TwoLinkArms.from_params([ArmParameters()])
    M0 = arm.mass(np.array([[0.7, 0.0]]))[0]
    np.testing.assert_allclose(M0, [[8 / 3, 5 / 6], [5 / 6, 1 / 3]], rtol=1e-14)
    M90 = arm.mass(np.array([[-1.2, math.pi / 2]]))[0]
    np.testing.assert_allclose(M90, [[5 / 3, 1 / 3], [1 / 3, 1 / 3]], rtol=1e-14, atol=1e-15)
    # The smallest eigenvalue (about 0.066 at q2 = 0).
    lam = np.linalg.eigvalsh(M0)[0]
    assert lam == pytest.approx((3 - math.sqrt(9 - 7 / 9)) / 2, rel=1e-12)
    assert lam == pytest.approx(0.066, abs=5e-4)


def test_gravity_compensation_keeps_the_arm_at_rest():
    arms = TwoLinkArms.from_params(
        [f.actual for f in load_scenario().followers] + [ArmParameters(gravity=3.7)]
    )
    rng = np.random.default_rng(1)
    q = rng.uniform(-math.pi, math.pi, size=(5, 2))
    qdd = arms.acceleration(q, np.zeros((5, 2)), arms.gravity(q))
    np.testing.assert_allclose(qdd, 0.0, atol=1e-13)
    # Without compensation the arm falls: qdd != 0 for a horizontal arm.
    falling = arms.acceleration(np.zeros((5, 2)), np.zeros((5, 2)), np.zeros((5, 2)))
    assert np.all(falling[:, 0] < -1.0)

    def rhs(t, y):
        q, v = y[:10].reshape(5, 2), y[10:].reshape(5, 2)
        return np.concatenate((v.ravel(), arms.acceleration(q, v, arms.gravity(q)).ravel()))

    sol = solve_ivp(rhs, (0, 2.0), np.concatenate((q.ravel(), np.zeros(10))), rtol=1e-10)
    np.testing.assert_allclose(sol.y[:, -1], sol.y[:, 0], atol=1e-12)


def test_free_arm_conserves_energy():
    # u = 0, tau* = 0: E = v^T M v / 2 + V(q) is constant iff C v and G are
    # consistent with M and V (Christoffel symbols, G = dV/dq).
    arms = TwoLinkArms.from_params(
        [f.actual for f in load_scenario().followers]
        + [ArmParameters(masses=[0.7, 1.9], lengths=[0.6, 1.4], gravity=5.0)]
    )
    N = 5
    rng = np.random.default_rng(2)
    y0 = np.concatenate((rng.uniform(-2, 2, 2 * N), rng.uniform(-1.5, 1.5, 2 * N)))

    def rhs(t, y):
        q, v = y[: 2 * N].reshape(N, 2), y[2 * N :].reshape(N, 2)
        return np.concatenate((v.ravel(), arms.acceleration(q, v, np.zeros((N, 2))).ravel()))

    def energy(y):
        q, v = y[: 2 * N].reshape(N, 2), y[2 * N :].reshape(N, 2)
        kinetic = 0.5 * np.einsum("ni,nij,nj->n", v, arms.mass(q), v)
        return kinetic + arms.potential(q)

    sol = solve_ivp(rhs, (0, 3.0), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    E = np.array([energy(sol.sol(t)) for t in np.linspace(0, 3.0, 61)])
    assert np.ptp(sol.y[: 2 * N], axis=1).min() > 0.1  # the arms really move
    np.testing.assert_allclose(E - E[0], 0.0, atol=1e-8)


@pytest.mark.parametrize("make", [letter_scenario, two_follower_scenario])
def test_observer_follows_eq6(make):
    # Eq. (5) is equivalent to d/dt tau-hat^(j-1) = K_j (tau - tau-hat) +
    # tau-hat^(j) (tau-hat^(m) = 0) with tau = qdd - f - g u the lumped
    # disturbance of eq. (3); this is what gives the error system (6).
    scenario = make()
    model = ReferenceModel(scenario)
    rng = np.random.default_rng(3)
    N, n, m = model.N, model.n, model.m
    y = np.concatenate((rng.uniform(-2, 2, 2 * N * n), rng.uniform(-5, 5, N * m * n)))
    t = 1.3
    dy = model.rhs(t, y)
    q, v, z = model.unpack(y)
    qdd = dy[N * n : 2 * N * n].reshape(N, n)
    zdot = dy[2 * N * n :].reshape(N, m, n)
    est = model.estimates(v, z)
    u = model.control(t, q, v, est[:, 0])
    Mh = model.nominal.mass(q)
    nominal_acc = np.linalg.solve(Mh, (u - model.nominal.bias(q, v))[:, :, None])[:, :, 0]
    tau = qdd - nominal_acc
    for j in range(m):
        d_est = zdot[:, j] + qdd @ model.K[j].T
        nxt = est[:, j + 1] if j + 1 < m else 0.0
        np.testing.assert_allclose(d_est, (tau - est[:, 0]) @ model.K[j].T + nxt, atol=1e-10)
    # Lumped disturbance of eq. (2)-(3): M-hat^-1 (tau* - dM qdd - dC v - dG).
    Ma = model.actual.mass(q)
    tau_bar = model.tau_star(t) - (
        ((Ma - Mh) @ qdd[:, :, None])[:, :, 0] + model.actual.bias(q, v) - model.nominal.bias(q, v)
    )
    np.testing.assert_allclose(tau, np.linalg.solve(Mh, tau_bar[:, :, None])[:, :, 0], atol=1e-10)


def test_exact_model_gives_zero_estimate_and_the_designed_acceleration():
    # actual == nominal and tau* = 0: the lumped disturbance is zero, the
    # HODO starts at zero error, so tau-hat stays 0, and by eq. (11) qdd =
    # f + g u = -kappa v - k1 s - k2 sat(s / boundary_layer).
    s = letter_scenario()
    for f in s.followers:
        f.actual = ArmParameters(**vars(f.nominal))
        f.disturbance = [[], []]
    model = ReferenceModel(s)
    rng = np.random.default_rng(4)
    y = np.concatenate((rng.uniform(-2, 2, 16), np.zeros(24)))
    q, v, _ = model.unpack(y)
    y[16:] = -(v @ model.K_stacked_T).ravel()  # z_j = -K_j v: all estimates 0
    dy = model.rhs(0.4, y)
    sl = model.sliding_surface(0.4, q, v)
    expected = -0.1 * v - 0.9 * sl - 1.2 * np.clip(sl / 0.05, -1, 1)
    np.testing.assert_allclose(dy[8:16].reshape(4, 2), expected, atol=1e-12)
    ref = simulate_reference(s, np.linspace(0, 2.0, 21))
    np.testing.assert_allclose(ref["tau_hat"], 0.0, atol=1e-8)


# --------------------------------------------------- Drake vs the reference

CASES = {
    "letter_4_followers_5s": (letter_scenario, 5.0),
    "custom_2_followers_3s": (two_follower_scenario, 3.0),
}


@pytest.fixture(scope="module", params=list(CASES))
def comparison(request):
    make, t_final = CASES[request.param]
    scenario = make()
    result = run(scenario, t_final=t_final)
    reference = simulate_reference(scenario, result.t) if result.t.size else None
    return result, reference, t_final


def test_drake_run_completes(comparison):
    result, _, t_final = comparison
    assert result.complete, result.reason
    assert result.t[0] == 0.0
    assert result.t[-1] == pytest.approx(t_final)
    assert result.t.shape[0] == round(t_final / 0.01) + 1


@pytest.mark.parametrize("key", ["q", "v", "tau_hat"])
def test_drake_matches_reference(comparison, key):
    result, reference, _ = comparison
    assert result.complete, result.reason
    drake = getattr(result, key)
    assert drake.shape == reference[key].shape
    np.testing.assert_allclose(drake, reference[key], rtol=0, atol=ATOL[key])
