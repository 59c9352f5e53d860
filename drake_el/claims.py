"""report.md: each claim of the letter beside what reproduce's runs measured.

Library code: no printing (cli.py does that).
"""

import numpy as np

from drake_el.choices import choices_text
from drake_el.results import machine_description, metrics
from drake_el.scenario import Scenario
from drake_el.scenario_types import StopKind, TriggerMode, event_keys
from drake_el.simulate import Result
from drake_el.text import markdown_cell, markdown_table, number

ZENO_PROBE_T = 1.0  # s: reproduce's probe of the letter's trigger as written (at most)


def tracking_window(result: Result, fraction: float = 0.1) -> tuple[float, float]:
    """Largest |q_i - q_0| and |v_i - v_0| over the last ``fraction`` of the run."""
    if result.t.size == 0:
        return float("nan"), float("nan")
    w = result.t >= result.t[-1] * (1 - fraction)
    ep = np.abs(result.q[w] - result.q_leader[w][:, None, :]).max()
    ev = np.abs(result.v[w] - result.v_leader[w][:, None, :]).max()
    return float(ep), float(ev)


def observer_error_tau11(result: Result) -> float:
    """RMS of tau_11 - tau-hat_11 over the second half of the run (nan for
    a run that logged nothing)."""
    if result.t.size == 0:
        return float("nan")
    half = result.t >= 0.5 * result.t[-1]
    e = result.tau[half, 0, 0] - result.tau_hat[half, 0, 0]
    return float(np.sqrt(np.mean(e**2)))


def _short_horizon_note(main: Result) -> list[str]:
    """report.md's warning when the main run covers less than the letter's
    100 s, with the reason: it stopped early, a --t-final, or the scenario's
    own t_final."""
    letter = Scenario().t_final
    if main.t_reached >= letter:
        return []
    if not main.complete:
        why = f"the run stopped early ({main.reason})"
    elif main.t_reached < main.scenario.t_final:
        why = "`--t-final` asked for it; run `drake-el reproduce` without it for the letter's"
    else:
        why = f"the scenario's t_final is {number(main.scenario.t_final)} s"
    return [
        "",
        f"**Short horizon:** {number(main.t_reached)} s, where the letter simulates "
        f"{number(letter)} s: {why}. The verdicts judge this horizon only (Fig. 3: its second "
        "half; Fig. 4: its last 10 %).",
    ]


def _saved_verdict(saved: list, main: Result) -> str:
    """Claim 4's verdict: n/a where nothing was measured (continuous mode,
    a run shorter than 1 ms), incomplete where the run stopped."""
    if not main.complete:
        return f"run incomplete: {main.reason}"
    if any(x is None for x in saved):
        return "n/a: no fraction saved to judge (continuous control, or no 1 kHz sample)"
    if min(saved) > 0.5:
        return "holds"
    if min(saved) <= 0:
        return (
            "does not hold: "
            + ("more updates than" if min(saved) < 0 else "as many updates as")
            + " 1 kHz sampling for some follower"
        )
    return "barely: most samples trigger (the threshold shrinks while the held terms drift)"


def _tracking_residue(scenario: Scenario) -> str:
    """Why Claim 2's errors stay small but not zero, for the scenario's
    switching and trigger mode."""
    ctl = scenario.controller
    if ctl.switching == "saturation":
        return (
            f"the sat(s / {number(ctl.boundary_layer)}) boundary layer leaves s_i in a layer "
            "of its width: practical consensus"
        )
    if scenario.trigger.mode is TriggerMode.CONTINUOUS:
        return "the sign term chatters"
    return "the held sign term chatters"


def claims_report(
    by_order: dict[int, Result], zeno_probe: Result, checks: dict | None, date: str
) -> tuple[str, list[dict]]:
    """report.md: each claim of the letter beside what the runs measured."""
    orders = sorted(by_order)
    main = by_order[orders[-1]]
    rows = []

    # Claim 1: higher order, smaller observer error.
    errs = {m: observer_error_tau11(by_order[m]) for m in orders}
    errs_all = {m: float(np.mean(metrics(by_order[m])["rms_observer_error"])) for m in orders}
    decreasing = all(errs[a] > errs[b] for a, b in zip(orders, orders[1:]))
    largest = max(errs.values())
    spread = (largest - min(errs.values())) / largest if largest > 0 else 0.0
    if not all(np.isfinite(e) for e in errs.values()):
        verdict1 = "n/a: no observer error measured (a run logged nothing)"
    elif decreasing:
        verdict1 = "holds"
    elif len(orders) > 1 and min(errs[m] for m in orders[1:]) < errs[orders[0]]:
        verdict1 = (
            "partly: a higher order beats order "
            f"{orders[0]}, but the error does not decrease with every order "
            f"(relative spread {spread:.1%})"
        )
    else:
        verdict1 = "does not hold"
    stopped = [m for m in orders if not by_order[m].complete]
    if stopped:
        verdict1 = "run incomplete: order(s) " + ", ".join(map(str, stopped)) + " stopped early"
    rows.append(
        dict(
            claim="Fig. 3: the higher the HODO order, the smaller the observer error",
            measured="RMS(tau_11 - tau-hat_11), 2nd half: "
            + ", ".join(f"m={m}: {number(errs[m])}" for m in orders)
            + "; mean over followers and joints: "
            + ", ".join(f"m={m}: {number(errs_all[m])}" for m in orders),
            verdict=verdict1,
        )
    )

    # Claim 2: tracking errors converge to zero.
    ep, ev = tracking_window(main)
    m0 = metrics(main)
    fp = max(m0["final_position_error"])
    fv = max(m0["final_velocity_error"])
    if ep < 1e-3 and ev < 1e-3:
        verdict = "holds"
    elif ep < 0.05 and ev < 0.05:
        verdict = (
            f"holds approximately: errors stay within {number(ep, 2)} rad and "
            f"{number(ev, 2)} rad/s, not zero ({_tracking_residue(main.scenario)})"
        )
    else:
        verdict = "does not hold"
    rows.append(
        dict(
            claim="Fig. 4: position and velocity tracking errors converge to zero",
            measured=f"max |q_i - q_0| over the last 10% of the run: {number(ep)} rad; "
            f"max |v_i - v_0|: {number(ev)} rad/s; at t_final: {number(fp)} rad, {number(fv)} rad/s",
            verdict=verdict if main.complete else f"run incomplete: {main.reason}",
        )
    )

    # Claim 3: finitely many events, Zeno excluded (Theorem 3).
    events = m0["events_per_follower"]
    mins = m0["min_inter_event_time"]
    saved = m0["fraction_of_1khz_samples_saved"]
    mi = event_keys(main.scenario.trigger).min_interval
    zeno = zeno_probe.stop_kind is StopKind.ZENO
    if zeno_probe.complete:
        probe = f"as written (min_interval 0): no pile-up within {number(zeno_probe.t_reached)} s"
    else:
        probe = f"as written (min_interval 0): {zeno_probe.reason}"
    if zeno_probe.scenario.t_final < ZENO_PROBE_T:
        probe += (
            f" (the probe's {number(ZENO_PROBE_T)} s shortened to the runs' horizon, "
            f"{number(zeno_probe.scenario.t_final)} s)"
        )
    if zeno:
        verdict3 = (
            "does not hold for the trigger as written; finite only with time "
            "regularization, which bounds the count by construction"
        )
    elif zeno_probe.complete:
        verdict3 = "holds in this run"
    else:
        verdict3 = (
            f"not judged: the probe of the trigger as written stopped ({zeno_probe.stop_kind})"
        )
    if main.stop_kind is StopKind.ZENO:
        verdict3 = f"does not hold: the run stopped by {main.reason}"
    elif not main.complete:
        verdict3 = f"run incomplete: {main.reason}"
    rows.append(
        dict(
            claim=f"Fig. 5 / Theorem 3: finitely many triggers in [0, {number(main.t_reached)} s], "
            "no Zeno behaviour",
            measured=f"with min_interval {mi:g} s: events per follower {events}, min "
            f"inter-event times {[number(x) for x in mins]} s; {probe}",
            verdict=verdict3,
        )
    )
    rows.append(
        dict(
            claim="Event triggering reduces the update frequency",
            measured="fraction of 1 kHz samples saved per follower: "
            + ", ".join(number(x, 3) for x in saved),
            verdict=_saved_verdict(saved, main),
        )
    )

    trg = main.scenario.trigger
    if trg.mode is TriggerMode.CONTINUOUS:
        regularization = "no trigger: continuous control, nothing held"
    elif mi > 0:
        regularization = f"min_interval {mi:g} s (time regularization, not in the letter)"
    else:
        regularization = "min_interval 0 s (the letter as written)"
    lines = [
        "# drake_el reproduction of the letter's simulation",
        "",
        f"Run on {date}, {machine_description()}.",
        f"Horizon {number(main.t_reached)} s; trigger `{trg.mode}`, "
        f"switching `{main.scenario.controller.switching}`, {regularization}.",
        *_short_horizon_note(main),
        "",
        *markdown_table(
            ("claim of the letter", "measured here", "verdict"),
            ([markdown_cell(r[k]) for k in ("claim", "measured", "verdict")] for r in rows),
        ),
        "",
        "## Runs",
        "",
        *markdown_table(
            ("order", "complete", "wall time [s]", "events"),
            (
                (m, r.complete, number(r.wall_time_s, 3), metrics(r)["events_per_follower"])
                for m, r in ((m, by_order[m]) for m in orders)
            ),
        ),
    ]
    if checks is not None:
        from drake_el.theory import failed_conditions

        failed = failed_conditions(checks)
        lines += ["", "## Sufficient conditions of the letter (drake-el check)", ""]
        lines += [f"- {f}" for f in failed] or ["- all hold"]
    lines += ["", "## Choices", "", choices_text(main.scenario), ""]
    return "\n".join(lines), rows
