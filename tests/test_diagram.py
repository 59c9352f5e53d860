"""The whole diagram: names, wiring, short runs, Zeno detection."""

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from drake_el import arms
from drake_el.builder import build_diagram, set_initial_conditions
from drake_el.laws import local_differences
from drake_el.scenario import load_scenario, replace
from drake_el.simulate import run
from drake_el.systems.sources import disturbance_value

LETTER = load_scenario()
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_subsystems_and_ports_are_named_after_their_agent():
    built = build_diagram(LETTER)
    names = {s.get_name() for s in built.diagram.GetSystems()}
    for i in range(1, 5):
        for part in ("plant", "observer", "controller", "disturbance", "lumped_disturbance"):
            assert f"follower{i}/{part}" in names
    assert {"leader", "graph"} <= names
    outputs = {
        built.diagram.get_output_port(k).get_name() for k in range(built.diagram.num_output_ports())
    }
    assert {"follower2/u", "follower2/tau_hat", "follower2/state", "leader/position"} <= outputs
    dot = built.diagram.GetGraphvizString(max_depth=1)
    assert "follower3/controller" in dot and "graph" in dot
    np.testing.assert_allclose(
        built.trigger_gain, 18.19, atol=0.01
    )  # ||WH|| / k_m of the default graph


@pytest.mark.parametrize("n_followers", [1, 3, 6])
def test_builds_for_any_number_of_followers(n_followers):
    from drake_el.graph import directed_ring

    A, b = directed_ring(n_followers, pinned=(1,))
    # A different state for each follower: with equal states the graph terms
    # vanish and a follower wired to another's state would go unseen.
    fol = [
        dataclasses.replace(
            LETTER.followers[k % 4],
            q0=[-1.1 + 0.1 * k, 1.1 - 0.05 * k],
            v0=[-0.8 + 0.07 * k, 0.8 + 0.03 * k],
        )
        for k in range(n_followers)
    ]
    s = replace(
        LETTER,
        **{"graph.adjacency": A.tolist(), "graph.pinning": b.tolist(), "followers": fol},
    )
    built = build_diagram(s)
    assert len(built.followers) == n_followers
    # Wiring: each controller receives its own row of eq. (7), computed by
    # the graph mux from every follower's state and the leader's.
    context = built.diagram.CreateDefaultContext()
    set_initial_conditions(built, context)
    leader_ctx = built.leader.GetMyContextFromRoot(context)
    p0 = built.leader.GetOutputPort("position").Eval(leader_ctx)
    v0 = built.leader.GetOutputPort("velocity").Eval(leader_ctx)
    q = np.array([f.q0 for f in fol], dtype=float)
    v = np.array([f.v0 for f in fol], dtype=float)
    x1r, x2r = local_differences(A, b, q, v, p0, v0)
    for i, part in enumerate(built.followers):
        ctl = part.controller
        got = ctl.get_local_differences_input_port().Eval(ctl.GetMyContextFromRoot(context))
        np.testing.assert_allclose(got, np.concatenate((x1r[i], x2r[i])), atol=1e-14)


def test_short_witness_run_respects_min_interval_and_logs_everything():
    r = run(LETTER, t_final=0.3)
    assert r.complete, r.reason
    K = r.t.shape[0]
    assert r.q.shape == (K, 4, 2) and r.q_leader.shape == (K, 2)
    np.testing.assert_allclose(r.t[-1], 0.3)
    np.testing.assert_allclose(r.q[0], np.tile([-1.1, 1.1], (4, 1)))
    np.testing.assert_allclose(r.q_leader[:, 0], np.sin(r.t), atol=1e-12)
    for i in range(4):
        assert len(r.events[i]) > 0
        iet = r.inter_event_times(i)
        assert iet.min() >= 0.001 * (1 - 1e-9)
        assert np.all(np.diff(r.events[i]) > 0)


def test_witness_events_never_come_sooner_than_min_interval():
    """Over 0.4 s both kinds of event occur: witness crossings and events
    taken by the periodic check at the end of a blackout. Neither may follow
    another event sooner than min_interval (a witness left active after a
    check's event once did)."""
    r = run(LETTER, t_final=0.4)
    assert r.complete, r.reason
    # Unrestricted updates: the observers' 400 updates, their initialization
    # and the witness events.
    assert r.stats["unrestricted_updates"] > 401 + 100
    on_grid = [np.isclose(e / 1e-3, np.round(e / 1e-3), rtol=0, atol=1e-6) for e in r.events]
    assert all(g.any() and (~g).any() for g in on_grid)  # both kinds, every follower
    for i in range(4):
        assert r.inter_event_times(i).min() >= 0.001 * (1 - 1e-9), f"follower {i + 1}"


THREE_LINK = load_scenario(Path(__file__).resolve().parent.parent / "examples" / "three_link.yaml")


@pytest.mark.parametrize("scenario", [LETTER, THREE_LINK], ids=["letter", "three_link"])
def test_lumped_disturbance_is_the_true_one(scenario):
    """tau_i logged by the monitor equals xdot_i2 - f_i - g_i u_i computed from
    the actual arm and tau*_i (eq. (3)), independently of the simulated plant
    (two links: the closed form; three: a second plant of the actual arm)."""
    r = run(scenario, t_final=0.2)
    assert r.complete, r.reason
    assert r.q.shape[2] == scenario.num_joints
    for i, fc in enumerate(scenario.followers):
        actual = arms.nominal_model(fc.actual)
        nominal = arms.nominal_model(fc.nominal)
        tau_star = disturbance_value(fc.disturbance, r.t)
        for k in range(0, len(r.t), 5):
            q, v, u = r.q[k, i], r.v[k, i], r.u[k, i]
            qdd = np.linalg.solve(actual.mass_matrix(q), u + tau_star[k] - actual.bias(q, v))
            expected = qdd - nominal.nominal_acceleration(q, v, u)
            np.testing.assert_allclose(r.tau[k, i], expected, atol=1e-9)


def test_two_runs_give_the_same_result():
    a = run(LETTER, t_final=0.1)
    b = run(LETTER, t_final=0.1)
    np.testing.assert_array_equal(a.q, b.q)
    for ea, eb in zip(a.events, b.events):
        np.testing.assert_array_equal(ea, eb)


def test_letter_trigger_without_regularization_is_stopped_by_zeno_detection():
    s = replace(LETTER, **{"trigger.min_interval": 0.0})
    r = run(s, t_final=0.5)
    assert not r.complete
    assert r.stop_kind == "zeno"
    assert "follower" in r.reason and "event rate" in r.reason


@pytest.mark.parametrize("mode", ["periodic", "continuous"])
def test_other_modes_run(mode):
    s = replace(LETTER, **{"trigger.mode": mode, "controller.switching": "saturation"})
    r = run(s, t_final=0.1)
    assert r.complete, r.reason
    if mode == "continuous":
        assert all(len(e) == 0 for e in r.events)
    else:
        for i in range(4):
            ev = r.events[i]
            assert len(ev) > 0
            np.testing.assert_allclose(ev / 0.001, np.round(ev / 0.001), atol=1e-6)


@pytest.mark.parametrize("log_period", [0.01, 1.0e300])
def test_a_finished_run_logs_its_end_time(log_period):
    """t_final = 0.055 s is off the 0.01 s log grid (and a log period beyond
    the run has only t = 0 on it): the log still ends at t_final, with the
    values a run logged every 5 ms has there (same steps, same events)."""
    s = replace(LETTER, **{"trigger.mode": "periodic", "simulation.log_period": log_period})
    r = run(s, t_final=0.055)
    assert r.complete, r.reason
    grid = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05] if log_period == 0.01 else [0.0]
    np.testing.assert_allclose(r.t, grid + [0.055], rtol=1e-12)
    fine = run(replace(s, **{"simulation.log_period": 0.005}), t_final=0.055)
    np.testing.assert_allclose(fine.t[-1], 0.055, rtol=1e-12)
    for key in ("q", "v", "u", "tau", "tau_hat", "q_leader", "v_leader"):
        np.testing.assert_allclose(getattr(r, key)[-1], getattr(fine, key)[-1], atol=1e-12)
    assert [len(e) for e in r.events] == [len(e) for e in fine.events]


def test_checks_and_observer_updates_share_their_instants():
    """Equal periods: the trigger checks and the observer's zero-order-hold
    updates fall on the same instants k * period (one discrete update each,
    no step a few 1e-19 s after another)."""
    s = replace(LETTER, **{"trigger.mode": "periodic"})
    r = run(s, t_final=0.2)
    assert r.complete, r.reason
    # k = 0..199 (the one at t_final = 0.2 belongs to the next step): the
    # checks (discrete) and the observer updates (unrestricted, first); one
    # more of each at initialization (observers first, then the samples).
    assert r.stats["discrete_updates"] == 200 + 1
    assert r.stats["unrestricted_updates"] == 200 + 1


def _no_lumped_disturbance(period: float):
    """The letter's scenario with tau_i = 0 (no tau*, nominal = actual)."""
    s = replace(LETTER, **{"observer.period": period, "trigger.period": period or 1e-3})
    for f in s.followers:
        f.disturbance = [[], []]
        f.actual = f.nominal
    return s


def test_the_discrete_observers_bias_is_first_order_in_its_period():
    """With tau_i = 0 the continuous HODO estimates 0; the zero-order-hold
    HODO (forward Euler of eq. (5)) estimates a bias that halves with its
    period on followers 2 and 4 (the largest): the Euler step's error, not a
    drift. On followers 1 and 3 it stays about 0.002 (docs/modelling-choices.md)."""
    peaks, pinned_peaks = [], []
    for period in (1e-3, 5e-4, 2.5e-4, 0.0):
        r = run(_no_lumped_disturbance(period), t_final=0.1)
        assert r.complete, r.reason
        np.testing.assert_allclose(r.tau, 0.0, atol=1e-12)
        peaks.append(np.abs(r.tau_hat).max())
        pinned_peaks.append(np.abs(r.tau_hat[:, [0, 2]]).max())
        if period > 0:
            assert peaks[-1] == np.abs(r.tau_hat[:, [1, 3]]).max()
    assert peaks[-1] < 1e-12
    assert 0.015 < peaks[0] < 0.03  # docs/modelling-choices.md: up to about 0.02 rad/s^2 at 1 ms
    np.testing.assert_allclose(np.array(peaks[:2]) / np.array(peaks[1:3]), 2.0, rtol=0.03)
    # docs/modelling-choices.md: about 0.002 on followers 1 and 3, not halved.
    assert all(0.0015 < p < 0.0025 for p in pinned_peaks[:2]), pinned_peaks


def test_cpp_tau_hat_equals_the_observer_output():
    """The builder forms tau-hat = z_1 + K_1 v with C++ primitives; it must
    equal the observer's own output."""
    from drake_el.simulate import make_simulator

    built = build_diagram(LETTER)
    sim = make_simulator(built)
    sim.AdvanceTo(0.05)
    ctx = sim.get_context()
    for k, part in enumerate(built.followers):
        obs_ctx = part.observer.GetMyContextFromRoot(ctx)
        python_value = part.observer.get_disturbance_estimate_output_port().Eval(obs_ctx)
        cpp_value = built.diagram.GetOutputPort(f"follower{k + 1}/tau_hat").Eval(ctx)
        np.testing.assert_allclose(cpp_value, python_value, rtol=1e-12, atol=1e-12)
        assert np.linalg.norm(python_value) > 0


def test_chattering_continuous_sign_is_stopped_as_stalled():
    """sign(s) evaluated continuously chatters at the integrator's resolution;
    the run must stop with a clear reason instead of running for hours."""
    s = replace(LETTER, **{"trigger.mode": "continuous", "controller.switching": "sign"})
    r = run(s, t_final=1.0)
    assert not r.complete and r.stop_kind == "stalled"
    assert "saturation" in r.reason
    # The limit it went past, and where that came from.
    assert (
        "(more than simulation.max_steps_per_second = 100000, the default for this scenario)"
        in (r.reason)
    )
    assert r.stats["max_steps_per_second"] == 1e5


MINIMUM_PERIODS = [
    {"trigger.mode": "periodic", "trigger.period": 1e-5},
    {"observer.period": 1e-5},
]
# One follower: the steps a period asks for do not depend on their number.
ONE_FOLLOWER = {
    "followers": LETTER.followers[:1],
    "graph.adjacency": [[0.0]],
    "graph.pinning": [1.0],
}


@pytest.mark.parametrize("changes", MINIMUM_PERIODS)
def test_minimum_period_does_not_stall(changes):
    """A period of 1e-5 s (the smallest allowed) asks for 1e5 steps per
    second, which was the stall limit itself: such runs always stalled at
    t = 0.02 s (two windows of 1000 steps). The default limit now follows
    the scenario's periods."""
    r = run(replace(LETTER, **ONE_FOLLOWER, **changes), t_final=0.021)
    assert r.complete, r.reason
    assert r.stats["steps"] > 2000  # past the second window of the stall monitor
    assert r.stats["max_steps_per_second"] >= 10 / 1e-5


def test_stall_message_names_setting():
    """A limit set below what the scenario's own period asks for: the run
    stalls, and the message names both settings."""
    s = replace(
        LETTER,
        **ONE_FOLLOWER,
        **MINIMUM_PERIODS[0],
        **{"simulation.max_steps_per_second": 1e5},
    )
    r = run(s, t_final=0.021)
    assert not r.complete and r.stop_kind == "stalled"
    assert "(more than simulation.max_steps_per_second = 100000, as set)" in r.reason
    assert "trigger.period = 1e-05 s alone asks for 100000 steps/s" in r.reason
    assert "leave it out for its default, 1.021e+06 for this scenario" in r.reason
    assert "large gains" not in r.reason
    assert r.stats["max_steps_per_second"] == 1e5


@pytest.mark.parametrize(
    "changes, limit",
    [
        ({}, 111_000.0),  # 10 x (1000 + 1000 + 1000 + 100 + 2 x 4 / 0.001), the letter's
        # min_interval 0: no events counted; the floor.
        ({"trigger.min_interval": 0.0}, 1e5),
        (MINIMUM_PERIODS[0], 1_021_000.0),  # 10 x (1000 + 1e5 + 1000 + 100)
        ({"observer.period": 0.0, "trigger.mode": "continuous"}, 1e5),
        ({"simulation.max_steps_per_second": 2e4}, 2e4),  # as set
    ],
)
def test_the_default_stall_limit_follows_the_scenario(changes, limit):
    from drake_el.simulate import step_rate_limit

    assert step_rate_limit(replace(LETTER, **changes)) == limit


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"t_final": "abc"}, "t_final: expected a number"),
        ({"t_final": [0.1]}, "t_final: expected a number"),
        ({"t_final": True}, "t_final: expected a number"),
        ({"t_final": -1.0}, "t_final: must be a finite number > 0"),
        ({"chunk": -0.1}, "chunk: must be a finite number > 0"),
        ({"chunk": float("nan")}, "chunk: must be a finite number > 0"),
        ({"chunk": 0}, "chunk: must be a finite number > 0"),
        ({"chunk": 1e-9}, "chunk: must be >= 0.0001 s"),
        ({"chunk": "x"}, "chunk: expected a number"),
        ({"progress": 3}, "progress: expected a callable"),
        (
            {"progress": lambda: 0},
            "progress: test_diagram.<lambda> cannot be called as progress(t): "
            "too many positional arguments",
        ),
        (
            {"progress": lambda t, done: 0},
            "progress: test_diagram.<lambda> cannot be called as progress(t): "
            "missing a required argument: 'done'",
        ),
        ({"trigger_law": "eq10"}, "trigger_law: expected a function"),
    ],
)
def test_run_checks_its_arguments(kwargs, fragment):
    from drake_el.errors import ScenarioError

    with pytest.raises(ScenarioError, match=re.escape(fragment)):
        run(LETTER, **kwargs)


@pytest.mark.parametrize(
    "flag, shown", [("no", "'no'"), (0, "0"), (None, "None"), (np.True_, "np.True_")]
)
def test_build_diagram_takes_log_events_as_true_or_false_only(flag, shown):
    """As the controller's unrestricted_update_at_every_check: "no" is
    truthy, and was taken as True."""
    from drake_el.errors import ScenarioError

    fragment = f"log_events: expected True or False, got {shown}"
    with pytest.raises(ScenarioError, match=re.escape(fragment)) as info:
        build_diagram(LETTER, log_events=flag)
    assert "\n" not in str(info.value)


def test_log_events_false_leaves_the_trigger_loggers_out():
    assert all("trigger" in p.loggers for p in build_diagram(LETTER).followers)
    assert not any(
        "trigger" in p.loggers for p in build_diagram(LETTER, log_events=False).followers
    )


@pytest.mark.parametrize(
    "integrator, accuracy, max_step, error_control, fixed_step",
    [
        ("runge_kutta3", 1e-6, 1e-3, True, False),
        ("runge_kutta5", 1e-5, 2e-3, True, False),
        ("radau3", 1e-4, 1e-3, True, False),
        ("runge_kutta2", 1e-6, 1e-3, True, True),
        ("runge_kutta2", 1e-5, 5e-4, True, True),
        ("runge_kutta3", 1e-6, 1e-3, False, True),
        ("runge_kutta5", 1e-5, 5e-4, False, True),
    ],
)
def test_make_simulator_isolates_witnesses_to_the_accuracy(
    integrator, accuracy, max_step, error_control, fixed_step
):
    """docs/scenario.md: simulation.accuracy is the witness isolation window in
    seconds, with every integrator. Drake's window (Simulator::
    GetCurrentWitnessTimeIsolation) is 0.01 x the context accuracy under
    error control, 0.01 x it x the maximum step in fixed-step mode
    (runge_kutta2, or use_error_control: false)."""
    from drake_el.simulate import make_simulator

    changes = {
        "simulation.integration_scheme": integrator,
        "simulation.accuracy": accuracy,
        "simulation.max_step_size": max_step,
        "simulation.use_error_control": error_control,
    }
    sim = make_simulator(build_diagram(replace(LETTER, **changes)))
    integ = sim.get_integrator()
    assert integ.get_fixed_step_mode() is fixed_step
    assert integ.get_maximum_step_size() == max_step
    if not fixed_step:  # the integrator's own accuracy is Drake's SimulatorConfig's
        assert integ.get_target_accuracy() == accuracy
    window = 0.01 * sim.get_context().get_accuracy() * (max_step if fixed_step else 1.0)
    np.testing.assert_allclose(window, accuracy, rtol=1e-12)


@pytest.mark.parametrize("built", [None, LETTER, "x", 3, pytest.param(10**5000, id="huge-int")])
def test_make_simulator_refuses_anything_but_a_built_diagram(built):
    from drake_el.errors import ScenarioError
    from drake_el.simulate import make_simulator

    fragment = "built: expected the BuiltDiagram that build_diagram(scenario) returns, got "
    with pytest.raises(ScenarioError, match=re.escape(fragment)) as info:
        make_simulator(built)
    assert "\n" not in str(info.value)


def test_a_trigger_law_given_to_run_drives_every_controller():
    """Eq. (10) passed as a user's law (through the checking wrapper) gives
    the letter's run; a law that never fires gives no event at all, and a
    law returning nan stops the run with a reason naming the follower."""
    from drake_el import laws
    from drake_el.results import summary

    s = replace(LETTER, **{"trigger.mode": "periodic"})

    def my_eq10(held, current, s_i, t, params):
        return laws.trigger_function(held, current, s_i, t, params)

    letter = run(s, t_final=0.05)
    mine = run(s, t_final=0.05, trigger_law=my_eq10)
    assert letter.trigger_law == "eq. (10)"
    assert mine.trigger_law.endswith("my_eq10") and mine.complete
    np.testing.assert_array_equal(mine.q, letter.q)
    for a, b in zip(mine.events, letter.events):
        assert len(a) > 10
        np.testing.assert_array_equal(a, b)
    assert summary(mine, None)["trigger"]["law"] == mine.trigger_law

    silent = run(s, t_final=0.05, trigger_law=lambda *args: -1.0)
    assert silent.complete and all(len(e) == 0 for e in silent.events)
    # u_i stays at its initial sample, taken at t = 0 after the observer's
    # update due then; the log at t = 0, like every log, shows the values
    # from before the updates due at its instant.
    np.testing.assert_array_equal(silent.u[-1], silent.u[1])
    assert np.abs(silent.u[1] - silent.u[0]).max() > 0

    broken = run(s, t_final=0.05, trigger_law=lambda *args: float("nan"))
    assert not broken.complete and broken.stop_kind == "error"
    assert broken.reason.startswith("follower1: the trigger law ")
    assert "<lambda> returned nan at t = 0.001 s" in broken.reason

    def fails_later(held, current, s_i, t, params):
        if t > 0.02:
            raise KeyError("no such term")
        return laws.trigger_function(held, current, s_i, t, params)

    failed = run(s, t_final=0.05, trigger_law=fails_later)
    assert not failed.complete and failed.stop_kind == "error"
    assert "fails_later raised KeyError at t = 0.021 s: 'no such term'" in failed.reason
    assert failed.t_reached == pytest.approx(0.021) and failed.t[-1] == pytest.approx(0.02)


@pytest.mark.parametrize(
    "changes, fragment, absent",
    [
        (
            {"trigger.mode": "continuous", "controller.switching": "sign"},
            "sign(s) evaluated continuously chatters",
            "controller.k1",
        ),
        (
            {"simulation.max_steps_per_second": 500.0},
            "trigger.period = 0.001 s, observer.period = 0.001 s",
            "sign(s)",
        ),
        ({"controller.k1": 2000.0}, "large gains, e.g. controller.k1 = 2000", "sign(s)"),
    ],
)
def test_stall_causes_name_what_this_scenario_makes_possible(changes, fragment, absent):
    from drake_el.simulate import stall_causes

    text = stall_causes(replace(LETTER, **changes))
    assert fragment in text and absent not in text


@pytest.mark.parametrize("example", ["letter.yaml", "saturation.yaml"])
def test_no_follower_waits_with_h_non_negative_outside_its_blackout(example):
    """Witness mode with the 1 ms observer: an observer update that makes
    h_i >= 0 is taken at its instant (the observer's update is handled
    before the checks). When both were discrete updates the check read the
    estimate from before the update, and h_i stayed >= 0 until the next
    check, 1 ms later, in about half of the instants. Just after t = 0 too:
    the initial sample is taken again after the observer's first step, at
    t = 0, so h_i starts below 0. (Before, the sample held the estimate
    from before that step, and followers 1 and 3 of saturation.yaml,
    min_interval 0, sat at h_i >= 0 until 1 ms.)"""
    from drake_el.simulate import make_simulator

    scenario = load_scenario(EXAMPLES / example)
    built = build_diagram(scenario)
    sim = make_simulator(built)
    sim.Initialize()
    ctx = sim.get_context()
    waiting = np.zeros(4, dtype=int)
    for k in range(0, 41):
        sim.AdvanceTo(k * 1e-3 + 1e-9)
        for i, part in enumerate(built.followers):
            c = part.controller.GetMyContextFromRoot(ctx)
            h = part.controller.get_trigger_function_output_port().Eval(c)[0]
            t_last = part.controller.get_trigger_output_port().Eval(c)[0]
            waiting[i] += h >= 0 and not part.controller._in_blackout(ctx.get_time(), t_last)
    np.testing.assert_array_equal(waiting, 0)


@pytest.mark.parametrize(
    "changes, promised",
    [
        ({}, True),  # the letter: 1 ms observer and checks
        ({"trigger.period": 0.002}, False),  # checks on every other update
        ({"observer.period": 0.0}, False),  # no zero-order hold
    ],
)
def test_leaving_silent_witnesses_out_changes_no_event(monkeypatch, changes, promised):
    """The builder promises an unrestricted update at every check only
    where the observers' zero-order holds fall on every check time; with
    the promise the controllers leave a silent witness out. The same run
    without the promise (every witness declared, its guard silent) has the
    same events and trajectories, bit for bit, over a transient full of
    witness events."""
    import drake_el.builder as builder_module

    scenario = replace(LETTER, **changes)
    built = build_diagram(scenario)
    ctl = built.followers[0].controller
    ctx = ctl.CreateDefaultContext()
    ctx.SetTime(0.0005)  # inside the blackout after the initial sample
    assert len(ctl.GetWitnessFunctions(ctx)) == (0 if promised else 1)
    if not promised:
        return
    with_promise = run(scenario, t_final=0.3)

    make = builder_module.make_controller

    def never_promised(**kwargs):
        kwargs["unrestricted_update_at_every_check"] = False
        return make(**kwargs)

    monkeypatch.setattr(builder_module, "make_controller", never_promised)
    without = run(scenario, t_final=0.3)
    assert with_promise.complete and without.complete
    assert sum(len(e) for e in with_promise.events) > 50
    for a, b in zip(with_promise.events, without.events):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(with_promise.q, without.q)
    assert with_promise.stats["steps"] == without.stats["steps"]


def test_the_initial_sample_holds_the_initialized_estimate():
    """tau-hat(0) = 0 whatever velocity the Context starts with: the
    controllers' initial samples (discrete updates) come after the
    observers' initialization (unrestricted updates). Both unrestricted, the
    sample read the observer's default z, built from the scenario's v0."""
    from drake_el.simulate import make_simulator

    built = build_diagram(LETTER)
    sim = make_simulator(built)
    ctx = sim.get_mutable_context()
    part = built.followers[0]
    plant_ctx = part.plant.GetMyMutableContextFromRoot(ctx)
    part.plant.SetVelocities(plant_ctx, np.array([0.5, 0.2]))
    sim.Initialize()
    c = part.controller.GetMyContextFromRoot(ctx)
    held = c.get_discrete_state(part.controller.discrete_state_index("held")).value()
    np.testing.assert_allclose(held[8:10], 0.0, atol=1e-12)  # M-hat tau-hat, eq. (9)
    np.testing.assert_allclose(
        part.observer.get_disturbance_estimate_output_port().Eval(
            part.observer.GetMyContextFromRoot(ctx)
        ),
        0.0,
        atol=1e-12,
    )


def test_a_divergence_names_where_the_log_first_shows_it():
    """The bound is checked at each chunk's end (0.1 s): the reason says so,
    and when the log first shows a state past it, and whose."""
    r = run(replace(LETTER, **{"simulation.divergence_bound": 1.2}), t_final=0.3)
    assert r.stop_kind == "divergence"
    x = np.abs(np.concatenate((r.q, r.v), axis=2)).max(axis=2)  # (K, N)
    k = int(np.argmax((x > 1.2).any(axis=1)))
    who = ", ".join(f"follower{i + 1}" for i in np.flatnonzero(x[k] > 1.2))
    assert f"first past the bound in the log at t = {r.t[k]:.6g} s ({who};" in r.reason
    assert r.t[k] < r.t_reached and "checked every 0.1 s" in r.reason


def test_a_state_past_the_bound_is_a_divergence_even_when_the_steps_stall():
    """Huge gains: the arms blow up within 1.2 ms and the steps shrink; the
    stall monitor fired first and the run was reported as stalled."""
    r = run(replace(LETTER, **{"controller.k1": 1e5, "controller.k2": 1e5}), t_final=0.3)
    assert r.stop_kind == "divergence", r.reason
    assert "(the steps had stalled)" in r.reason
