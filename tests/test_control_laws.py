"""Control laws and observers as parts: the protocol's math, the controller
with another law, short closed loops of each new kind, the entry points and
the refusals."""

import importlib.metadata
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_el import arms, control_laws, laws
from drake_el.control_laws import (
    LocalInformation,
    PDConsensusLaw,
    SlidingModeLaw,
    relative_trigger_function,
)
from drake_el.scenario import (
    ArmParameters,
    ControllerConfig,
    ScenarioError,
    load_scenario,
    replace,
    trigger_config,
)
from drake_el.simulate import run
from drake_el.systems.controller import make_controller
from drake_el.theory import failed_conditions, format_report, theory_report
from drake_el.theory.report import applicability

ROOT = Path(__file__).resolve().parent.parent
MODEL = arms.TwoLinkNominalModel(ArmParameters())
X = np.array([-1.1, 1.1, -0.8, 0.8])
LOCAL = np.array([0.2, -0.1, 0.3, 0.4])
TAU_HAT = np.array([0.05, -0.02])


def info_at(x=X, local=LOCAL, tau_hat=TAU_HAT, model=MODEL) -> LocalInformation:
    n = len(x) // 2
    M, bias = model.mass_and_bias(x[:n], x[n:])
    return LocalInformation(x[:n], x[n:], local[:n], local[n:], tau_hat, M, bias)


@pytest.mark.parametrize("switching", ["sign", "saturation"])
def test_the_sliding_mode_law_is_eq11_through_the_protocol(switching):
    rng = np.random.default_rng(7)
    n = 3
    A = rng.normal(size=(n, n))
    M = A @ A.T + n * np.eye(n)
    q, v, x1r, x2r, tau_hat, bias = rng.normal(size=(6, n))
    law = SlidingModeLaw(0.3, 1.7, 0.8, switching, 0.2)
    held, s = law.terms(LocalInformation(q, v, x1r, x2r, tau_hat, M, bias))
    s_ref = laws.sliding_surface(x1r, x2r, 0.3)
    switch = laws.switching_term(s_ref, switching, 0.2)
    np.testing.assert_array_equal(s, s_ref)
    np.testing.assert_array_equal(held, laws.held_terms(M, v, s_ref, switch, bias, tau_hat))
    np.testing.assert_array_equal(
        law.control(held, held), laws.control_from_held_terms(held, 0.3, 1.7, 0.8)
    )
    assert law.trigger_law() is laws.trigger_function


def test_the_pd_law_against_a_hand_computation():
    M = np.array([[2.0, 0.5], [0.5, 1.0]])
    bias = np.array([1.0, -2.0])
    info = LocalInformation(
        q=np.zeros(2),
        v=np.zeros(2),
        x1r=np.array([0.1, -0.2]),
        x2r=np.array([0.3, 0.0]),
        tau_hat=np.array([0.4, 0.2]),
        M=M,
        bias=bias,
    )
    law = PDConsensusLaw(kp=10.0, kd=2.0)
    held, s = law.terms(info)
    # s = kp x1r + kd x2r = (1.6, -2); u = M (-s - tau_hat) + bias
    np.testing.assert_allclose(s, [1.6, -2.0])
    # M (-s - tau_hat) = M (-2, 1.8) = (-3.1, 0.8); + bias = (-2.1, -1.2)
    np.testing.assert_allclose(law.control(held, held), [-2.1, -1.2], rtol=1e-14)
    assert law.sizes(2) == (6, 2)
    assert law.trigger_law() is relative_trigger_function


def test_the_relative_trigger_against_a_hand_computation():
    p = laws.TriggerParameters(gain=18.0, kappa=0.1, k1=0.9, k2=1.2, sigma=0.5, a=2.0, c=0.5)
    held, current = np.array([3.0, 0.0, 1.0]), np.array([0.0, -4.0, 1.0])
    s = np.array([0.0, 2.0])
    # ||(3, 4, 0)|| - 0.5 ||s|| - 2 e^(-0.5 * 2) = 5 - 1 - 2/e
    assert math.isclose(
        relative_trigger_function(held, current, s, 2.0, p), 4.0 - 2.0 / math.e, rel_tol=1e-14
    )


def pd_controller(mode="periodic", law=None):
    ctl = make_controller(
        model=MODEL,
        controller=ControllerConfig(law="pd", kp=10.0, kd=2.0),
        trigger=trigger_config(mode=mode, min_interval=0.0),
        trigger_gain=18.0,
        label="f1",
        control_law=law,
    )
    ctx = ctl.CreateDefaultContext()
    ctl.get_state_input_port().FixValue(ctx, X)
    ctl.get_local_differences_input_port().FixValue(ctx, LOCAL)
    ctl.get_disturbance_estimate_input_port().FixValue(ctx, TAU_HAT)
    return ctl, ctx


def test_the_controller_holds_the_pd_terms_and_applies_them():
    ctl, ctx = pd_controller()
    law = PDConsensusLaw(10.0, 2.0)
    terms, s = law.terms(info_at())
    np.testing.assert_allclose(ctl.GetOutputPort("current_terms").Eval(ctx), [*terms, *s])
    ctl.ExecuteInitializationEvents(ctx)
    held = ctx.get_discrete_state(ctl.discrete_state_index("held")).value()
    np.testing.assert_allclose(held, terms)
    # u = M (-kp x1r - kd x2r - tau_hat) + C v + G
    M, bias = MODEL.mass_and_bias(X[:2], X[2:])
    u = M @ (-10.0 * LOCAL[:2] - 2.0 * LOCAL[2:] - TAU_HAT) + bias
    np.testing.assert_allclose(ctl.get_control_output_port().Eval(ctx), u, rtol=1e-12)
    # The relative trigger: the held terms against the current ones.
    ctl.get_local_differences_input_port().FixValue(ctx, LOCAL + 0.1)
    now, s_now = law.terms(info_at(local=LOCAL + 0.1))
    h = ctl.get_trigger_function_output_port().Eval(ctx)[0]
    p = ctl.params
    expected = np.linalg.norm(terms - now) - p.sigma * np.linalg.norm(s_now) - p.a
    assert math.isclose(h, expected, rel_tol=1e-12)


class MixedLaw(PDConsensusLaw):
    """PD with u = control(held, current): the current tau-hat, the held rest."""

    needs_current = True

    def control(self, held, current):
        n = held.shape[0] // 3
        return -held[: 2 * n].reshape(2, n).sum(axis=0) - current[2 * n :]


def test_a_law_that_needs_current_values_gets_them():
    ctl, ctx = pd_controller(law=MixedLaw(10.0, 2.0))
    ctl.ExecuteInitializationEvents(ctx)
    held = ctx.get_discrete_state(ctl.discrete_state_index("held")).value().copy()
    ctl.get_disturbance_estimate_input_port().FixValue(ctx, 2 * TAU_HAT)
    M = MODEL.mass_matrix(X[:2])
    u = -held[:2] - held[2:4] - M @ (2 * TAU_HAT)
    np.testing.assert_allclose(ctl.get_control_output_port().Eval(ctx), u, rtol=1e-12)


def test_a_user_law_of_the_wrong_size_stops_the_run():
    class Short(PDConsensusLaw):
        name = "short"

        def control(self, held, current):
            return np.zeros(1)

    result = run(load_scenario(), t_final=0.01, control_law=Short(1.0, 1.0))
    assert not result.complete and result.stop_kind == "error"
    assert "the control law short's control returned" in result.reason
    assert "expected 2 finite numbers" in result.reason


def test_eq10_is_refused_with_a_law_that_holds_other_terms():
    with pytest.raises(ScenarioError, match=r"^trigger_law: eq. \(10\) weighs the five terms"):
        run(
            LETTER,
            t_final=0.01,
            control_law=PDConsensusLaw(1.0, 1.0),
            trigger_law=laws.trigger_function,
        )


def test_a_law_without_the_protocol_is_refused():
    with pytest.raises(ScenarioError, match="^control_law: .* has no method sizes"):
        pd_controller(law=object())


LETTER = load_scenario()


def short_run(t_final=0.2, **changes):
    return run(replace(LETTER, **changes), t_final=t_final)


@pytest.mark.parametrize(
    "changes",
    [
        {"controller.law": "pd"},
        {"controller.law": "pd", "observer.kind": "none", "trigger.mode": "periodic"},
        {"controller.law": "pd", "trigger.mode": "dynamic", "trigger.min_interval": 0.0},
    ],
)
def test_pd_consensus_runs_with_events(changes):
    result = short_run(t_final=0.05, **changes)
    assert result.complete, result.reason
    events = [len(e) for e in result.events]
    assert all(0 < k < 200 for k in events), events  # held, not re-sampled every check
    assert np.all(np.isfinite(result.q))
    assert result.control_law == "pd"
    assert result.trigger_law == "drake_el.control_laws.relative_trigger_function"


def test_no_observer_gives_a_zero_estimate_and_the_ideal_one_the_true_disturbance():
    periodic = {"trigger.mode": "periodic"}
    none = short_run(t_final=0.1, **periodic, **{"observer.kind": "none"})
    assert none.complete, none.reason
    np.testing.assert_array_equal(none.tau_hat, 0.0)
    assert np.abs(none.tau).max() > 0.1  # there is a disturbance to estimate
    ideal = short_run(t_final=0.1, **periodic, **{"observer.kind": "ideal"})
    assert ideal.complete, ideal.reason
    np.testing.assert_allclose(ideal.tau_hat, ideal.tau, atol=1e-9)
    assert [len(e) for e in ideal.events] != [len(e) for e in none.events]


def test_the_ideal_observer_needs_a_held_control():
    changes = {
        "observer.kind": "ideal",
        "trigger.mode": "continuous",
        "controller.switching": "saturation",
    }
    with pytest.raises(ScenarioError, match="^observer.kind: ideal needs a held control"):
        short_run(t_final=0.01, **changes)


@pytest.mark.parametrize(
    "text, key",
    [
        ("controller: {law: nonsense}", "controller.law"),
        ("controller: {law: 'os.path:join'}", "controller.law"),
        ("observer: {kind: kalman}", "observer.kind"),
    ],
)
def test_unknown_parts_are_refused_in_one_line(tmp_path, text, key):
    path = tmp_path / "s.yaml"
    path.write_text(text + "\n")
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    msg = str(e.value)
    assert msg.startswith(f"{key}: ") and "\n" not in msg
    assert "built in" in msg and "entry point" in msg


def fake_entry_points(monkeypatch, group, name, value):
    """importlib.metadata.entry_points answering one entry point in ``group``."""
    real = importlib.metadata.entry_points

    def entry_points(**kwargs):
        if kwargs.get("group") == group:
            return [importlib.metadata.EntryPoint(name=name, value=value, group=group)]
        return real(**kwargs)

    monkeypatch.setattr(control_laws.metadata, "entry_points", entry_points)


def test_the_example_law_runs_from_yaml_through_an_entry_point(monkeypatch, tmp_path):
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    fake_entry_points(monkeypatch, "drake_el.control_laws", "tanh_smc", "custom_controller:law")
    path = tmp_path / "s.yaml"
    path.write_text("controller: {law: tanh_smc}\ntrigger: {mode: periodic}\n")
    scenario = load_scenario(path)
    from_yaml = run(scenario, t_final=0.1)
    assert from_yaml.complete, from_yaml.reason
    import custom_controller

    periodic = replace(LETTER, **{"trigger.mode": "periodic"})
    from_python = run(periodic, t_final=0.1, control_law=custom_controller.law)
    for a, b in zip(from_yaml.events, from_python.events):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(from_yaml.q, from_python.q)
    # The law's u at t = 0, by hand: not eq. (11)'s.
    fc = LETTER.followers[0]
    x0 = np.array([*fc.q0, *fc.v0])
    local = np.concatenate(
        (
            np.array(fc.q0) - np.array(LETTER.followers[3].q0) + np.array(fc.q0) - [0.0, 1.0],
            np.array(fc.v0) - np.array(LETTER.followers[3].v0) + np.array(fc.v0) - [1.0, 0.0],
        )
    )
    law = custom_controller.law
    terms, _ = law.terms(info_at(x=x0, local=local, tau_hat=np.zeros(2)))
    np.testing.assert_allclose(from_yaml.u[0, 0], law.control(terms, terms), rtol=1e-9)


class ConstantEstimate(LeafSystem):
    """A user's observer for the test: tau-hat = 0.25 on every joint."""

    def __init__(self, model, config, initial_velocity):
        super().__init__()
        self.DeclareVectorInputPort("state", 4)
        self.DeclareVectorOutputPort("disturbance_estimate", 2, self._calc)

    def _calc(self, context, output: BasicVector):
        output.SetFromVector([0.25, 0.25])


def test_a_user_observer_through_an_entry_point(monkeypatch):
    fake_entry_points(monkeypatch, "drake_el.observers", "constant", f"{__name__}:ConstantEstimate")
    result = short_run(t_final=0.05, **{"observer.kind": "constant"})
    assert result.complete, result.reason
    np.testing.assert_array_equal(result.tau_hat, 0.25)


def test_check_says_which_results_apply_to_the_parts():
    report = theory_report(replace(LETTER, **{"controller.law": "pd", "observer.kind": "none"}))
    skipped = report["applicability"]["not_applicable"]
    assert skipped["theorem1"] == "observer none"
    assert skipped["theorem2"] == "controller law pd, observer none"
    text = format_report(report)
    assert "Theorem 2: not applicable (controller law pd, observer none)" in text
    # k1 = 0.9 fails Theorem 2's bound (the letter's law is judged on it); for
    # PD the theorem does not apply, and is not judged.
    assert not report["theorem2"]["k1"]["holds"]
    assert any(
        f.startswith("Theorem 2") for f in failed_conditions({**report, "applicability": {}})
    )
    assert not any(f.startswith("Theorem 2") for f in failed_conditions(report))
    ideal = applicability(replace(LETTER, **{"observer.kind": "ideal"}))
    assert set(ideal["not_applicable"]) == {"assumption2", "theorem1"}
    assert applicability(LETTER)["not_applicable"] == {}


def test_the_example_controller_runs(capsys):
    from support import EXAMPLES, load_module

    assert load_module(EXAMPLES / "custom_controller.py").main(["--short"]) == 0
    out = capsys.readouterr().out
    assert "eq. (11): finished" in out and "tanh_smc: finished" in out


def test_the_parts_modules_import_nothing_from_pydrake():
    code = (
        "import sys, drake_el.control_laws, drake_el.observer_kinds; "
        "assert not any(m.startswith('pydrake') for m in sys.modules)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
