"""The fast paths change no result: the two-joint path on Python floats
against the generic NumPy path, and both against a stored reference.

tests/data/speed_reference.npz holds 0.5 s of the letter in periodic and
witness modes as the code before the two-joint path and the per-mode
controller classes computed it (tests/data/make_speed_reference.py wrote
it). The same events, to the event, and trajectories within 1e-12.
"""

import dataclasses
import functools
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from drake_el import builder as builder_module
from drake_el.builder import build_diagram
from drake_el.scenario import load_scenario, replace
from drake_el.simulate import make_simulator, run
from drake_el.systems.controller import (
    EventTriggeredSlidingModeController,
    WitnessController,
    make_controller,
)
from drake_el.systems.observer import HighOrderDisturbanceObserver, make_observer

DATA = Path(__file__).resolve().parent / "data"
LETTER = load_scenario()
SIGNALS = ("q", "v", "u", "tau_hat")
PREFIX = 0.2  # s of the stored reference that the letter's run is held to


def _make_reference():
    spec = importlib.util.spec_from_file_location("make_ref", DATA / "make_speed_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def assert_same_run(a, b, atol=1e-12):
    """Same events (count and times) and the logged signals within ``atol``."""
    assert a.complete and b.complete
    assert [len(e) for e in a.events] == [len(e) for e in b.events]
    for ea, eb in zip(a.events, b.events):
        np.testing.assert_allclose(ea, eb, rtol=0, atol=atol)
    np.testing.assert_array_equal(a.t, b.t)
    for key in SIGNALS:
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), rtol=0, atol=atol)


@pytest.mark.parametrize("mode", ["periodic", "witness"])
def test_the_letter_gives_the_stored_reference(mode):
    """The first PREFIX s of the stored HORIZON s (a shorter run is the same
    run up to its end: the logger's samples and the events before it)."""
    ref = np.load(DATA / "speed_reference.npz")
    assert PREFIX < _make_reference().HORIZON
    r = run(replace(LETTER, **{"trigger.mode": mode}), t_final=PREFIX)
    assert r.complete
    n = len(r.t)
    np.testing.assert_array_equal(r.t, ref[f"{mode}/t"][:n])
    assert r.t[-1] == pytest.approx(PREFIX)
    for i, times in enumerate(r.events):
        expected = ref[f"{mode}/events{i}"]
        expected = expected[expected < PREFIX - 1e-9]
        assert len(times) == len(expected) > 50
        np.testing.assert_allclose(times, expected, rtol=0, atol=1e-12)
    for key in SIGNALS:
        np.testing.assert_allclose(getattr(r, key), ref[f"{mode}/{key}"][:n], rtol=0, atol=1e-12)


def _generic(monkeypatch):
    """Makes build_diagram use the generic NumPy path in every follower."""
    monkeypatch.setattr(
        builder_module,
        "make_observer",
        functools.partial(make_observer, fast_path=False),
    )
    monkeypatch.setattr(
        builder_module,
        "make_controller",
        functools.partial(make_controller, fast_path=False),
    )


@pytest.mark.parametrize(
    "changes",
    [
        {"trigger.mode": "periodic"},
        {"trigger.mode": "witness"},
        {"trigger.mode": "periodic", "controller.switching": "saturation"},
        {
            "trigger.mode": "continuous",
            "controller.switching": "saturation",
            "observer.period": 0.0,
        },
    ],
    ids=["periodic", "witness", "saturation", "continuous"],
)
def test_the_two_joint_path_equals_the_generic_one(monkeypatch, changes):
    scenario = replace(LETTER, **changes)
    horizon = {"continuous": 0.05, "witness": 0.1}.get(changes["trigger.mode"], 0.3)
    built = build_diagram(scenario)
    assert all(p.controller._two_joint and p.observer._two_joint for p in built.followers)
    fast = run(scenario, t_final=horizon)
    _generic(monkeypatch)
    built = build_diagram(scenario)
    assert not any(p.controller._two_joint or p.observer._two_joint for p in built.followers)
    generic = run(scenario, t_final=horizon)
    assert_same_run(fast, generic)
    if changes["trigger.mode"] != "continuous":
        assert sum(len(e) for e in fast.events) > 50


def test_only_the_closed_form_two_joint_model_takes_the_fast_path():
    from drake_el.arms import nominal_model

    three = dataclasses.replace(
        LETTER.followers[0].nominal, masses=[1.0, 1.0, 1.0], lengths=[1.0, 1.0, 1.0]
    )
    model = nominal_model(three)
    ctl = make_controller(
        model=model,
        controller=LETTER.controller,
        trigger=LETTER.trigger,
        trigger_gain=1.0,
    )
    obs = HighOrderDisturbanceObserver(model, [20.0, 100.0, 50.0], 0.001)
    assert not ctl._two_joint and not obs._two_joint


@pytest.mark.parametrize("mode", ["periodic", "witness", "continuous"])
def test_only_the_witness_mode_overrides_the_witness_query(mode):
    changes = {"trigger.mode": mode}
    if mode == "continuous":
        changes["observer.period"] = 0.0
    built = build_diagram(replace(LETTER, **changes))
    for part in built.followers:
        cls = type(part.controller)
        assert isinstance(part.controller, EventTriggeredSlidingModeController)
        assert ("DoGetWitnessFunctions" in dir(cls)) == (mode == "witness")
        assert cls.__doc__.lstrip().startswith("Controller (11)")


def test_a_subclass_keeps_its_own_methods_in_witness_mode():
    class Labelled(WitnessController):
        def extra(self):
            return "mine"

    model = builder_module.arms.nominal_model(LETTER.followers[0].nominal)
    ctl = Labelled(
        model=model, controller=LETTER.controller, trigger=LETTER.trigger, trigger_gain=1.0
    )
    assert isinstance(ctl, Labelled) and ctl.extra() == "mine"
    ctx = ctl.CreateDefaultContext()
    ctx.SetTime(0.01)
    assert len(ctl.GetWitnessFunctions(ctx)) == 1


@pytest.mark.parametrize("mode", ["periodic", "witness"])
def test_nothing_that_changes_in_a_run_lives_outside_the_context(mode):
    """Two simulators of one diagram, the second from a clone of the first's
    initial context, interleaved: each gives the result of a run alone."""
    scenario = replace(LETTER, **{"trigger.mode": mode})
    alone = make_simulator(build_diagram(scenario))
    alone.Initialize()
    alone.AdvanceTo(0.1)
    built = build_diagram(scenario)
    first = make_simulator(built)
    first.Initialize()
    second = make_simulator(built)
    second.reset_context(first.get_context().Clone())
    second.Initialize()
    for t in (0.025, 0.05, 0.075, 0.1):
        first.AdvanceTo(t)
        second.AdvanceTo(t)
    want = _state(alone.get_context())
    for sim in (first, second):
        got = _state(sim.get_context())
        np.testing.assert_array_equal(got, want)


def _state(context) -> np.ndarray:
    xd = context.get_discrete_state()
    groups = [xd.get_vector(i).CopyToVector() for i in range(xd.num_groups())]
    return np.concatenate([context.get_continuous_state_vector().CopyToVector(), *groups])
