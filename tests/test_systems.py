"""Each LeafSystem (and small Diagram) on its own: fixed inputs, outputs,
forced updates, witness values, and events in tiny diagrams."""

import functools
import math
import re

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_el import arms, laws, observer_laws
from drake_el.errors import TriggerLawError, ZenoError
from drake_el.graph import CommunicationGraph
from drake_el.scenario import (
    ArmParameters,
    ControllerConfig,
    LeaderConfig,
    ScenarioError,
    Sinusoid,
    trigger_config,
)
from drake_el.simulate import set_witness_isolation
from drake_el.systems.controller import make_controller as build_controller
from drake_el.systems.controller import (
    zeno_detection_possible,
)
from drake_el.systems.graph_mux import GraphMux
from drake_el.systems.monitors import LumpedDisturbanceMonitor
from drake_el.systems.observer import HighOrderDisturbanceObserver
from drake_el.systems.observer import make_observer as new_observer
from drake_el.systems.sources import ExternalDisturbance, LeaderTrajectory, disturbance_value

MODEL = arms.TwoLinkNominalModel(ArmParameters())
GAINS = [20 * np.eye(2), 100 * np.eye(2), 50 * np.eye(2)]
X = np.array([-1.1, 1.1, -0.8, 0.8])
U = np.array([3.0, -1.0])


def test_leader_outputs():
    leader = LeaderTrajectory(LeaderConfig(offset=[0.5, 0.0]))
    ctx = leader.CreateDefaultContext()
    t = 0.7
    ctx.SetTime(t)
    np.testing.assert_allclose(
        leader.GetOutputPort("position").Eval(ctx), [np.sin(t) + 0.5, np.cos(t)], atol=1e-15
    )
    np.testing.assert_allclose(leader.GetOutputPort("velocity").Eval(ctx), [np.cos(t), -np.sin(t)])
    np.testing.assert_allclose(
        leader.GetOutputPort("acceleration").Eval(ctx), [-np.sin(t), -np.cos(t)]
    )


@pytest.mark.parametrize(
    "terms",
    [
        [[Sinusoid(0.1, 0.3, 0.0), Sinusoid(0.04, 0.6, np.pi / 2)], [Sinusoid(0.2, 0.5, 0.0)]],
        [[], []],
    ],
)
def test_external_disturbance(terms):
    dist = ExternalDisturbance(terms)
    ctx = dist.CreateDefaultContext()
    for t in (0.0, 1.3, 17.0):
        ctx.SetTime(t)
        np.testing.assert_allclose(
            dist.GetOutputPort("tau_star").Eval(ctx), disturbance_value(terms, t)[0], atol=1e-15
        )


@pytest.mark.parametrize("n", [2, np.int64(2), np.uint8(2)])  # numpy ints as replace() takes
def test_graph_mux_gives_eq7(n):
    A = np.array([[0, 0, 1.0], [2.0, 0, 0], [0, 0.5, 0]])
    b = np.array([1.0, 0, 0])
    mux = GraphMux(CommunicationGraph(A, b), n)
    ctx = mux.CreateDefaultContext()
    rng = np.random.default_rng(3)
    x = rng.normal(size=(3, 4))
    x0 = rng.normal(size=4)
    for i in range(3):
        mux.GetInputPort(f"follower{i + 1}/state").FixValue(ctx, x[i])
    mux.GetInputPort("leader_position").FixValue(ctx, x0[:2])
    mux.GetInputPort("leader_velocity").FixValue(ctx, x0[2:])
    r1, r2 = laws.local_differences(A, b, x[:, :2], x[:, 2:], x0[:2], x0[2:])
    for i in range(3):
        out = mux.GetOutputPort(f"follower{i + 1}/local_differences").Eval(ctx)
        np.testing.assert_allclose(out, np.concatenate([r1[i], r2[i]]), atol=1e-14)


# ------------------------------------------------------------------ observer


def make_observer(period=0.001, gains=GAINS):
    obs = new_observer(MODEL, gains, period, initial_velocity=X[2:])
    ctx = obs.CreateDefaultContext()
    obs.get_state_input_port().FixValue(ctx, X)
    obs.get_control_input_port().FixValue(ctx, U)
    return obs, ctx


@pytest.mark.parametrize("period", [0.001, 0.0])
def test_observer_starts_at_zero_estimate(period):
    obs, ctx = make_observer(period)
    np.testing.assert_allclose(obs.get_all_estimates_output_port().Eval(ctx), 0, atol=1e-14)
    np.testing.assert_allclose(obs.get_disturbance_estimate_output_port().Eval(ctx), 0, atol=1e-14)


def test_observer_output_from_state():
    obs, ctx = make_observer()
    z = np.arange(6.0)
    ctx.SetDiscreteState(0, z)
    expected = observer_laws.observer_estimates(z, X[2:], GAINS)
    np.testing.assert_allclose(obs.get_all_estimates_output_port().Eval(ctx), expected)
    np.testing.assert_allclose(obs.get_disturbance_estimate_output_port().Eval(ctx), expected[:2])


def test_observer_forced_update_is_forward_euler_of_eq5():
    obs, ctx = make_observer(period=0.002)
    z = np.array([0.1, -0.2, 0.3, 0.0, 1.0, 2.0])
    ctx.SetDiscreteState(0, z)
    accel = MODEL.nominal_acceleration(X[:2], X[2:], U)
    expected = z + 0.002 * observer_laws.observer_rates(z, X[2:], accel, GAINS)
    np.testing.assert_allclose(_forced_observer_update(obs, ctx), expected, rtol=1e-14)


def _forced_observer_update(obs, ctx) -> np.ndarray:
    """z after one zero-order-hold update (an unrestricted update of the
    discrete z, so that checks at the same instant see its estimate)."""
    state = ctx.Clone().get_mutable_state()
    obs.CalcForcedUnrestrictedUpdate(ctx, state)
    return state.get_discrete_state().get_value(0).copy()


def test_continuous_observer_derivatives():
    obs, ctx = make_observer(period=0.0, gains=GAINS[:2])
    z = np.array([0.1, -0.2, 0.3, 0.4])
    ctx.SetContinuousState(z)
    accel = MODEL.nominal_acceleration(X[:2], X[2:], U)
    derivs = obs.EvalTimeDerivatives(ctx).CopyToVector()
    np.testing.assert_allclose(derivs, observer_laws.observer_rates(z, X[2:], accel, GAINS[:2]))


def test_observer_has_no_feedthrough_from_control():
    obs, _ = make_observer()
    assert not obs.HasDirectFeedthrough(
        obs.get_control_input_port().get_index(),
        obs.get_disturbance_estimate_output_port().get_index(),
    )


# ---------------------------------------------------------------- controller


def make_controller(mode="witness", switching="sign", min_interval=0.0, **trigger):
    ctl_cfg = ControllerConfig(switching=switching)
    if mode != "continuous":  # a continuous trigger has no events, no min_interval
        trigger["min_interval"] = min_interval
    trg = trigger_config(mode=mode, **trigger)
    ctl = build_controller(
        model=MODEL, controller=ctl_cfg, trigger=trg, trigger_gain=18.0, label="f1"
    )
    ctx = ctl.CreateDefaultContext()
    return ctl, ctx


def fix_controller_inputs(ctl, ctx, x=X, local=(0.2, -0.1, 0.3, 0.4), tau_hat=(0.05, -0.02)):
    ctl.get_state_input_port().FixValue(ctx, np.asarray(x))
    ctl.get_local_differences_input_port().FixValue(ctx, np.asarray(local))
    ctl.get_disturbance_estimate_input_port().FixValue(ctx, np.asarray(tau_hat))


def forced_sample(ctl, ctx):
    """Runs the controller's forced unrestricted update (a re-sample) on ctx."""
    scratch = ctx.Clone()
    ctl.CalcForcedUnrestrictedUpdate(ctx, scratch.get_mutable_state())
    ctx.SetDiscreteState(scratch.get_discrete_state())


def expected_terms(x, local, tau_hat, switching="sign"):
    q, v = x[:2], x[2:]
    s = laws.sliding_surface(np.asarray(local[:2]), np.asarray(local[2:]), 0.1)
    M, bias = MODEL.mass_and_bias(q, v)
    sw = laws.switching_term(s, switching, 0.05)
    return laws.held_terms(M, v, s, sw, bias, np.asarray(tau_hat)), s


def test_controller_forced_update_samples_eq11():
    ctl, ctx = make_controller()
    local, tau_hat = (0.2, -0.1, 0.3, 0.4), (0.05, -0.02)
    fix_controller_inputs(ctl, ctx, X, local, tau_hat)
    ctx.SetTime(1.5)
    forced_sample(ctl, ctx)
    held, _ = expected_terms(X, local, tau_hat)
    # Eq. (11) directly: u = M(-kappa v - k1 s - k2 sign s - f - tau-hat).
    q, v = X[:2], X[2:]
    M = MODEL.mass_matrix(q)
    s = np.array([0.3 + 0.1 * 0.2, 0.4 - 0.1 * 0.1])
    u = M @ (-0.1 * v - 0.9 * s - 1.2 * np.sign(s) - MODEL.f(q, v) - np.array(tau_hat))
    np.testing.assert_allclose(ctl.get_control_output_port().Eval(ctx), u, rtol=1e-12)
    held_group = ctl.discrete_state_index("held")
    np.testing.assert_allclose(ctx.get_discrete_state(held_group).value(), held)
    np.testing.assert_allclose(ctl.get_trigger_output_port().Eval(ctx), [1.5, 1.0, 1.5])
    # Right after a sample every error is zero: h = -sigma/2 |s| - a e^{-ct}.
    h = ctl.get_trigger_function_output_port().Eval(ctx)[0]
    np.testing.assert_allclose(h, -0.15 * np.linalg.norm(s) - np.exp(-0.75), rtol=1e-12)


def test_controller_witness_value_on_both_sides():
    ctl, ctx = make_controller()
    fix_controller_inputs(ctl, ctx)
    forced_sample(ctl, ctx)
    assert len(ctl.GetWitnessFunctions(ctx)) == 1
    assert ctl._guard(ctx) < 0  # no error yet
    # Move the velocity: e_i1, e_i2 grow; far enough, h >= 0.
    fix_controller_inputs(ctl, ctx, x=X + [0, 0, 0.5, 0.5], local=(0.2, -0.1, 0.8, 0.9))
    assert ctl._guard(ctx) > 0
    held = ctx.get_discrete_state(ctl.discrete_state_index("held")).value()
    current, s = expected_terms(X + [0, 0, 0.5, 0.5], (0.2, -0.1, 0.8, 0.9), (0.05, -0.02))
    np.testing.assert_allclose(
        ctl._guard(ctx), laws.trigger_function(held, current, s, 0.0, ctl.params), rtol=1e-12
    )


@pytest.mark.parametrize(
    "t_last, min_interval, period, end",
    [
        (0.0, 0.01, 0.001, 0.01),
        (0.0123, 0.001, 0.001, 0.014),
        (0.5, 0.0025, 0.001, 0.503),
        (0.0, 0.001, 1.0e7, 1.0e7),  # checks far apart: the blackout lasts until one
    ],
)
def test_blackout_ends_on_the_check_grid(t_last, min_interval, period, end):
    ctl, _ = make_controller(min_interval=min_interval, period=period)
    np.testing.assert_allclose(ctl.blackout_end(t_last), end, rtol=1e-12)


def test_controller_blackout_makes_guard_negative():
    ctl, ctx = make_controller(min_interval=0.01)
    fix_controller_inputs(ctl, ctx, x=X + [0, 0, 0.5, 0.5], local=(0.2, -0.1, 0.8, 0.9))
    trigger = ctl.discrete_state_index("trigger")
    ctx.SetDiscreteState(trigger, [0.0, 0.0, 0.009])  # last event at t = 0, last check 9 ms
    for t in (0.005, 0.01, 0.0101):  # silent until the check at 10 ms has run
        ctx.SetTime(t)
        assert ctl._guard(ctx) < 0
    ctx.SetDiscreteState(trigger, [0.0, 0.0, 0.01])
    assert ctl._guard(ctx) > 0
    # The periodic check (the system's one periodic update): nothing at
    # t < 0.01 (but it records itself), an event at t = 0.01.
    ctx.SetDiscreteState(trigger, [0.0, 0.0, 0.0])
    ctx.SetTime(0.009)
    updated = ctl.EvalUniquePeriodicDiscreteUpdate(ctx)
    np.testing.assert_allclose(updated.get_vector(trigger).value(), [0.0, 0.0, 0.009])
    ctx.SetTime(0.01)
    updated = ctl.EvalUniquePeriodicDiscreteUpdate(ctx)
    np.testing.assert_allclose(updated.get_vector(trigger).value(), [0.01, 1.0, 0.01])
    current, _ = expected_terms(X + [0, 0, 0.5, 0.5], (0.2, -0.1, 0.8, 0.9), (0.05, -0.02))
    np.testing.assert_allclose(
        updated.get_vector(ctl.discrete_state_index("held")).value(), current
    )


def test_controller_state_groups_by_name():
    ctl, ctx = make_controller()
    sizes = {
        g: ctx.get_discrete_state(ctl.discrete_state_index(g)).size()
        for g in ("held", "u", "trigger", "recent")
    }
    assert sizes == {"held": 10, "u": 2, "trigger": 3, "recent": 20}
    with pytest.raises(ValueError, match="group: 'z' is not one of held, u, trigger, recent"):
        ctl.discrete_state_index("z")


def test_controller_continuous_mode_has_no_hold():
    ctl, ctx = make_controller(mode="continuous", switching="saturation")
    # s inside the boundary layer on joint 1 (sat = 0.6), outside on joint 2
    local, tau_hat = (0.2, -0.1, 0.01, -0.09), (0.05, -0.02)
    fix_controller_inputs(ctl, ctx, X, local, tau_hat)
    # Eq. (11) written out on the current values, sat(s / 0.05) for sign(s).
    q, v = X[:2], X[2:]
    s = np.array([0.01 + 0.1 * 0.2, -0.09 - 0.1 * 0.1])
    sat = np.clip(s / 0.05, -1.0, 1.0)
    np.testing.assert_allclose(sat, [0.6, -1.0])
    u = MODEL.mass_matrix(q) @ (-0.1 * v - 0.9 * s - 1.2 * sat - MODEL.f(q, v) - np.array(tau_hat))
    np.testing.assert_allclose(ctl.get_control_output_port().Eval(ctx), u, rtol=1e-12)
    assert ctl.GetWitnessFunctions(ctx) == []


def test_controller_zeno_detection_raises():
    ctl, ctx = make_controller(zeno_events=3, zeno_window=1e-3)
    fix_controller_inputs(ctl, ctx)
    for k, t in enumerate([0.1, 0.1001, 0.1002]):
        ctx.SetTime(t)
        if k < 2:
            forced_sample(ctl, ctx)
        else:
            with pytest.raises(ZenoError, match="f1 asked for 3 events .* 2 recorded"):
                forced_sample(ctl, ctx)


@pytest.mark.parametrize(
    "mode, min_interval, period, events, window, possible",
    [
        ("witness", 0.0, 0.001, 20, 0.001, True),  # the letter as written
        ("witness", 0.001, 0.001, 20, 0.001, False),  # the default: >= 19 ms apart
        ("witness", 0.0005, 0.001, 3, 0.001, True),  # 2 x 0.5 ms: at the margin
        ("witness", 0.0004, 0.001, 3, 0.001, True),
        ("periodic", 0.0, 0.001, 20, 0.001, False),  # one event per check at most
        ("periodic", 0.0, 0.001, 3, 0.01, True),
        ("periodic", 0.0, 0.01, 3, 0.01, False),
    ],
)
def test_zeno_detection_possible(mode, min_interval, period, events, window, possible):
    trg = trigger_config(
        mode=mode, min_interval=min_interval, period=period, zeno_events=events, zeno_window=window
    )
    assert zeno_detection_possible(trg) is possible


def test_controller_without_possible_zeno_keeps_no_event_record():
    ctl, ctx = make_controller(min_interval=0.001)  # 20 events >= 19 ms apart
    fix_controller_inputs(ctl, ctx)
    for t in (0.1, 0.1001, 0.1002):  # forced events ignore the blackout
        ctx.SetTime(t)
        forced_sample(ctl, ctx)
    assert np.all(ctx.get_discrete_state(ctl.discrete_state_index("recent")).value() == -np.inf)
    np.testing.assert_allclose(ctl.get_trigger_output_port().Eval(ctx), [0.1002, 3.0, 0.1002])


def _tiny_loop(ctl, local_traj, t_final, accuracy=1e-6, fixed_step=False):
    """Controller fed by constant state and tau-hat and a given trajectory of
    local differences; an Integrator gives the simulator continuous state
    (RK3, error controlled or in fixed steps of 0.01 s)."""
    builder = DiagramBuilder()
    builder.AddSystem(ctl)
    state = builder.AddSystem(ConstantVectorSource(X))
    tau = builder.AddSystem(ConstantVectorSource(np.array([0.05, -0.02])))
    local = builder.AddSystem(TrajectorySource(local_traj))
    integ = builder.AddSystem(Integrator(1))
    one = builder.AddSystem(ConstantVectorSource(np.ones(1)))
    builder.Connect(one.get_output_port(), integ.get_input_port())
    builder.Connect(state.get_output_port(), ctl.get_state_input_port())
    builder.Connect(tau.get_output_port(), ctl.get_disturbance_estimate_input_port())
    builder.Connect(local.get_output_port(), ctl.get_local_differences_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.get_mutable_integrator().set_maximum_step_size(0.01)
    if fixed_step:
        sim.get_mutable_integrator().set_fixed_step_mode(True)
    else:
        sim.get_mutable_integrator().set_target_accuracy(accuracy)
    # As drake_el.simulate.make_simulator does: isolation to `accuracy` seconds.
    set_witness_isolation(sim, accuracy)
    sim.AdvanceTo(t_final)
    return ctl.get_trigger_output_port().Eval(ctl.GetMyContextFromRoot(sim.get_context()))


@pytest.mark.parametrize("fixed_step", [False, True])
def test_witness_event_fires_when_h_reaches_zero(fixed_step):
    # s(t) = s0 + d t with |s| > boundary layer: sat(s) is constant, e_i3 = 0,
    # and h(t) = gain k1 |M d| t - sigma/2 |s0 + d t| - a e^{-c t} (eq. (10)).
    ctl, _ = make_controller(switching="saturation")
    s0, d = np.array([0.3, 0.4]), np.array([0.2, 0.1])
    traj = PiecewisePolynomial.FirstOrderHold(
        [0.0, 10.0], np.column_stack([np.r_[0, 0, s0], np.r_[0, 0, s0 + 10 * d]])
    )
    M = MODEL.mass_matrix(X[:2])
    p = ctl.params

    def h(t):
        return (
            p.gain * p.k1 * np.linalg.norm(M @ d) * t
            - 0.5 * p.sigma * np.linalg.norm(s0 + d * t)
            - p.a * np.exp(-p.c * t)
        )

    lo, hi = 0.0, 5.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if h(mid) < 0 else (lo, mid)
    t_star = 0.5 * (lo + hi)
    assert 0.01 < t_star < 1.0
    t_k, count, _ = _tiny_loop(ctl, traj, t_star + 0.5 * t_star * 0.05, fixed_step=fixed_step)
    assert count == 1
    # Found to within simulation.accuracy (1e-6 s), after the crossing.
    assert t_star - 1e-12 <= t_k <= t_star + 1e-6


def test_periodic_checks_only_on_the_grid():
    ctl, _ = make_controller(mode="periodic", switching="saturation", period=0.01)
    s0, d = np.array([0.3, 0.4]), np.array([0.2, 0.1])
    traj = PiecewisePolynomial.FirstOrderHold(
        [0.0, 10.0], np.column_stack([np.r_[0, 0, s0], np.r_[0, 0, s0 + 10 * d]])
    )
    t_k, count, _ = _tiny_loop(ctl, traj, 2.0)
    assert count >= 1
    np.testing.assert_allclose(t_k / 0.01, np.round(t_k / 0.01), atol=1e-9)


def _error_law(threshold):
    """A user's trigger law: an event when the held terms of eq. (9) are
    ``threshold`` away from the current ones (Euclidean norm)."""

    def error_norm_law(held, current, s, t, params):
        return float(np.linalg.norm(held - current)) - threshold

    return error_norm_law


@pytest.mark.parametrize("mode", ["witness", "periodic"])
def test_custom_trigger_law_replaces_eq10(mode):
    # s(t) = s0 + d t outside the boundary layer: of the held terms only
    # M s moves, so |held - current| = |M d| (t - t_k) and the law fires
    # every t* = threshold / |M d| (witness: found to within the accuracy;
    # periodic: at the first check at or after it).
    ctl_cfg = ControllerConfig(switching="saturation")
    period = 0.01
    trg = trigger_config(mode=mode, min_interval=0.0, period=period)
    threshold = 0.05
    ctl = build_controller(
        model=MODEL,
        controller=ctl_cfg,
        trigger=trg,
        trigger_gain=18.0,
        label="f1",
        trigger_law=_error_law(threshold),
    )
    s0, d = np.array([0.3, 0.4]), np.array([0.2, 0.1])
    traj = PiecewisePolynomial.FirstOrderHold(
        [0.0, 10.0], np.column_stack([np.r_[0, 0, s0], np.r_[0, 0, s0 + 10 * d]])
    )
    t_star = threshold / np.linalg.norm(MODEL.mass_matrix(X[:2]) @ d)
    assert 0.05 < t_star < 0.5
    t_k, count, _ = _tiny_loop(ctl, traj, 2.5 * t_star)
    assert count == 2
    if mode == "witness":
        assert 2 * t_star - 1e-12 <= t_k <= 2 * t_star + 2e-6
    else:
        first = period * np.ceil(t_star / period)
        np.testing.assert_allclose(t_k, first + period * np.ceil(t_star / period), atol=1e-9)


@pytest.mark.parametrize(
    "law, fragment",
    [
        (lambda *args: float("nan"), "returned nan at t = 0.25 s; expected a finite number"),
        (lambda *args: np.zeros(2), "returned array"),
        (lambda *args: True, "returned True"),
        (lambda *args: np.bool_(False), "returned np.False_"),
        (lambda *args: "0", "returned '0'"),
        (lambda *args: 10**400, "returned 1000000"),
        (lambda *args: None, "returned None"),
        (lambda *args: 1 / 0, "raised ZeroDivisionError at t = 0.25 s: division by zero"),
        (lambda held, current, s, t, p: held.sum() + current.fill(0.0), "raised ValueError"),
    ],
)
def test_custom_trigger_law_must_return_a_finite_number(law, fragment):
    ctl = build_controller(
        model=MODEL,
        controller=ControllerConfig(),
        trigger=trigger_config(),
        trigger_gain=18.0,
        label="f3",
        trigger_law=law,
    )
    ctx = ctl.CreateDefaultContext()
    fix_controller_inputs(ctl, ctx)
    ctx.SetTime(0.25)
    with pytest.raises(TriggerLawError, match=re.escape(fragment)) as info:
        ctl.get_trigger_function_output_port().Eval(ctx)
    assert str(info.value).startswith("f3: the trigger law ")
    assert "<lambda> r" in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("value", [np.float32(-0.5), np.array(-0.5), -1, np.int64(-2)])
def test_custom_trigger_law_may_return_any_real_scalar(value):
    ctl = build_controller(
        model=MODEL,
        controller=ControllerConfig(),
        trigger=trigger_config(),
        trigger_gain=18.0,
        trigger_law=lambda *args: value,
    )
    ctx = ctl.CreateDefaultContext()
    fix_controller_inputs(ctl, ctx)
    assert ctl.get_trigger_function_output_port().Eval(ctx)[0] == float(value)


@pytest.mark.parametrize(
    "law, fragment",
    [
        (lambda held, current, s, t: 0.0, "cannot be called as h(held, current, s, t, params)"),
        (lambda: 0.0, "cannot be called as h(held, current, s, t, params)"),
    ],
)
def test_a_trigger_law_with_the_wrong_signature_is_refused_at_once(law, fragment):
    with pytest.raises(ScenarioError, match=re.escape(fragment)):
        build_controller(
            model=MODEL,
            controller=ControllerConfig(),
            trigger=trigger_config(),
            trigger_gain=18.0,
            trigger_law=law,
        )


def test_a_trigger_law_cannot_change_the_sample():
    """The arrays a law receives are read-only views: changing them in place
    is an error, never a silently different sample."""

    def in_place(held, current, s, t, params):
        current -= held
        return 1.0

    ctl = build_controller(
        model=MODEL,
        controller=ControllerConfig(),
        trigger=trigger_config(min_interval=0.0),
        trigger_gain=18.0,
        trigger_law=in_place,
    )
    ctx = ctl.CreateDefaultContext()
    fix_controller_inputs(ctl, ctx)
    ctx.SetTime(0.001)
    with pytest.raises(TriggerLawError, match="in_place raised ValueError at t = 0.001 s"):
        ctl.EvalUniquePeriodicDiscreteUpdate(ctx)


def test_no_event_at_the_instant_of_the_last_sample():
    """A law already >= 0 right after a sample (eq. (10) never is) counts
    no event at that same instant (the check there takes the initial sample
    again, see the next test): with min_interval 0 the first check event
    comes one period after the initial sample, not at t = 0."""
    ctl = build_controller(
        model=MODEL,
        controller=ControllerConfig(),
        trigger=trigger_config(mode="periodic", min_interval=0.0),
        trigger_gain=18.0,
        trigger_law=lambda *args: 1.0,
    )
    ctx = ctl.CreateDefaultContext()
    fix_controller_inputs(ctl, ctx)
    trigger = ctl.discrete_state_index("trigger")
    ctx.SetDiscreteState(trigger, [0.0, 0.0, 0.0])
    updated = ctl.EvalUniquePeriodicDiscreteUpdate(ctx)
    np.testing.assert_allclose(updated.get_vector(trigger).value(), [0.0, 0.0, 0.0])
    ctx.SetTime(0.001)
    updated = ctl.EvalUniquePeriodicDiscreteUpdate(ctx)
    np.testing.assert_allclose(updated.get_vector(trigger).value(), [0.001, 1.0, 0.001])


@pytest.mark.parametrize("mode", ["witness", "periodic"])
@pytest.mark.parametrize("min_interval", [0.0, 0.001])
@pytest.mark.parametrize(
    "t0, t_check, events_before",
    [
        (0.0, 0.0, 0.0),  # a simulation from t = 0
        (0.009, 9 * 0.001, 0.0),  # 0.009 != 9 * 0.001 (Drake's grid) by a rounding
        (0.05, 0.05, 7.0),  # a second initialization: events counted before
    ],
)
def test_the_first_check_at_the_initial_sample_takes_it_again(
    mode, min_interval, t0, t_check, events_before
):
    """At the initial sample's instant, the first check since initialization
    samples again, with the inputs of now (in a diagram: the estimate of the
    observer's update due at that instant), and counts no event; a later
    check at t_k (after an event there) does nothing (as above)."""
    ctl, ctx = make_controller(mode=mode, min_interval=min_interval)
    local, tau_hat = (0.2, -0.1, 0.3, 0.4), (0.05, -0.02)
    fix_controller_inputs(ctl, ctx, X, local, (0.0, 0.0))
    trigger = ctl.discrete_state_index("trigger")
    ctx.SetDiscreteState(trigger, [0.0, events_before, 0.0])
    ctx.SetTime(t0)
    ctl.ExecuteInitializationEvents(ctx)
    held_group, u_group = ctl.discrete_state_index("held"), ctl.discrete_state_index("u")
    first = ctx.get_discrete_state(held_group).value().copy()
    np.testing.assert_allclose(first, expected_terms(X, local, (0.0, 0.0))[0])
    np.testing.assert_array_equal(
        ctx.get_discrete_state(trigger).value(), [t0, events_before, -np.inf]
    )
    ctl.get_disturbance_estimate_input_port().FixValue(ctx, np.asarray(tau_hat))
    ctx.SetTime(t_check)
    updated = ctl.EvalUniquePeriodicDiscreteUpdate(ctx)
    again = expected_terms(X, local, tau_hat)[0]
    np.testing.assert_allclose(updated.get_vector(held_group).value(), again, rtol=1e-14)
    np.testing.assert_allclose(
        updated.get_vector(u_group).value(), ctl._control_gain @ again, rtol=1e-14
    )
    np.testing.assert_array_equal(
        updated.get_vector(trigger).value(), [t_check, events_before, t_check]
    )
    # An event at t_k = t_check, then a check at that instant: no re-sample.
    ctx.SetDiscreteState(trigger, [t_check, events_before + 1, t_check])
    updated = ctl.EvalUniquePeriodicDiscreteUpdate(ctx)
    np.testing.assert_array_equal(updated.get_vector(held_group).value(), first)


def test_custom_trigger_law_is_given_eq9_terms_and_parameters():
    seen = []

    def spy(held, current, s, t, params):
        seen.append((held.copy(), current.copy(), s.copy(), t, params))
        return -1.0

    ctl = build_controller(
        model=MODEL,
        controller=ControllerConfig(),
        trigger=trigger_config(),
        trigger_gain=18.0,
        label="f1",
        trigger_law=spy,
    )
    ctx = ctl.CreateDefaultContext()
    local, tau_hat = (0.2, -0.1, 0.3, 0.4), (0.05, -0.02)
    fix_controller_inputs(ctl, ctx, X, local, tau_hat)
    forced_sample(ctl, ctx)
    ctx.SetTime(0.5)
    fix_controller_inputs(ctl, ctx, X + [0, 0, 0.1, 0.0], local, tau_hat)
    assert ctl.get_trigger_function_output_port().Eval(ctx)[0] == -1.0
    held, current, s, t, params = seen[-1]
    np.testing.assert_allclose(held, expected_terms(X, local, tau_hat)[0], rtol=1e-12)
    expected_current, expected_s = expected_terms(X + [0, 0, 0.1, 0.0], local, tau_hat)
    np.testing.assert_allclose(current, expected_current, rtol=1e-12)
    np.testing.assert_allclose(s, expected_s, rtol=1e-12)
    assert t == 0.5 and params is ctl.params


def test_controller_refuses_a_trigger_law_that_is_not_a_function():
    with pytest.raises(ScenarioError, match="trigger_law: expected a function"):
        build_controller(
            model=MODEL,
            controller=ControllerConfig(),
            trigger=trigger_config(),
            trigger_gain=18.0,
            trigger_law=0.3,
        )


def test_controller_refuses_a_trigger_law_in_continuous_mode():
    with pytest.raises(ScenarioError, match="trigger_law: trigger.mode is continuous"):
        build_controller(
            model=MODEL,
            controller=ControllerConfig(switching="saturation"),
            trigger=trigger_config(mode="continuous"),
            trigger_gain=18.0,
            trigger_law=lambda *args: 0.0,
        )


def test_lumped_disturbance_monitor():
    mon = LumpedDisturbanceMonitor(MODEL)
    ctx = mon.CreateDefaultContext()
    qdd = np.array([0.7, -0.3])
    mon.get_state_input_port().FixValue(ctx, X)
    mon.get_acceleration_input_port().FixValue(ctx, qdd)
    mon.get_control_input_port().FixValue(ctx, U)
    np.testing.assert_allclose(
        mon.get_lumped_disturbance_output_port().Eval(ctx),
        qdd - MODEL.nominal_acceleration(X[:2], X[2:], U),
    )


@pytest.mark.parametrize(
    "gains, fragment",
    [
        ([], "at least one gain"),
        ([20 * np.eye(2), 100 * np.eye(2), -50 * np.eye(2)], "not Hurwitz"),
        ([np.ones((3, 3))], "2 x 2"),
        ([np.nan], "finite"),
        (20.0, "gains: expected a list of gains (one per order), got 20.0"),
        ("20", "gains: expected a list of gains"),
        # A mapping has a len: its keys were taken as the gains.
        ({20.0: "x"}, "gains: expected a list of gains (one per order), got {20.0: 'x'}"),
        ({20.0}, "gains: expected a list of gains (one per order), got {20.0}"),
        (iter([20.0]), "gains: expected a list of gains (one per order), got <list_itera"),
        (np.array(20.0), "gains: expected a list of gains (one per order), got array(20.)"),
        ([10**5000], "gains[0]: expected a finite scalar or 2 x 2 matrix, got an integer of more"),
        (["a"], "gains[0]: expected a finite scalar or 2 x 2 matrix, got 'a'"),
        ([1j], "gains[0]: expected a finite scalar"),
        ([True], "gains[0]: expected a finite scalar or 2 x 2 matrix, got True"),
        ([10**400], "gains[0]: expected a finite scalar or 2 x 2 matrix, got 1000"),
        # Hurwitz, but the 1 ms forward-Euler step is not stable:
        ([2500.0], "spectral radius of I + T A_i = 1.5 >= 1"),
        ([[[1.0, 100.0], [-100.0, 1.0]]], "spectral radius of I + T A_i = 1.004 >= 1"),
    ],
)
def test_observer_refuses_bad_gains(gains, fragment):
    with pytest.raises(ValueError, match=re.escape(fragment)) as info:
        new_observer(MODEL, gains, 0.001)
    assert "\n" not in str(info.value) and len(str(info.value)) < 300


def test_observer_stability_of_the_euler_step_depends_on_the_period():
    """K = 2500: |1 - T K| is 1.5 at 1 ms, 0.75 at 0.1 ms; the continuous
    observer only needs A_i Hurwitz."""
    np.testing.assert_allclose(
        observer_laws.observer_step_spectral_radius([2500.0 * np.eye(2)], 1e-3), 1.5
    )
    np.testing.assert_allclose(
        observer_laws.observer_step_spectral_radius([2500.0 * np.eye(2)], 1e-4), 0.75
    )
    new_observer(MODEL, [2500.0], 1e-4)
    new_observer(MODEL, [2500.0], 0.0)
    with pytest.raises(ValueError, match="model: expected a nominal model"):
        new_observer(None, [20.0], 1e-3)


def test_observer_takes_its_gains_as_a_list_a_tuple_or_an_array():
    """The same observer from each (an (m, n, n) array is m gains)."""
    expected = new_observer(MODEL, GAINS, 0.001).estimate_matrix()
    for gains in (tuple(GAINS), np.array(GAINS)):
        obs = new_observer(MODEL, gains, 0.001)
        np.testing.assert_array_equal(obs.estimate_matrix(), expected)


def test_observer_accepts_scalar_gains():
    """A scalar k means k I: the same updates as the matrix gains."""
    scalar = new_observer(MODEL, [20.0, 100.0], 0.001)
    matrix = new_observer(MODEL, [20.0 * np.eye(2), 100.0 * np.eye(2)], 0.001)
    assert scalar.order == 2
    updates = []
    for obs in (scalar, matrix):
        ctx = obs.CreateDefaultContext()
        obs.get_state_input_port().FixValue(ctx, X)
        obs.get_control_input_port().FixValue(ctx, U)
        ctx.SetDiscreteState(0, np.array([0.1, -0.2, 0.3, 0.4]))
        updates.append(_forced_observer_update(obs, ctx))
    np.testing.assert_array_equal(updates[0], updates[1])
    assert np.abs(updates[0] - [0.1, -0.2, 0.3, 0.4]).max() > 1e-3  # it did update


def test_controller_refuses_bad_arguments():
    with pytest.raises(ValueError, match="trigger_gain"):
        build_controller(
            model=MODEL, controller=ControllerConfig(), trigger=trigger_config(), trigger_gain=-1.0
        )
    for gain in (np.int64(18), np.float32(18.0), 18):  # numpy numbers are numbers
        build_controller(
            model=MODEL, controller=ControllerConfig(), trigger=trigger_config(), trigger_gain=gain
        )
    with pytest.raises(ValueError, match="trigger.mode"):
        build_controller(
            model=MODEL,
            controller=ControllerConfig(),
            trigger=trigger_config(mode="often"),
            trigger_gain=18.0,
        )
    with pytest.raises(ScenarioError, match="unrestricted_update_at_every_check: expected True"):
        build_controller(
            model=MODEL,
            controller=ControllerConfig(),
            trigger=trigger_config(),
            trigger_gain=18.0,
            unrestricted_update_at_every_check=1,
        )


def test_period_zero_gives_the_continuous_observer_class():
    from drake_el.systems.observer import ContinuousHighOrderDisturbanceObserver

    discrete, _ = make_observer(period=0.001)
    continuous, _ = make_observer(period=0.0)
    assert type(discrete) is HighOrderDisturbanceObserver
    assert isinstance(continuous, ContinuousHighOrderDisturbanceObserver)
    assert continuous.num_continuous_states() == 6 and discrete.num_continuous_states() == 0


def _documented_ports(cls) -> tuple[list[str], list[str]]:
    """input_ports and output_ports of the class's ``.. pydrake_system::``."""
    doc = cls.__doc__
    assert ".. pydrake_system::" in doc, cls.__name__
    block = doc.split(".. pydrake_system::", 1)[1]
    ports = {"input_ports": [], "output_ports": []}
    current = None
    for line in block.splitlines()[1:]:
        text = line.strip()
        if not text:
            if current is not None and ports[current]:
                break
            continue
        if text.rstrip(":") in ports:
            current = text.rstrip(":")
        elif text.startswith("- ") and current is not None:
            ports[current].append(text[2:])
        elif not text.startswith("name:"):
            break
    return ports["input_ports"], ports["output_ports"]


def _declared_ports(system) -> tuple[list[str], list[str]]:
    return (
        [system.get_input_port(i).get_name() for i in range(system.num_input_ports())],
        [system.get_output_port(i).get_name() for i in range(system.num_output_ports())],
    )


@pytest.mark.parametrize(
    "make",
    [
        lambda: make_observer(period=0.001)[0],
        lambda: make_observer(period=0.0)[0],
        lambda: make_controller()[0],
        lambda: make_controller(mode="continuous")[0],
        lambda: make_controller(mode="dynamic")[0],
        lambda: LumpedDisturbanceMonitor(MODEL),
    ],
    ids=[
        "observer",
        "continuous_observer",
        "controller",
        "continuous_controller",
        "dynamic_controller",
        "monitor",
    ],
)
def test_port_diagrams_list_the_declared_ports_in_order(make):
    system = make()
    assert _documented_ports(type(system)) == _declared_ports(system)


@pytest.mark.parametrize(
    "make, fragment",
    [
        (lambda: make_controller(sigma=float("nan")), "trigger.sigma"),
        (lambda: make_controller(min_interval=-1.0), "trigger.min_interval"),
        (lambda: make_controller(period=0.0), "trigger.period"),
        (lambda: make_controller(zeno_events=0), "trigger.zeno_events"),
        (lambda: make_controller(zeno_events=-3), "trigger.zeno_events"),
        (lambda: make_controller(zeno_window=float("nan")), "trigger.zeno_window"),
        (
            lambda: build_controller(
                model=MODEL,
                controller=ControllerConfig(kappa=float("nan")),
                trigger=trigger_config(),
                trigger_gain=18.0,
            ),
            "controller.kappa",
        ),
        (
            lambda: build_controller(
                model=MODEL,
                controller=ControllerConfig(k1=float("inf")),
                trigger=trigger_config(),
                trigger_gain=18.0,
            ),
            "controller.k1",
        ),
        (
            lambda: build_controller(
                model=MODEL,
                controller=ControllerConfig(switching="saturation", boundary_layer=0.0),
                trigger=trigger_config(),
                trigger_gain=18.0,
            ),
            "controller.boundary_layer",
        ),
        (
            lambda: build_controller(
                model=MODEL,
                controller=ControllerConfig(),
                trigger=trigger_config(),
                trigger_gain="18",
            ),
            "trigger_gain",
        ),
        (
            lambda: new_observer(MODEL, GAINS, 0.001, initial_velocity=np.zeros(3)),
            "initial_velocity",
        ),
        (
            lambda: new_observer(MODEL, GAINS, 0.001, initial_velocity=[float("nan"), 0.0]),
            "initial_velocity",
        ),
        *[
            (
                lambda v=v: new_observer(MODEL, GAINS, 0.001, initial_velocity=v),
                f"initial_velocity: expected 2 finite numbers, got {shown}",
            )
            for v, shown in [
                ([1j, 0], "[1j, 0]"),
                ([10**400, 0], "[100000000000000000...0000000000000000000, 0]"),
                ([10**5000, 0], "a list holding an integer of more than 4300 digits"),
                ("ab", "'ab'"),
                (["1", "2"], "['1', '2']"),
                ([True, False], "[True, False]"),
                ([[0.0], [0.0, 1.0]], "[[0.0], [0.0, 1.0]]"),
                ({0: 1.0, 1: 2.0}, "{0: 1.0, 1: 2.0}"),
            ]
        ],
        (lambda: new_observer(MODEL, GAINS, "0.001"), "period"),
        (
            lambda: new_observer(MODEL, GAINS, 1e-300),
            "period: 1e-300 is neither 0 nor >= 1e-05",
        ),
        (lambda: LeaderTrajectory(LeaderConfig(amplitude=[1.0, 1.0, 1.0])), "leader.frequency"),
        (lambda: LeaderTrajectory(LeaderConfig(amplitude=[])), "leader.amplitude"),
        (
            lambda: LeaderTrajectory(LeaderConfig(amplitude=[float("nan"), 1.0])),
            "leader.amplitude[0]",
        ),
        (
            lambda: ExternalDisturbance([[Sinusoid(amplitude=float("nan"))], []]),
            "terms[0][0].amplitude",
        ),
        (
            lambda: ExternalDisturbance([[Sinusoid(frequency=float("inf"))], []]),
            "terms[0][0].frequency",
        ),
        (lambda: ExternalDisturbance([]), "terms"),
        (lambda: ExternalDisturbance([[]] * 8), "terms: expected 1 to 7 joints, got 8"),
        (lambda: GraphMux(CommunicationGraph([[0]], [1]), 0), "n: expected the number of joints"),
        (lambda: GraphMux(CommunicationGraph([[0]], [1]), -1), "n: expected"),
        (
            lambda: GraphMux(CommunicationGraph([[0]], [1]), 8),
            "n: expected the number of joints, an integer in [1, 7], got 8",
        ),
        (
            lambda: GraphMux(CommunicationGraph([[0]], [1]), 10**5000),
            "n: expected the number of joints, an integer in [1, 7], got an integer of more",
        ),
        (
            lambda: new_observer(MODEL, GAINS, 0.001, initial_velocity=np.array([[1.0], [2.0]])),
            "initial_velocity: expected 2 finite numbers, got array([[1.], [2.]])",
        ),
        (lambda: GraphMux([[0]], 2), "graph: expected a CommunicationGraph"),
        # the scenario's graph rules, for a graph built by hand
        (
            lambda: GraphMux(CommunicationGraph([[0, 1e7], [0, 0]], [1, 1]), 2),
            "graph.adjacency[0][1]: weight 10000000.0 (allowed: 0 or [1e-06, 1e+06])",
        ),
        (
            lambda: GraphMux(CommunicationGraph([[0, 0], [1e6, 0]], [1e-6, 0]), 2),
            "graph: Lemma 1: H = L + B is ill-conditioned (condition number 2e+12 > 1e+12)",
        ),
        # (s + 2)^11: Hurwitz, one order above the scenario's range
        (
            lambda: new_observer(MODEL, [math.comb(11, j) * 2.0**j for j in range(1, 12)], 0.0),
            "gains: 11 gains make an order-11 HODO; the order must be in [1, 10]",
        ),
        (
            lambda: GraphMux(CommunicationGraph([[0]], [1]), np.True_),
            "n: expected the number of joints, an integer in [1, 7], got np.True_",
        ),
        (
            lambda: GraphMux(CommunicationGraph([[0]], [1]), np.int64(0)),
            "n: expected the number of joints, an integer in [1, 7], got np.int64(0)",
        ),
        (
            lambda: GraphMux(CommunicationGraph([[0]], [1]), 2.0),
            "n: expected the number of joints, an integer in [1, 7], got 2.0",
        ),
        (
            lambda: arms.make_planar_arm(ArmParameters(masses=[-1.0, 1.0])),
            "params.masses[0]",
        ),
        (lambda: arms.TwoLinkNominalModel(ArmParameters(lengths=[0.0, 1.0])), "params.lengths"),
        (lambda: LeaderTrajectory(LeaderConfig(), name=3), "name: expected a non-empty string"),
        (lambda: GraphMux(CommunicationGraph([[0]], [1]), 2, name=None), "name: expected a"),
        (lambda: ExternalDisturbance([[], []], name=""), "name: expected a non-empty string"),
        (lambda: LumpedDisturbanceMonitor(None), "model: expected a nominal model"),
        (
            lambda: build_controller(
                model=MODEL,
                controller=ControllerConfig(),
                trigger=trigger_config(),
                trigger_gain=18.0,
                label="",
            ),
            "label: expected a non-empty string, got ''",
        ),
        (
            lambda: build_controller(
                model=MODEL,
                controller=ControllerConfig(),
                trigger=trigger_config(),
                trigger_gain=18.0,
                label=1,
            ),
            "label: expected a non-empty string, got 1",
        ),
        (lambda: new_observer("arm", GAINS, 0.001), "model: expected a nominal"),
        (
            lambda: build_controller(
                model=None,
                controller=ControllerConfig(),
                trigger=trigger_config(),
                trigger_gain=18.0,
            ),
            "model: expected a nominal model",
        ),
        (
            lambda: build_controller(
                model=MODEL,
                controller=ControllerConfig(),
                trigger=trigger_config(),
                trigger_gain=10**400,
            ),
            "trigger_gain: ||WH|| / k_m must be finite and > 0, got 1000",
        ),
        (
            lambda: build_controller(
                model=MODEL,
                controller=ControllerConfig(),
                trigger=trigger_config(),
                trigger_gain=10**5000,
            ),
            "trigger_gain: ||WH|| / k_m must be finite and > 0, got an integer of more than 4300",
        ),
        (
            lambda: build_controller(
                model=MODEL,
                controller=ControllerConfig(),
                trigger=trigger_config(),
                trigger_gain=np.True_,
            ),
            "trigger_gain: ||WH|| / k_m must be finite and > 0, got np.True_",
        ),
    ],
)
def test_constructors_refuse_bad_arguments_in_one_line(make, fragment):
    """Never a crash of the process (Drake's asserts abort it) nor a silent
    NaN: a ValueError naming the argument."""
    with pytest.raises(ValueError, match=re.escape(fragment)) as info:
        make()
    assert "\n" not in str(info.value)


def test_initial_velocity_takes_any_sequence_of_real_numbers():
    """Integers, a tuple, numpy numbers: the same default state as floats."""
    expected = observer_laws.observer_initial_state(np.array([1.0, -2.0]), GAINS)
    for v in ([1, -2], (1.0, -2.0), np.array([1, -2], dtype=np.int32), [np.float32(1), -2.0]):
        obs = new_observer(MODEL, GAINS, 0.001, initial_velocity=v)
        z = obs.CreateDefaultContext().get_discrete_state(0).value()
        np.testing.assert_array_equal(z, expected)


class _Law:
    def __call__(self, held, current, s, t, params):
        return -1.0


@pytest.mark.parametrize(
    "fun, name",
    [
        (laws.trigger_function, "drake_el.laws.trigger_function"),
        (
            functools.partial(laws.decay_term, 1.0),
            "functools.partial(drake_el.laws.decay_term, 1.0)",
        ),
        (_Law(), "_Law instance"),
        (math.hypot, "math.hypot"),
        (np.sin, "numpy.sin"),
        (_Law, "test_systems._Law"),
    ],
)
def test_user_functions_are_named_without_addresses(fun, name):
    from drake_el.names import callable_name

    assert callable_name(fun).endswith(name) and " at 0x" not in callable_name(fun)


@pytest.mark.parametrize("promised", [False, True])
def test_a_silent_witness_is_left_out_only_where_promised(promised):
    """Drake's Simulator re-reads the active witnesses only after an
    unrestricted update, and the periodic check that ends the blackout is a
    discrete update: a witness left out while silent would stay out after
    the blackout unless an unrestricted update comes at that check (a
    witness event missed; tried, and caught by comparing runs). By default
    the list never depends on the blackout and the guard is silent; with
    the promise of an unrestricted update at every check the silent witness
    is left out."""
    ctl = build_controller(
        model=MODEL,
        controller=ControllerConfig(),
        trigger=trigger_config(min_interval=0.01),
        trigger_gain=18.0,
        unrestricted_update_at_every_check=promised,
    )
    ctx = ctl.CreateDefaultContext()
    fix_controller_inputs(ctl, ctx)
    trigger = ctl.discrete_state_index("trigger")
    ctx.SetDiscreteState(trigger, [0.0, 0.0, 0.0])
    ctx.SetTime(0.005)  # inside the blackout
    assert ctl._guard(ctx) < 0
    assert len(ctl.GetWitnessFunctions(ctx)) == (0 if promised else 1)
    ctx.SetTime(0.01)  # the blackout's end, before its check has run
    assert len(ctl.GetWitnessFunctions(ctx)) == (0 if promised else 1)
    ctx.SetDiscreteState(trigger, [0.0, 0.0, 0.01])  # after that check
    assert ctl._guard(ctx) != -laws.decay_term(0.01, ctl.params) - 1e-12
    assert len(ctl.GetWitnessFunctions(ctx)) == 1


def test_the_controller_takes_its_arguments_by_keyword():
    with pytest.raises(TypeError, match="positional"):
        build_controller(MODEL, ControllerConfig(), trigger_config(), 18.0)


def _defines(cls, name: str) -> bool:
    """Whether ``cls`` or a Python base of it defines ``name`` (LeafSystem's
    C++ methods are not in a Python class's ``__dict__``)."""
    return any(name in vars(k) for k in cls.__mro__ if k.__module__.startswith("drake_el"))


STATEFUL = laws.dynamic_trigger_law(laws.DynamicTriggerParameters(1.0, 1.0, 1.0))


@pytest.mark.parametrize(
    "mode, trigger_law, name, witness, derivatives",
    [
        ("witness", None, "WitnessController", True, False),
        ("witness", STATEFUL, "StatefulWitnessController", True, True),
        ("periodic", None, "PeriodicController", False, False),
        ("periodic", STATEFUL, "StatefulPeriodicController", False, True),
        ("continuous", None, "ContinuousController", False, False),
        ("dynamic", None, "DynamicController", True, True),
    ],
)
def test_each_mode_gets_its_class_and_only_the_witness_classes_override_the_query(
    mode, trigger_law, name, witness, derivatives
):
    from drake_el.systems import controller as module

    cls = module.controller_class(mode, trigger_law)
    assert cls.__name__ == name and issubclass(cls, module.EventTriggeredSlidingModeController)
    assert _defines(cls, "DoGetWitnessFunctions") == witness
    assert _defines(cls, "DoCalcTimeDerivatives") == derivatives
    ctl = build_controller(
        model=MODEL,
        controller=ControllerConfig(switching="saturation"),
        trigger=trigger_config(mode=mode),
        trigger_gain=18.0,
        trigger_law=trigger_law,
    )
    assert type(ctl) is cls
    ctx = ctl.CreateDefaultContext()
    fix_controller_inputs(ctl, ctx)
    ctx.SetTime(0.01)
    assert len(ctl.GetWitnessFunctions(ctx)) == (1 if witness else 0)
    assert ctx.num_continuous_states() == (1 if derivatives else 0)


def test_a_class_built_in_a_mode_it_does_not_serve_is_refused():
    from drake_el.systems import controller as module

    args = dict(model=MODEL, controller=ControllerConfig(), trigger_gain=18.0)
    with pytest.raises(ScenarioError, match="trigger.mode: periodic needs PeriodicController"):
        module.WitnessController(trigger=trigger_config(mode="periodic"), **args)
    with pytest.raises(ScenarioError, match="needs WitnessController"):
        module.EventTriggeredSlidingModeController(trigger=trigger_config(), **args)
    with pytest.raises(ScenarioError, match="with a StatefulTriggerLaw needs StatefulWitness"):
        module.WitnessController(trigger=trigger_config(), trigger_law=STATEFUL, **args)


def test_a_subclass_of_a_mode_class_keeps_its_methods():
    from drake_el.systems import controller as module

    class Labelled(module.PeriodicController):
        def extra(self):
            return "mine"

    ctl = Labelled(
        model=MODEL,
        controller=ControllerConfig(),
        trigger=trigger_config(mode="periodic"),
        trigger_gain=18.0,
    )
    assert ctl.extra() == "mine" and not _defines(Labelled, "DoGetWitnessFunctions")


def test_an_observer_class_built_for_the_other_kind_of_period_is_refused():
    from drake_el.systems.observer import ContinuousHighOrderDisturbanceObserver

    with pytest.raises(ScenarioError, match="period: 0 needs the continuous observer"):
        HighOrderDisturbanceObserver(MODEL, GAINS, 0.0)
    with pytest.raises(ScenarioError, match="period: 0.001 needs the discrete observer"):
        ContinuousHighOrderDisturbanceObserver(MODEL, GAINS, 0.001)
