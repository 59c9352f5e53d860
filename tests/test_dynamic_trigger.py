"""The dynamic trigger (trigger.mode: dynamic; Girard, IEEE TAC 2015): its
math on its own, the controller's eta_i and witness value with fixed inputs,
closed-loop runs, and the refusal of bad values."""

import dataclasses

import numpy as np
import pytest

from drake_el import arms, laws
from drake_el.scenario import (
    ArmParameters,
    ControllerConfig,
    Scenario,
    ScenarioError,
    dynamic_parameters,
    replace,
    trigger_config,
    validate,
)
from drake_el.simulate import run
from drake_el.systems.controller import make_controller

MODEL = arms.TwoLinkNominalModel(ArmParameters())
X = np.array([-1.1, 1.1, -0.8, 0.8])
LOCAL = np.array([0.2, -0.1, 0.3, 0.4])
TAU_HAT = np.array([0.05, -0.02])


# ------------------------------------------------------------------ the math


@pytest.mark.parametrize("eta, h, rate", [(1.0, -0.5, 2.0), (0.0, -1.0, 0.1), (0.3, 0.2, 1.0)])
def test_dynamic_rate_is_minus_lambda_eta_plus_slack(eta, h, rate):
    assert laws.dynamic_trigger_rate(eta, h, rate) == pytest.approx(-rate * eta + (-h))


def test_dynamic_condition_implies_the_static_one_and_tends_to_it():
    rng = np.random.default_rng(0)
    for eta, h, theta in zip(
        rng.uniform(0, 2, 200), rng.normal(size=200), rng.uniform(0.1, 10, 200)
    ):
        w = laws.dynamic_trigger_function(eta, h, theta)
        assert w == pytest.approx(theta * h - eta)
        if w >= 0:
            assert h >= 0  # the dynamic event implies the static one
    # theta -> infinity: w / theta -> h, the static rule.
    assert laws.dynamic_trigger_function(0.7, -0.2, 1e12) / 1e12 == pytest.approx(-0.2)


# ----------------------------------------------------- the LeafSystem alone


def make_dynamic_controller(rate=2.0, theta=0.5, eta0=0.8, **trigger):
    trg = trigger_config(mode="dynamic", min_interval=0.0, rate=[rate], theta=[theta], eta0=[eta0])
    trg = dataclasses.replace(trg, **trigger)
    ctl = make_controller(
        model=MODEL, controller=ControllerConfig(), trigger=trg, trigger_gain=18.0, label="f1"
    )
    ctx = ctl.CreateDefaultContext()
    ctl.get_state_input_port().FixValue(ctx, X)
    ctl.get_local_differences_input_port().FixValue(ctx, LOCAL)
    ctl.get_disturbance_estimate_input_port().FixValue(ctx, TAU_HAT)
    return ctl, ctx


def test_eta_is_continuous_state_starting_at_eta0():
    ctl, ctx = make_dynamic_controller(eta0=0.8)
    assert ctx.num_continuous_states() == 1
    assert ctx.get_continuous_state_vector().GetAtIndex(0) == 0.8
    assert ctl.get_eta_output_port().Eval(ctx)[0] == 0.8


def test_eta_derivative_and_witness_value_follow_the_formulas():
    ctl, ctx = make_dynamic_controller(rate=2.0, theta=0.5, eta0=0.8)
    ctx.SetTime(0.25)
    # A held sample differing from the current terms (h_i not at its floor).
    held = ctx.get_mutable_discrete_state(ctl.discrete_state_index("held"))
    held.SetFromVector(held.value() + 0.01)
    ctx.get_mutable_continuous_state_vector().SetAtIndex(0, 0.3)
    terms = ctl.GetOutputPort("current_terms").Eval(ctx)
    h = laws.trigger_function(held.value(), terms[:10], terms[10:], 0.25, ctl.params)
    assert h != 0.0
    derivatives = ctl.AllocateTimeDerivatives()
    ctl.CalcTimeDerivatives(ctx, derivatives)
    assert derivatives.get_vector().GetAtIndex(0) == pytest.approx(-2.0 * 0.3 - h, rel=1e-12)
    # The trigger function output and the witness are w_i = theta_i h_i - eta_i.
    w = ctl.get_trigger_function_output_port().Eval(ctx)[0]
    assert w == pytest.approx(0.5 * h - 0.3, rel=1e-12)
    assert ctl._guard(ctx) == pytest.approx(w, rel=1e-12)
    # The other modes have no continuous state.
    other = make_controller(
        model=MODEL, controller=ControllerConfig(), trigger=trigger_config(), trigger_gain=18.0
    )
    assert other.CreateDefaultContext().num_continuous_states() == 0
    assert other.get_eta_output_port().size() == 0


def test_per_follower_values_are_picked_by_index():
    trg = trigger_config(mode="dynamic", rate=[1.0, 2.0], theta=[3.0], eta0=[0.0, 0.5])
    p = dynamic_parameters(trg, 1)
    assert (p.rate, p.theta, p.eta0) == (2.0, 3.0, 0.5)
    with pytest.raises(ScenarioError, match="one value per follower"):
        make_controller(model=MODEL, controller=ControllerConfig(), trigger=trg, trigger_gain=18.0)


# ------------------------------------------------------------ closed loop


def short(mode: str, t_final=0.02, **more) -> Scenario:
    """The letter's scenario with saturation and min_interval 0 (sign with
    min_interval 0 is Zeno from t = 0, in either mode)."""
    values = {
        "trigger.mode": mode,
        "trigger.min_interval": 0.0,
        "controller.switching": "saturation",
        "t_final": t_final,
    }
    values.update(more)
    return replace(Scenario(), **values)


@pytest.fixture(scope="module")
def dynamic_run():
    return run(short("dynamic", t_final=0.3))


@pytest.mark.slow
def test_eta_stays_nonnegative_along_a_run(dynamic_run):
    r = dynamic_run
    assert r.complete, r.reason
    assert r.eta.shape == (r.t.size, r.num_followers)
    np.testing.assert_allclose(r.eta[0], 1.0)  # the default eta0
    assert r.eta.min() >= 0.0
    assert all(len(e) > 0 for e in r.events)


@pytest.mark.slow
def test_no_eta_outside_dynamic_mode():
    assert run(short("witness", t_final=0.01)).eta is None


@pytest.mark.slow
def test_first_dynamic_event_comes_no_sooner_than_the_static_one():
    static = run(short("witness"))
    dynamic = run(short("dynamic"))
    tol = static.scenario.simulation.accuracy  # the witness isolation window
    firsts = []
    for i in range(static.num_followers):
        assert static.events[i].size and dynamic.events[i].size
        firsts.append((static.events[i][0], dynamic.events[i][0]))
    # Until the first event of any follower, the runs are the same: the
    # follower that fires first under the static rule cannot fire sooner.
    assert min(d for _, d in firsts) >= min(s for s, _ in firsts) - tol
    for s, d in firsts:
        assert d >= s - tol
    # And fewer events over the run (eta_i > 0 widens the threshold).
    assert sum(map(len, dynamic.events)) <= sum(map(len, static.events))


# --------------------------------------------------------------- bad values


@pytest.mark.parametrize(
    "key, value, fragment",
    [
        ("trigger.rate", [0.0], "trigger.rate[0]"),
        ("trigger.rate", [-1.0], "trigger.rate[0]"),
        ("trigger.theta", [0.0], "trigger.theta[0]"),
        ("trigger.theta", [float("inf")], "trigger.theta[0]"),
        ("trigger.eta0", [-0.1], "trigger.eta0[0]"),
        ("trigger.eta0", [], "trigger.eta0"),
        ("trigger.eta0", [1.0, 2.0], "trigger.eta0: expected 1 value or one per follower (4)"),
        ("trigger.rate", [1.0] * 5, "trigger.rate: expected 1 value or one per follower (4)"),
        ("trigger.theta", 2.0, "trigger.theta"),
    ],
)
def test_bad_values_are_refused_naming_the_key(key, value, fragment):
    s = replace(Scenario(), **{"trigger.mode": "dynamic"})
    section, name = key.split(".")
    setattr(s.trigger, name, value)
    with pytest.raises(ScenarioError) as info:
        validate(s)
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_bad_value_in_a_file_exits_2_in_one_line(tmp_path, run_cli):
    path = tmp_path / "bad.yaml"
    path.write_text("trigger:\n  mode: dynamic\n  theta: [-1.0]\n")
    code, out, err = run_cli("check", path)
    assert code == 2
    assert len(err) == 1 and "trigger.theta[0]" in err[0]


def test_check_states_the_dynamic_rule_conditions():
    from drake_el.theory import format_report, theory_report

    s = replace(Scenario(), **{"trigger.mode": "dynamic", "trigger.min_interval": 0.0})
    report = theory_report(s)
    dyn = report["trigger_parameters"]["dynamic"]
    assert dyn["holds"] and dyn["eta_nonnegative_guaranteed"]
    assert [dyn[k]["holds"] for k in ("rate", "theta", "eta0")] == [True] * 3
    text = format_report(report)
    assert "Dynamic rule (beyond the static one): rate = 1 (ok)" in text
    # With a blackout, eta_i >= 0 is not guaranteed; the report says so.
    s = replace(s, **{"trigger.min_interval": 0.001})
    assert not theory_report(s)["trigger_parameters"]["dynamic"]["eta_nonnegative_guaranteed"]
    assert "dynamic" not in theory_report(Scenario())["trigger_parameters"]


@pytest.mark.slow
def test_eta_is_written_to_trajectories_and_drawn(dynamic_run, tmp_path):
    from drake_el import plots, results

    results.write_trajectories(tmp_path / "trajectories.npz", dynamic_run)
    with np.load(tmp_path / "trajectories.npz") as npz:
        np.testing.assert_array_equal(npz["eta"], dynamic_run.eta)
    results.write_run(tmp_path / "run", dynamic_run, figures=False, replay=False)
    back = results.read_run(tmp_path / "run")
    np.testing.assert_array_equal(back.eta, dynamic_run.eta)
    fig = plots.triggers_figure(dynamic_run)
    assert len(fig.axes) == 4
    assert "eta" in fig.axes[3].get_ylabel() and fig.axes[3].get_xlabel() == "time [s]"
    assert len(fig.axes[3].get_lines()) == dynamic_run.num_followers


# ------------------------------------------------------ stateful trigger laws


def test_a_stateful_law_is_continuous_state_with_its_derivative_and_event():
    law = laws.dynamic_trigger_law(laws.DynamicTriggerParameters(rate=2.0, theta=0.5, eta0=0.8))
    ctl = make_controller(
        model=MODEL,
        controller=ControllerConfig(),
        trigger=trigger_config(min_interval=0.0),
        trigger_gain=18.0,
        trigger_law=law,
    )
    built_in, ref = make_dynamic_controller(rate=2.0, theta=0.5, eta0=0.8)
    ctx = ctl.CreateDefaultContext()
    for c, system in ((ctx, ctl), (ref, built_in)):
        system.get_state_input_port().FixValue(c, X)
        system.get_local_differences_input_port().FixValue(c, LOCAL)
        system.get_disturbance_estimate_input_port().FixValue(c, TAU_HAT)
        c.SetTime(0.25)
        held = c.get_mutable_discrete_state(system.discrete_state_index("held"))
        held.SetFromVector(held.value() + 0.01)
    assert ctx.get_continuous_state_vector().CopyToVector().tolist() == [0.8]
    d1, d2 = ctl.AllocateTimeDerivatives(), built_in.AllocateTimeDerivatives()
    ctl.CalcTimeDerivatives(ctx, d1)
    built_in.CalcTimeDerivatives(ref, d2)
    assert d1.get_vector().GetAtIndex(0) == pytest.approx(d2.get_vector().GetAtIndex(0), rel=1e-9)
    assert ctl._guard(ctx) == pytest.approx(built_in._guard(ref), rel=1e-9)


@pytest.mark.parametrize(
    "change, fragment",
    [
        ({"size": 0}, "trigger_law.size"),
        ({"initial": [1.0, 2.0]}, "trigger_law.initial"),
        ({"event": lambda held, current, s, t: 0.0}, "trigger_law.event"),
    ],
)
def test_bad_stateful_laws_are_refused(change, fragment):
    law = laws.dynamic_trigger_law(laws.DynamicTriggerParameters(1.0, 1.0, 1.0))
    with pytest.raises(ScenarioError, match=fragment.replace(".", r"\.")):
        make_controller(
            model=MODEL,
            controller=ControllerConfig(),
            trigger=trigger_config(),
            trigger_gain=18.0,
            trigger_law=dataclasses.replace(law, **change),
        )


@pytest.mark.slow
def test_the_dynamic_mode_through_the_stateful_law_api_gives_the_same_events():
    base = short("witness", t_final=0.05)
    dynamic = short("dynamic", t_final=0.05)
    law = laws.dynamic_trigger_law(dynamic_parameters(dynamic.trigger, 0))
    through_api = run(base, trigger_law=law)
    built_in = run(dynamic)
    tol = base.simulation.accuracy
    for a, b in zip(through_api.events, built_in.events):
        assert a.size == b.size and a.size > 0
        np.testing.assert_allclose(a, b, atol=tol, rtol=0)


def test_a_stateful_laws_state_is_logged_written_and_read_back(tmp_path):
    from drake_el import results

    def ramp(held, current, s, t, params, x):
        return [1.0, -2.0]  # x(t) = x(0) + (t, -2 t): integrated exactly

    law = laws.StatefulTriggerLaw(
        size=2,
        initial=[0.5, 3.0],
        derivative=ramp,
        event=lambda held, current, s, t, params, x: laws.trigger_function(
            held, current, s, t, params
        ),
    )
    result = run(short("periodic", t_final=0.05), trigger_law=law)
    assert result.complete and result.eta is None
    K, N = result.t.size, result.num_followers
    assert result.trigger_state.shape == (K, N, 2)
    expected = np.stack((0.5 + result.t, 3.0 - 2.0 * result.t), axis=1)  # (K, 2)
    for i in range(N):
        np.testing.assert_allclose(result.trigger_state[:, i, :], expected, atol=1e-9)
    results.write_run(tmp_path / "run", result, figures=False, replay=False)
    back = results.read_run(tmp_path / "run")
    np.testing.assert_array_equal(back.trigger_state, result.trigger_state)
    assert run(short("periodic", t_final=0.01)).trigger_state is None  # no law, no state


# ------------------------------------------- periodic checks: a NumPy loop


@pytest.mark.slow
def test_periodic_dynamic_rule_matches_an_independent_numpy_loop():
    """The dynamic rule checked every 1 ms (trigger_law = the rule as a
    StatefulTriggerLaw, periodic mode) against benchmarks/numpy_bar.py's
    loop with the same rule, event for event."""
    from support import BENCHMARKS, load_module

    bar = load_module(BENCHMARKS / "numpy_bar.py")
    scenario = short("periodic", t_final=0.3, **{"trigger.min_interval": 0.001})
    p = laws.DynamicTriggerParameters(rate=1.0, theta=1.0, eta0=1.0)
    ref = run(scenario, trigger_law=laws.dynamic_trigger_law(p))
    assert ref.complete, ref.reason
    out = bar.simulate_sampled(scenario, 0.3, dynamic=(p.rate, p.theta, p.eta0))
    static = bar.simulate_sampled(scenario, 0.3)
    T = scenario.trigger.period
    for i, (mine, theirs) in enumerate(zip(out["events"], ref.events)):
        a = set(np.round(mine / T).astype(int).tolist())
        b = set(np.round(theirs / T).astype(int).tolist())
        # As in tests/test_numpy_bar.py: a check within rounding of 0 may flip.
        assert len(a ^ b) <= 2, f"follower {i + 1}: events in one model only at k = {sorted(a ^ b)}"
        assert len(mine) > 5
        assert len(mine) <= len(static["events"][i])  # the dynamic rule fires less
    assert out["eta"].min() >= 0.0
    idx = np.round(ref.t / T).astype(int)
    np.testing.assert_allclose(out["q"][idx], ref.q, atol=1e-7, rtol=0)
