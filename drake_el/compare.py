"""Triggering study: the letter's trigger, Zeno-free variants and baselines
on one scenario (drake-el compare). Library code: no printing."""

import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_el import keys
from drake_el.batch import BatchCase, checked_engine, run_batch
from drake_el.choices import choices_text
from drake_el.files import atomic_write_text
from drake_el.resources import check_memory
from drake_el.results import REPLAY_FILES, RUN_FILES, FolderLayout, machine_description, metrics
from drake_el.scenario import Scenario, ScenarioError, replace, validate
from drake_el.scenario_types import StopKind, TriggerMode
from drake_el.simulate import positive_number
from drake_el.text import markdown_table, number, shown


@dataclass(frozen=True)
class Variant:
    key: str
    label: str
    changes: dict
    note: str = ""


# Variant 2's trigger settings (the letter's with time regularization).
REGULARIZED = {"trigger.mode": "witness", "trigger.min_interval": 1e-3}

# The PD variants' relative trigger: sigma 0.05. With eq. (10)'s 0.3 it held
# u_i too long for PD (the held gravity terms drift): over 5 s of the letter's
# scenario, RMS tracking error 0.39-0.67 rad in each second after the first,
# against 0.088 rad over [4, 5] s with 0.05 (and 0.075 for continuous PD).
PD_TRIGGER = {"trigger.sigma": 0.05}

# The dynamic variants' rule: lambda_i = 1 /s, theta_i = 1, eta_i(0) = 1.
DYNAMIC_RULE = {
    "trigger.mode": "dynamic",
    "trigger.rate": [1.0],
    "trigger.theta": [1.0],
    "trigger.eta0": [1.0],
}

# Each variant sets only what defines it; the rest is the base's (its
# switching, for variants 2, 4 and 5). compare.md lists what each one set.
VARIANTS = (
    Variant(
        "letter",
        "1. the letter's trigger as written (witness, sign, min_interval 0)",
        {"trigger.mode": "witness", "controller.switching": "sign", "trigger.min_interval": 0.0},
        "Zeno detection on; the observer is the scenario's (default: 1 ms zero-order hold)",
    ),
    Variant(
        "regularized",
        "2. time regularization (min_interval 1 ms)",
        dict(REGULARIZED),
    ),
    Variant(
        "saturation",
        "3. boundary layer (saturation, min_interval 0)",
        {
            "trigger.mode": "witness",
            "controller.switching": "saturation",
            "trigger.min_interval": 0.0,
        },
    ),
    Variant(
        "periodic",
        "4. periodic event-triggered checks (1 ms)",
        {"trigger.mode": "periodic", "trigger.period": 1e-3, "trigger.min_interval": 0.0},
    ),
    Variant(
        "constant_threshold",
        "5. constant threshold c = 0 (outside the letter), min_interval 1 ms",
        {"trigger.mode": "witness", "trigger.c": 0.0, "trigger.min_interval": 1e-3},
        "outside the letter: it requires 0 < c < 1",
    ),
    Variant(
        "continuous",
        "6. continuous control (saturation)",
        {"trigger.mode": "continuous", "controller.switching": "saturation"},
        "sign with continuous evaluation chatters at the integrator's resolution; "
        "the baseline uses the boundary layer",
    ),
    # Girard's dynamic rule with lambda = 1 /s (eta_i forgets the slack of eq.
    # (10) over about a second), theta = 1 and eta0 = 1 (= a, the threshold's
    # initial scale): an event when h_i >= eta_i rather than h_i >= 0.
    Variant(
        "dynamic_sign",
        "7. dynamic triggering (lambda = 1, theta = 1, eta0 = 1; sign, min_interval 0)",
        {**DYNAMIC_RULE, "controller.switching": "sign", "trigger.min_interval": 0.0},
        "Girard's dynamic rule (trigger.mode: dynamic) on the letter's trigger as written",
    ),
    Variant(
        "dynamic_saturation",
        "8. dynamic triggering (lambda = 1, theta = 1, eta0 = 1; saturation, min_interval 0)",
        {**DYNAMIC_RULE, "controller.switching": "saturation", "trigger.min_interval": 0.0},
        "Girard's dynamic rule on variant 3",
    ),
    # The letter's baselines: its sliding-mode law without and with a perfect
    # estimate, and PD consensus, all on variant 2's trigger settings (the
    # base's switching).
    Variant(
        "smc_no_observer",
        "9. the letter's SMC without an observer (tau-hat = 0; as variant 2)",
        {**REGULARIZED, "controller.law": "smc", "observer.kind": "none"},
    ),
    Variant(
        "smc_ideal_observer",
        "10. the letter's SMC with the ideal observer (tau-hat = tau; as variant 2)",
        {**REGULARIZED, "controller.law": "smc", "observer.kind": "ideal"},
        "the true lumped disturbance of eq. (3): what no observer can beat",
    ),
    Variant(
        "pd_hodo",
        "11. PD consensus (kp, kd of the scenario) with the HODO (as variant 2, sigma 0.05)",
        {**REGULARIZED, **PD_TRIGGER, "controller.law": "pd", "observer.kind": "hodo"},
        "no switching term; the relative trigger ||held - current|| >= sigma ||s|| + a e^(-ct), "
        "sigma 0.05",
    ),
    Variant(
        "pd_no_observer",
        "12. PD consensus without an observer (as variant 2, sigma 0.05)",
        {**REGULARIZED, **PD_TRIGGER, "controller.law": "pd", "observer.kind": "none"},
    ),
)

#: (with the HODO, without an observer, with the ideal one): the rows the
#: report's paragraph on what the observer buys compares.
OBSERVER_ROWS = {
    "smc": ("regularized", "smc_no_observer", "smc_ideal_observer"),
    "pd": ("pd_hodo", "pd_no_observer", None),
}


OBSERVER_TITLE = "What the observer buys"

#: The columns of compare.md's table, one row per variant.
COMPARE_COLUMNS = (
    "variant",
    "ended",
    "events per follower",
    "min / median inter-event [s]",
    "1 kHz samples saved",
    "RMS / final tracking error [rad]",
    "RMS observer error, 2nd half",
    "wall [s]",
)


def observer_paragraph(rows: list[dict]) -> list[str]:
    """compare.md's lines on what the HODO buys over no observer and how
    far it is from the ideal one, in RMS tracking error and events, from
    the rows of :data:`OBSERVER_ROWS` that finished (none if none did)."""
    by_key = {r["key"]: r for r in rows if r.get("complete")}
    out = []
    for law, (hodo, none, ideal) in OBSERVER_ROWS.items():
        if hodo not in by_key or none not in by_key:
            continue
        h, z = by_key[hodo], by_key[none]

        def events(r):
            return number(float(np.mean(r["events_per_follower"])), 4)

        text = (
            f"- {'The letter' + chr(39) + 's SMC' if law == 'smc' else 'PD consensus'}: "
            f"RMS tracking error {number(h['rms_tracking_error'])} rad with the HODO, "
            f"{number(z['rms_tracking_error'])} rad without an observer "
            f"({number(z['rms_tracking_error'] / h['rms_tracking_error'], 3)} x)"
        )
        if ideal in by_key:
            text += (
                f", {number(by_key[ideal]['rms_tracking_error'])} rad with the ideal one "
                f"({number(h['rms_tracking_error'] / by_key[ideal]['rms_tracking_error'], 3)}"
                " x the HODO's)"
            )
        text += f"; events per follower (mean) {events(h)} with the HODO, {events(z)} without"
        if ideal in by_key:
            text += f", {events(by_key[ideal])} with the ideal one"
        out.append(text + ".")
    if out:
        out = [
            f"## {OBSERVER_TITLE}",
            "",
            "Same horizon and trigger settings (variant 2's; PD with its relative trigger, "
            "sigma 0.05); rows 2 and 9-12. The RMS error is over the whole run.",
            "",
            *out,
            "",
        ]
    return out


def variant_scenario(base: Scenario, variant: Variant) -> Scenario:
    """``base`` with the variant's changes (validated); every other setting
    is the base's."""
    return replace(base, **variant.changes)


def _setting(scenario: Scenario, dotted: str):
    return keys.get_or_default(scenario, keys.parse_key(dotted))


def _value_text(value) -> str:
    """A setting's value for compare.md: a name as it is, numbers with 4
    digits, anything else (a user's variant may set a followers list) as
    its short repr."""
    if isinstance(value, str):
        return value
    try:
        return number(value)
    except (TypeError, ValueError):
        return shown(value)


def changes_text(base: Scenario, variant: Variant) -> str:
    """What ``variant`` sets on ``base``, in one line: ``key: base -> value``
    for a setting it changes, ``key: value (as the base)`` for one it sets
    to the base's own value."""
    parts = []
    for key, value in variant.changes.items():
        old = _setting(base, key)
        if old == value:
            parts.append(f"{key}: {_value_text(value)} (as the base)")
        else:
            parts.append(f"{key}: {_value_text(old)} -> {_value_text(value)}")
    return "; ".join(parts) or "nothing (the base as it is)"


_VARIANT_KEY = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}")


def checked_variants(variants) -> tuple[Variant, ...]:
    """``variants`` as a tuple of Variant with distinct keys that are folder
    names (letters, digits, '_', '-', '.'); else ScenarioError naming it."""
    if isinstance(variants, Variant) or not isinstance(variants, (list, tuple)) or not variants:
        raise ScenarioError("variants: expected a non-empty list of compare.Variant")
    for v in variants:
        if not isinstance(v, Variant):
            raise ScenarioError(f"variants: expected compare.Variant entries, got {shown(v)}")
        if not isinstance(v.key, str) or not _VARIANT_KEY.fullmatch(v.key) or v.key in (".", ".."):
            raise ScenarioError(
                f"variants: key {shown(v.key)} is not a folder name (letters, digits, _ - .)"
            )
    keys = [v.key for v in variants]
    if len(set(keys)) != len(keys):
        raise ScenarioError("variants: their keys must be distinct")
    return tuple(variants)


def folder_layout(variants=VARIANTS) -> FolderLayout:
    """What compare writes: files at the top, {variants/<key>: its run's files}."""
    return FolderLayout(
        "compare",
        ("summary.json", "compare.md", "compare.png"),
        {f"variants/{v.key}": RUN_FILES + REPLAY_FILES for v in variants},
    )


def ended(result, failure: str | None = None) -> str:
    if result is None:
        return f"failed: {failure}"
    if result.complete:
        return "finished"
    if result.stop_kind is StopKind.ZENO:
        return f"stopped by Zeno detection at t = {result.t_reached:.6g} s"
    return f"stopped ({result.stop_kind}) at t = {result.t_reached:.6g} s: {result.reason}"


def _saved_text(row: dict, mode: TriggerMode) -> str:
    """The "1 kHz samples saved" cell of a variant's row."""
    if mode is TriggerMode.CONTINUOUS:
        return "n/a (no sampling: continuous control)"
    if row["t_reached"] < 1e-3:  # not one 1 kHz sample to compare with
        if row["complete"]:
            return f"n/a (horizon {number(row['t_reached'], 3)} s, under 1 ms)"
        return "n/a (stopped before 1 ms)"
    return ", ".join(number(x, 3) for x in row["fraction_saved"])


def _failed_row(v: Variant, failure: str) -> dict:
    return dict(
        key=v.key,
        label=v.label,
        note=v.note,
        ended=ended(None, failure),
        complete=False,
        stop_kind=StopKind.FAILED,
        reason=failure,
        t_reached=0.0,
    )


def compare(
    outdir: Path,
    base: Scenario,
    *,
    t_final: float | None = None,
    jobs: int | None = None,
    variants=VARIANTS,
    figure: bool = True,
    scheduler: str | None = None,
    client=None,
) -> dict:
    """Runs every variant on Dask (:func:`drake_el.runner.run_cases`) and
    writes compare.md, compare.png, summary.json and each variant's run
    folder (variants/<key>/, as soon as its run ends).

    Args:
        outdir: the results folder.
        base: the scenario every variant changes.
        t_final: the runs' horizon (default: the base's).
        variants: the variants (default: VARIANTS).
        figure: whether to write compare.png.
        jobs, scheduler, client: where the runs go (see run_cases).

    Returns:
        summary.json's content: ``complete`` once every variant has a
        result (stopped early or not; ``stopped_variants`` lists those that
        stopped), False when a variant's worker died.
    """
    # Bad input is refused before any file is written.
    validate(base)
    if t_final is not None:
        t_final = positive_number("t_final", t_final)
    jobs, scheduler = checked_engine(jobs, scheduler, client)
    variants = checked_variants(variants)
    outdir = Path(outdir)
    layout = folder_layout(variants)
    layout.check(outdir, "outdir")
    scenarios = {v.key: variant_scenario(base, v) for v in variants}
    for s in scenarios.values():
        check_memory(s, t_final or s.t_final)
    cases = [
        BatchCase(v.key, scenarios[v.key], t_final, outdir / "variants" / v.key) for v in variants
    ]

    def report(outcomes: dict) -> dict:
        return _report(outdir, base, t_final, variants, outcomes, figure)

    return run_batch(
        outdir, layout, cases, report=report, client=client, scheduler=scheduler, jobs=jobs
    )


def _report(outdir: Path, base: Scenario, t_final, variants, outcomes: dict, figure: bool) -> dict:
    """compare.md, compare.png and summary.json's content from the outcomes."""
    results = {k: o.result for k, o in outcomes.items()}
    rows = []
    for v in variants:
        r = results[v.key]
        if r is None:
            rows.append(_failed_row(v, outcomes[v.key].failure))
            continue
        m = metrics(r)
        pos = r.q - r.q_leader[:, None, :]
        rms_track = float(np.sqrt(np.mean(pos**2))) if pos.size else float("nan")
        rows.append(
            dict(
                key=v.key,
                label=v.label,
                note=v.note,
                ended=ended(r),
                complete=r.complete,
                stop_kind=r.stop_kind,
                reason=r.reason,
                t_reached=r.t_reached,
                events_per_follower=m["events_per_follower"],
                min_inter_event_time=m["min_inter_event_time"],
                median_inter_event_time=m["median_inter_event_time"],
                fraction_saved=m["fraction_of_1khz_samples_saved"],
                rms_tracking_error=rms_track,
                final_position_error=max(m["final_position_error"]),
                rms_observer_error=float(np.mean(m["rms_observer_error"])),
                wall_time_s=r.wall_time_s,
            )
        )
    lines = [
        "# Triggering study",
        "",
        f"Scenario horizon {number(t_final or base.t_final)} s, {base.num_followers} followers; "
        f"run on {time.strftime('%Y-%m-%d')}, {machine_description()}.",
        "Inter-event times count from t_0 = 0; 'saved' is 1 - events / (t / 1 ms) "
        "(negative: more updates than 1 kHz sampling).",
        "Rows of a stopped run cover [0, t reached].",
        "",
    ]
    table = []
    for r in rows:
        if r["stop_kind"] is StopKind.FAILED:
            table.append((r["label"], r["ended"], *["n/a"] * 6))
            continue
        mins = "; ".join(
            f"{number(a, 3)} / {number(b, 3)}"
            for a, b in zip(r["min_inter_event_time"], r["median_inter_event_time"])
        )
        saved = _saved_text(r, results[r["key"]].scenario.trigger.mode)
        errors = f"{number(r['rms_tracking_error'])} / {number(r['final_position_error'])}"
        observer = number(r["rms_observer_error"])
        if not r["complete"]:
            t = r["t_reached"]
            errors += f" (over [0, {number(t, 3)}] s)"
            observer += f" (over [{number(t / 2, 3)}, {number(t, 3)}] s)"
        note = f" ({r['note']})" if r["note"] else ""
        table.append(
            (
                f"{r['label']}{note}",
                r["ended"],
                r["events_per_follower"],
                mins,
                saved,
                errors,
                observer,
                number(r["wall_time_s"], 3),
            )
        )
    lines += markdown_table(COMPARE_COLUMNS, table)
    lines += ["", "## What each variant sets", ""]
    lines += [f"- {v.label}: {changes_text(base, v)}" for v in variants]
    lines += [
        "",
        "Every other setting is the base's. The base scenario: " + choices_text(base),
        "",
        *observer_paragraph(rows),
    ]
    atomic_write_text(outdir / "compare.md", "\n".join(lines))
    if figure:
        from drake_el import plots

        plots.save_figure(
            plots.compare_figure(
                [(v.label, results[v.key]) for v in variants if results[v.key] is not None]
            ),
            outdir / "compare.png",
        )
    # complete: the study ran every variant; a variant may stop early (the
    # letter's trigger as written does, by Zeno detection): listed here.
    stopped = [
        {"key": r["key"], "stop_kind": r["stop_kind"], "reason": r["reason"]}
        for r in rows
        if not r["complete"]
    ]
    failed = [r["key"] for r in rows if r["stop_kind"] is StopKind.FAILED]
    data = {
        "complete": not failed,
        "reason": "finished" if not failed else f"failed: variant(s) {', '.join(failed)}",
        "stopped_variants": stopped,
        "variants": rows,
        "choices": choices_text(base),
    }
    return data
