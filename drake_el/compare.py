"""Triggering study: the letter's trigger, Zeno-free variants and baselines
on one scenario (drake-el compare). Library code: no printing."""

import copy
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_el.choices import choices_text
from drake_el.files import atomic_write_text, write_json
from drake_el.results import check_output_folder, machine_description, mark_started, metrics
from drake_el.scenario import Scenario, validate
from drake_el.simulate import positive_number


@dataclass(frozen=True)
class Variant:
    key: str
    label: str
    changes: dict
    note: str = ""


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
        {"trigger.mode": "witness", "controller.switching": "sign", "trigger.min_interval": 1e-3},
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
        {
            "trigger.mode": "periodic",
            "trigger.period": 1e-3,
            "controller.switching": "sign",
            "trigger.min_interval": 0.0,
        },
    ),
    Variant(
        "constant_threshold",
        "5. constant threshold c = 0 (outside the letter), min_interval 1 ms",
        {
            "trigger.mode": "witness",
            "controller.switching": "sign",
            "trigger.c": 0.0,
            "trigger.min_interval": 1e-3,
        },
        "outside the letter: it requires 0 < c < 1",
    ),
    Variant(
        "continuous",
        "6. continuous control (saturation)",
        {"trigger.mode": "continuous", "controller.switching": "saturation"},
        "sign with continuous evaluation chatters at the integrator's resolution; "
        "the baseline uses the boundary layer",
    ),
)


def variant_scenario(base: Scenario, variant: Variant) -> Scenario:
    s = copy.deepcopy(base)
    for dotted, value in variant.changes.items():
        obj = s
        *path, last = dotted.split(".")
        for p in path:
            obj = getattr(obj, p)
        setattr(obj, last, value)
    return validate(s)


def _fmt(x, d=4):
    if x is None:
        return "n/a"
    if isinstance(x, float) and not np.isfinite(x):
        return "n/a"
    return f"{x:.{d}g}"


def ended(result) -> str:
    if result.complete:
        return "finished"
    if result.stop_kind == "zeno":
        return f"stopped by Zeno detection at t = {result.t_reached:.6g} s"
    return f"stopped ({result.stop_kind}) at t = {result.t_reached:.6g} s: {result.reason}"


def compare(
    outdir: Path,
    base: Scenario,
    *,
    t_final: float | None = None,
    jobs: int | None = None,
    variants=VARIANTS,
    figure: bool = True,
) -> dict:
    """Runs every variant; writes compare.md, compare.png, summary.json and
    each variant's run folder (variants/<key>/)."""
    from drake_el.reproduce import checked_jobs, run_many

    # Bad input is refused before any file is written.
    validate(base)
    if t_final is not None:
        t_final = positive_number("t_final", t_final)
    jobs = checked_jobs(jobs)
    outdir = Path(outdir)
    check_output_folder(outdir, "compare", "outdir")
    scenarios = {v.key: variant_scenario(base, v) for v in variants}
    mark_started(outdir, "compare")
    # Each variant's folder is written as soon as its run ends (and, after a
    # Ctrl-C, with its partial results): see reproduce.run_many.
    results = run_many(
        scenarios,
        t_final=t_final,
        jobs=jobs,
        outdirs={v.key: outdir / "variants" / v.key for v in variants},
    )
    rows = []
    for v in variants:
        r = results[v.key]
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
        f"Scenario horizon {_fmt(t_final or base.t_final)} s, {base.num_followers} followers; "
        f"run on {time.strftime('%Y-%m-%d')}, {machine_description()}.",
        "Inter-event times count from t_0 = 0; 'saved' is 1 - events / (t / 1 ms) "
        "(negative: more updates than 1 kHz sampling).",
        "Rows of a stopped run cover [0, t reached].",
        "",
        "| variant | ended | events per follower | min / median inter-event [s] | "
        "1 kHz samples saved | RMS / final tracking error [rad] | "
        "RMS observer error, 2nd half | "
        "wall [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        mins = "; ".join(
            f"{_fmt(a, 3)} / {_fmt(b, 3)}"
            for a, b in zip(r["min_inter_event_time"], r["median_inter_event_time"])
        )
        if all(x is None for x in r["fraction_saved"]) and r["t_reached"] >= 1e-3:
            saved = "n/a (no sampling: continuous control)"
        elif r["t_reached"] < 1e-3:
            saved = "n/a (stopped before 1 ms)"
        else:
            saved = ", ".join(_fmt(x, 3) for x in r["fraction_saved"])
        errors = f"{_fmt(r['rms_tracking_error'])} / {_fmt(r['final_position_error'])}"
        observer = _fmt(r["rms_observer_error"])
        if not r["complete"]:
            t = r["t_reached"]
            errors += f" (over [0, {_fmt(t, 3)}] s)"
            observer += f" (over [{_fmt(t / 2, 3)}, {_fmt(t, 3)}] s)"
        note = f" ({r['note']})" if r["note"] else ""
        lines.append(
            f"| {r['label']}{note} | {r['ended']} | {r['events_per_follower']} | {mins} | "
            f"{saved} | {errors} | {observer} | {_fmt(r['wall_time_s'], 3)} |"
        )
    lines += [
        "",
        "The base scenario (each variant changes what its row says): " + choices_text(base),
        "",
    ]
    atomic_write_text(outdir / "compare.md", "\n".join(lines))
    if figure:
        from drake_el import plots

        plots.save_figure(
            plots.compare_figure([(v.label, results[v.key]) for v in variants]),
            outdir / "compare.png",
        )
    # complete: the study ran every variant; a variant may stop early (the
    # letter's trigger as written does, by Zeno detection): listed here.
    stopped = [
        {"key": r["key"], "stop_kind": r["stop_kind"], "reason": r["reason"]}
        for r in rows
        if not r["complete"]
    ]
    data = {
        "complete": True,
        "reason": "finished",
        "stopped_variants": stopped,
        "variants": rows,
        "choices": choices_text(base),
    }
    write_json(outdir / "summary.json", data)
    return data
