"""report.md's verdicts (drake_el.claims.claims_report) on runs whose
errors are set by hand."""

import dataclasses
import re

import numpy as np
import pytest

from drake_el.claims import claims_report
from drake_el.scenario import load_scenario, replace
from drake_el.simulate import run


@pytest.fixture(scope="module")
def short_run():
    return run(load_scenario(), t_final=0.05)


@pytest.mark.parametrize(
    "velocity_error, verdict",
    [
        (0.0, "holds"),
        (0.01, "holds approximately"),
        # Positions on the leader's but velocities 1 rad/s off: it said
        # "holds approximately", judging the positions only.
        (1.0, "does not hold"),
    ],
)
def test_the_fig4_verdict_needs_both_errors_small(short_run, velocity_error, verdict):
    r = dataclasses.replace(
        short_run,
        q=np.repeat(short_run.q_leader[:, None, :], 4, axis=1),
        v=np.repeat(short_run.v_leader[:, None, :], 4, axis=1) + velocity_error,
    )
    _, rows = claims_report({1: r, 2: r, 3: r}, r, None, "2026-12-14")
    (row,) = [x for x in rows if x["claim"].startswith("Fig. 4")]
    assert row["verdict"].split(":")[0] == verdict


def _stopped(r, kind):
    return dataclasses.replace(r, complete=False, stop_kind=kind, reason=f"{kind}: ...")


def test_verdicts_of_stopped_or_unmeasured_runs_say_so(short_run):
    """A probe that stalled is no Zeno evidence; claims on runs that stopped
    are incomplete; a continuous run has no samples saved to judge."""
    r = short_run
    _, rows = claims_report({1: r, 2: r, 3: r}, _stopped(r, "stalled"), None, "2026-12-14")
    by = {x["claim"].split(":")[0]: x["verdict"] for x in rows}
    assert by["Fig. 5 / Theorem 3"].startswith("not judged: the probe of the trigger as written")
    _, rows = claims_report({1: r, 2: r, 3: _stopped(r, "divergence")}, r, None, "2026-12-14")
    by = {x["claim"].split(":")[0]: x["verdict"] for x in rows}
    assert by["Fig. 3"] == "run incomplete: order(s) 3 stopped early"
    assert by["Event triggering reduces the update frequency"].startswith("run incomplete")
    cont = run(
        replace(
            load_scenario(), **{"trigger.mode": "continuous", "controller.switching": "saturation"}
        ),
        t_final=0.02,
    )
    report, rows = claims_report({1: cont, 2: cont, 3: cont}, r, None, "2026-12-14")
    by = {x["claim"].split(":")[0]: x["verdict"] for x in rows}
    assert by["Event triggering reduces the update frequency"].startswith("n/a")
    assert "no trigger: continuous control, nothing held" in report
    report, _ = claims_report({1: r, 2: r, 3: r}, r, None, "2026-12-14")
    assert "min_interval 0.001 s (time regularization, not in the letter)" in report


def test_the_zeno_probe_is_the_letters_trigger_as_written():
    from drake_el.reproduce import zeno_probe_scenario

    base = replace(load_scenario(), **{"trigger.mode": "continuous"})
    probe = zeno_probe_scenario(base)
    assert probe.trigger.mode == "witness" and probe.trigger.min_interval == 0.0


@pytest.mark.parametrize("t_final, horizon", [(None, 1.0), (5.0, 1.0), (0.05, 0.05)])
def test_zeno_probe_follows_t_final(short_run, t_final, horizon):
    """The probe of the trigger as written ran 1 s whatever --t-final said;
    it now stops at the runs' horizon when that is shorter, and report.md
    says that it was shortened."""
    from drake_el.reproduce import zeno_probe_scenario

    probe = zeno_probe_scenario(load_scenario(), t_final)
    assert probe.t_final == horizon
    r = short_run
    report, rows = claims_report(
        {1: r, 2: r, 3: r}, dataclasses.replace(r, scenario=probe), None, "2026-12-14"
    )
    (row,) = [x for x in rows if x["claim"].startswith("Fig. 5")]
    note = "(the probe's 1 s shortened to the runs' horizon, 0.05 s)"
    assert (note in row["measured"]) == (horizon < 1.0)
    assert (note in report) == (horizon < 1.0)


def _estimate_off_by(r, error: float):
    """``r`` with every estimate off by ``error`` (its own tau otherwise)."""
    return dataclasses.replace(r, tau_hat=r.tau - error)


@pytest.mark.parametrize(
    "errors, verdict",
    [
        ((0.3, 0.2, 0.1), "holds"),
        # order 2 beats order 1, order 3 does not beat order 2
        ((0.3, 0.1, 0.2), "partly: a higher order beats order 1"),
        ((0.1, 0.2, 0.3), "does not hold"),
        ((0.2, 0.2, 0.1), "partly: a higher order beats order 1"),  # not strictly smaller
        ((0.1, 0.1, 0.1), "does not hold"),
    ],
)
def test_the_fig3_verdict_follows_the_observer_errors(short_run, errors, verdict):
    by_order = {m: _estimate_off_by(short_run, e) for m, e in zip((1, 2, 3), errors)}
    _, rows = claims_report(by_order, short_run, None, "2026-12-15")
    (row,) = [x for x in rows if x["claim"].startswith("Fig. 3")]
    assert row["verdict"].startswith(verdict)
    for m, e in zip((1, 2, 3), errors):
        assert f"m={m}: {e:.3g}" in row["measured"]


@pytest.mark.parametrize(
    "count, verdict",
    [(0, "holds"), (20, "holds"), (25, "barely"), (49, "barely")],  # of 50 samples
)
def test_the_saved_updates_verdict_needs_most_samples_saved(short_run, count, verdict):
    """The short run covers 0.05 s, 50 samples at 1 kHz: more than half of
    them saved is "holds"."""
    events = [np.linspace(0.001, 0.05, count) for _ in range(4)]
    r = dataclasses.replace(short_run, events=events)
    _, rows = claims_report({1: r, 2: r, 3: r}, r, None, "2026-12-15")
    (row,) = [x for x in rows if x["claim"].startswith("Event triggering")]
    assert row["verdict"].split(":")[0] == verdict
    assert row["measured"].endswith(", ".join([f"{1 - count / 50:.3g}"] * 4))


def test_an_order_valid_only_at_the_scenarios_order_names_reproduces_truncation():
    """Hurwitz at m = 3, not with its first two matrices: `check` accepts the
    file; reproduce refuses, saying that its order 2 is the problem."""
    from drake_el.reproduce import order_scenario
    from drake_el.scenario import ScenarioError

    text = (
        "observer: {order: 3, gain_matrices: [[[20.92, -20.61], [-9.63, 12.54]], "
        "[[51.15, 123.83], [-32.06, 48.71]], [[-36.26, 47.57], [-40.02, 9.47]]]}"
    )
    base = load_scenario(data=text)
    assert order_scenario(base, 3).observer.order == 3
    with pytest.raises(ScenarioError) as info:
        order_scenario(base, 2)
    message = str(info.value)
    assert message.startswith(
        "reproduce's order-2 HODO (the first 2 of observer.gain_matrices): observer."
    )
    assert "not Hurwitz" in message and "\n" not in message


@pytest.mark.parametrize(
    "progress, message",
    [
        (3, "progress: expected a callable, got 3"),
        (lambda t: 0, "cannot be called as progress(key, t)"),
        (list(range(100_000)), "progress: expected a callable, got [0, 1, 2, 3, 4, 5, ...]"),
    ],
)
def test_reproduce_checks_its_progress_before_any_run(progress, message, tmp_path):
    from drake_el.reproduce import reproduce
    from drake_el.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=re.escape(message)):
        reproduce(tmp_path / "o", t_final=0.01, progress=progress)
    assert not (tmp_path / "o").exists()  # refused before anything was written


@pytest.mark.parametrize("count, verdict", [(50, "does not hold"), (60, "does not hold")])
def test_the_saved_updates_verdict_fails_when_nothing_is_saved(short_run, count, verdict):
    """As many events as 1 kHz samples (nothing saved), or more (compare's
    saturation variant, where the saving is negative): no reduction."""
    events = [np.linspace(0.0005, 0.05, count) for _ in range(4)]
    r = dataclasses.replace(short_run, events=events)
    _, rows = claims_report({1: r, 2: r, 3: r}, r, None, "2026-12-17")
    (row,) = [x for x in rows if x["claim"].startswith("Event triggering")]
    assert row["verdict"].split(":")[0] == verdict
    assert f"{1 - count / 50:.3g}" in row["measured"]


@pytest.mark.parametrize(
    "changes, present, absent",
    [
        ({}, "the held sign term chatters", "boundary layer"),
        (
            {"controller.switching": "saturation"},
            "sat(s / 0.01) boundary layer",
            "sign term",
        ),
        (
            {"trigger.mode": "continuous", "controller.switching": "sign"},
            "the sign term chatters",
            "held",
        ),
    ],
)
def test_the_fig4_reason_fits_the_switching(short_run, changes, present, absent):
    scenario = replace(short_run.scenario, **{"controller.boundary_layer": 0.01, **changes})
    r = dataclasses.replace(
        short_run,
        scenario=scenario,
        q=np.repeat(short_run.q_leader[:, None, :], 4, axis=1) + 0.01,
        v=np.repeat(short_run.v_leader[:, None, :], 4, axis=1),
    )
    _, rows = claims_report({1: r, 2: r, 3: r}, r, None, "2026-12-17")
    (row,) = [x for x in rows if x["claim"].startswith("Fig. 4")]
    assert row["verdict"].startswith("holds approximately")
    assert present in row["verdict"] and absent not in row["verdict"]


def _empty(r):
    """``r`` as if the run had logged nothing (t of size 0)."""
    N, n = r.q.shape[1], r.q.shape[2]
    return dataclasses.replace(
        r,
        t=np.zeros(0),
        q=np.zeros((0, N, n)),
        v=np.zeros((0, N, n)),
        u=np.zeros((0, N, n)),
        q_leader=np.zeros((0, n)),
        v_leader=np.zeros((0, n)),
        tau=np.zeros((0, N, n)),
        tau_hat=np.zeros((0, N, n)),
    )


@pytest.mark.filterwarnings("error")
def test_an_empty_run_has_no_observer_error_and_its_verdict_says_na(short_run):
    from drake_el.claims import observer_error_tau11

    empty = _empty(short_run)
    assert np.isnan(observer_error_tau11(empty))
    _, rows = claims_report({1: empty, 2: empty, 3: empty}, short_run, None, "2026-12-17")
    (row,) = [x for x in rows if x["claim"].startswith("Fig. 3")]
    assert row["verdict"].startswith("n/a")
    assert "m=1: n/a" in row["measured"]


@pytest.mark.filterwarnings("error")
def test_perfect_estimates_do_not_divide_by_zero(short_run):
    by_order = {m: _estimate_off_by(short_run, 0.0) for m in (1, 2, 3)}
    _, rows = claims_report(by_order, short_run, None, "2026-12-17")
    (row,) = [x for x in rows if x["claim"].startswith("Fig. 3")]
    assert row["verdict"].startswith("does not hold")


@pytest.mark.parametrize(
    "probe_kind, main_kind, verdict",
    [
        ("finished", "finished", "holds in this run"),
        ("zeno", "finished", "does not hold for the trigger as written"),
        ("stalled", "finished", "not judged"),
        ("finished", "zeno", "does not hold: the run stopped by"),
        ("finished", "divergence", "run incomplete"),
    ],
)
def test_the_zeno_verdict_can_fail(short_run, probe_kind, main_kind, verdict):
    probe = short_run if probe_kind == "finished" else _stopped(short_run, probe_kind)
    main = short_run if main_kind == "finished" else _stopped(short_run, main_kind)
    _, rows = claims_report({1: main, 2: main, 3: main}, probe, None, "2026-12-17")
    (row,) = [x for x in rows if x["claim"].startswith("Fig. 5")]
    assert row["verdict"].startswith(verdict)


def test_the_conditions_section_of_report_md_lists_failures_or_all_hold(short_run):
    from drake_el import theory

    r = short_run
    letter = theory.theory_report(r.scenario)
    report, _ = claims_report({1: r, 2: r, 3: r}, r, letter, "2026-12-17")
    assert "- Theorem 2: k1 = 0.9 <= 7.714" in report and "- all hold" not in report
    report, _ = claims_report({1: r, 2: r, 3: r}, r, {"assumption1": {}}, "2026-12-17")
    assert "- Assumption 1: not judged" in report
