"""A study's table (runs.csv, runs.parquet), figures and study.md.

One row per case: its id, grid point and sample, every varied value, then
the columns of ROW_METRICS. Library code: no printing.
"""

import io
import math
import time
from pathlib import Path

import numpy as np

from drake_el.files import atomic_write_bytes, atomic_write_text
from drake_el.scenario_types import StopKind
from drake_el.text import markdown_cell, markdown_table, number

# The measured columns of a row, in order (per-follower event counts,
# events_follower<i>, follow events_total; with a network, transmissions
# per follower, transmissions_follower<i>, follow transmissions_total).
# time_to_consensus: the first time after which the largest position error
# stays within the study's tolerance (NaN: not at the end). The network's
# columns are NaN without a network.
ROW_METRICS = (
    "ended",
    "complete",
    "reason",
    "t_reached",
    "events_total",
    "min_inter_event_time",
    "median_inter_event_time",
    "fraction_saved",
    "rms_tracking_error",
    "final_position_error",
    "final_velocity_error",
    "tracking_error_last_10pct",
    "consensus",
    "rms_observer_error",
    "time_to_consensus",
    "transmissions_total",
    "packets_lost",
    "mean_held_age",
    "max_held_age",
    "wall_time_s",
    "worker",
)


def _nan_if_none(x) -> float:
    return float("nan") if x is None else float(x)


def reached_consensus(complete, window, tolerance: float) -> bool:
    """A finished run (``complete``) whose largest position error over the
    last 10 % (``window``; None or NaN: unknown) is within ``tolerance``."""
    return bool(
        complete is True
        and isinstance(window, (int, float))
        and math.isfinite(window)
        and window <= tolerance
    )


def case_metrics(outcome, tolerance: float) -> dict:
    """The measured columns of a case that has a result (see ROW_METRICS):
    events per follower and in all; the smallest and the median of every
    follower's inter-event times (from t_0 = 0); the mean fraction of 1 kHz
    samples saved; the RMS position error over every follower, joint and
    logged sample; the largest final position and velocity errors; the
    largest position error over the last 10 % of the run and whether it is
    within ``tolerance`` (consensus, for a finished run only); the mean RMS
    observer error over the second half."""
    from drake_el import network_laws
    from drake_el.claims import tracking_window
    from drake_el.results import consensus_error, metrics, network_section

    r = outcome.result
    m = metrics(r)
    iets = [r.inter_event_times(i) for i in range(r.num_followers)]
    pooled = np.concatenate(iets) if iets else np.zeros(0)
    pos = r.q - r.q_leader[:, None, :]
    saved = [x for x in m["fraction_of_1khz_samples_saved"] if x is not None]
    window, _ = tracking_window(r)
    out = {f"events_follower{i + 1}": n for i, n in enumerate(m["events_per_follower"])}
    net = network_section(r)
    if net is not None:
        for i, n in enumerate(net["transmissions_per_follower"]):
            out[f"transmissions_follower{i + 1}"] = n
    t_consensus = network_laws.consensus_time(r.t, consensus_error(r), tolerance)
    out.update(
        ended=r.stop_kind,
        complete=bool(r.complete),
        reason=r.reason,
        t_reached=float(r.t_reached),
        events_total=int(sum(m["events_per_follower"])),
        min_inter_event_time=float(pooled.min()) if pooled.size else float("nan"),
        median_inter_event_time=float(np.median(pooled)) if pooled.size else float("nan"),
        fraction_saved=float(np.mean(saved)) if saved else float("nan"),
        rms_tracking_error=float(np.sqrt(np.mean(pos**2))) if pos.size else float("nan"),
        final_position_error=float(np.max(m["final_position_error"])),
        final_velocity_error=float(np.max(m["final_velocity_error"])),
        tracking_error_last_10pct=window,
        consensus=reached_consensus(bool(r.complete), float(window), tolerance),
        rms_observer_error=float(np.mean(m["rms_observer_error"])),
        time_to_consensus=_nan_if_none(t_consensus if r.complete else None),
        transmissions_total=_nan_if_none(net and sum(net["transmissions_per_follower"])),
        packets_lost=_nan_if_none(net and net["packets_lost"]),
        mean_held_age=_nan_if_none(net and net["mean_held_age"]),
        max_held_age=_nan_if_none(net and net["max_held_age"]),
        wall_time_s=float(r.wall_time_s),
        worker=outcome.worker,
    )
    return out


def failed_metrics(outcome) -> dict:
    """The columns of a case without a result (its worker died)."""
    out = {k: float("nan") for k in ROW_METRICS}
    out.update(
        ended=StopKind.FAILED.value,
        complete=False,
        reason=outcome.failure,
        consensus=False,
        worker="",
    )
    return out


def row(case, metrics: dict) -> dict:
    """A case's row: its identity, its varied values, its metrics."""
    ident = {"case": case.case_id, "grid_point": case.grid_point, "sample": case.sample}
    varied = {k: _cell(v) for k, v in case.varied.items()}
    return {**ident, **varied, **metrics}


def _cell(value):
    """A varied value as a table cell: numbers and strings as they are,
    lists as their JSON text."""
    import json

    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return value


def columns(cases) -> list[str]:
    """The columns of a table of ``cases`` (a table without rows still has
    them): identity, the varied values' keys, the measured columns with one
    events column per follower."""
    varied = list(dict.fromkeys(k for c in cases for k in c.varied))
    followers = max((c.scenario.num_followers for c in cases), default=0)
    events = [f"events_follower{i + 1}" for i in range(followers)]
    return ["case", "grid_point", "sample", *varied, *events, *ROW_METRICS]


def table(rows: list[dict], columns: list[str] | None = None):
    """The rows as a pandas DataFrame, columns in a fixed order (those of
    ``columns`` when there is no row)."""
    import pandas as pd

    df = pd.DataFrame(rows) if rows else pd.DataFrame(columns=columns or [])
    events = sorted(
        (c for c in df.columns if c.startswith("events_follower")),
        key=lambda c: int(c.removeprefix("events_follower")),
    )
    sent = sorted(
        (c for c in df.columns if c.startswith("transmissions_follower")),
        key=lambda c: int(c.removeprefix("transmissions_follower")),
    )
    first = ["case", "grid_point", "sample"]
    known = set(first) | set(ROW_METRICS) | set(events) | set(sent)
    varied = [c for c in df.columns if c not in known]
    order = first + varied + ["ended", "complete", "reason", "t_reached"] + events
    order += sent + [c for c in ROW_METRICS if c not in order]
    return df.reindex(columns=[c for c in order if c in df.columns])


def write_tables(outdir: Path, rows: list[dict], columns: list[str] | None = None) -> None:
    """runs.csv and runs.parquet (atomic), one row per case in ``rows``;
    with no row, a header of ``columns``."""
    df = table(rows, columns)
    atomic_write_text(Path(outdir) / "runs.csv", df.to_csv(index=False))
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    atomic_write_bytes(Path(outdir) / "runs.parquet", buf.getvalue())


# ----------------------------------------------------------------- figures


def _letter_values(study) -> dict:
    """For each grid key, the letter's value there, where every place the
    key addresses holds the same value in the letter's scenario."""
    import copy

    from drake_el.scenario import Scenario
    from drake_el.study import _get, locations

    letter = Scenario()
    out = {}
    for key in study.grid:
        try:
            values = [copy.deepcopy(_get(letter, p)) for p in locations(letter, key)]
        except Exception:
            continue
        if values and all(v == values[0] for v in values):
            out[key] = _cell(values[0])
    return out


def tolerated_delay(df, tolerance: float) -> float | None:
    """The largest ``network.delay`` of the table at which every case (each
    loss rate, each draw) reached consensus within ``tolerance``, all
    smaller delays included; None when the smallest delay does not."""
    best = None
    for delay in sorted(set(df["network.delay"])):
        if not df[df["network.delay"] == delay]["consensus"].astype(bool).all():
            break
        best = float(delay)
    return best


def network_figure(study, df, header: dict):
    """A grid over ``network.delay``: the consensus error (max |q_i - q_0|
    over the last 10 % of each run) against the delay, one line per value
    of ``network.loss`` (or of the grid's other key), with the tolerance."""
    import matplotlib.pyplot as plt

    tol = study.settings.consensus_tolerance
    others = [k for k in study.grid if k != "network.delay"]
    line_key = "network.loss" if "network.loss" in study.grid else (others[0] if others else None)
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    ok = df[df["ended"] != StopKind.FAILED]
    groups = [(None, ok)] if line_key is None else list(ok.groupby(line_key, sort=True))
    for value, sel in groups:
        sel = sel.groupby("network.delay")["tracking_error_last_10pct"].max().sort_index()
        label = "all cases" if line_key is None else f"{line_key} = {value}"
        ax.plot(1e3 * sel.index.to_numpy(dtype=float), sel.to_numpy(), marker="o", label=label)
    ax.axhline(tol, color="red", ls="--", lw=0.9, label=f"tolerance {tol:g} rad")
    ax.set_yscale("log")
    ax.set_xlabel("network.delay [ms]")
    ax.set_ylabel("max |q_i - q_0|, last 10 % of the run [rad]")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=8)
    best = tolerated_delay(df, tol)
    verdict = (
        "no delay of the grid keeps every case within the tolerance"
        if best is None
        else f"every case within {tol:g} rad up to a delay of {1e3 * best:g} ms"
    )
    fig.suptitle(f"Delay and loss: {len(df)} cases, {horizon(header)}; {verdict}", fontsize=10)
    fig.tight_layout()
    return fig


def tradeoff_figure(study, df, header: dict):
    """Events against RMS tracking error, one marker per case, coloured by
    the first grid key (marker shape by the second); the cases at the
    letter's values of the keys that vary ringed in red. A grid over
    ``network.delay`` gets :func:`network_figure` instead."""
    import matplotlib.pyplot as plt

    if "network.delay" in study.grid and "network.delay" in df.columns:
        return network_figure(study, df, header)

    keys = list(study.grid)
    fig, (ax_events, ax_saved) = plt.subplots(1, 2, figsize=(11, 4.6))
    ok = df[df["ended"] != StopKind.FAILED]
    colour_key = keys[0]
    values = list(dict.fromkeys(df[colour_key]))
    cmap = plt.get_cmap("viridis", max(len(values), 2))
    markers = "osD^v<>Ph*"
    shape_values = list(dict.fromkeys(df[keys[1]])) if len(keys) > 1 else [None]
    letter = _letter_values(study)
    for ax, x in ((ax_events, "events_total"), (ax_saved, "fraction_saved")):
        for i, v in enumerate(values):
            for j, w in enumerate(shape_values):
                sel = ok[ok[colour_key] == v]
                if w is not None:
                    sel = sel[sel[keys[1]] == w]
                if sel.empty:
                    continue
                label = f"{colour_key} = {v}" + ("" if w is None else f", {keys[1]} = {w}")
                ax.scatter(
                    sel[x],
                    sel["rms_tracking_error"],
                    color=cmap(i),
                    marker=markers[j % len(markers)],
                    s=40,
                    label=label if ax is ax_events else None,
                    edgecolors="none",
                )
        # The letter's values on the keys that vary (a key with one value
        # sets the whole study apart, e.g. trigger.mode: [periodic]).
        varying = [k for k in keys if len(study.grid[k]) > 1]
        at_letter = ok
        for k in varying:
            at_letter = at_letter[at_letter[k] == letter[k]] if k in letter else at_letter[:0]
        if varying and not at_letter.empty:
            ax.scatter(
                at_letter[x],
                at_letter["rms_tracking_error"],
                s=160,
                facecolors="none",
                edgecolors="red",
                linewidths=1.5,
                label="the letter's values" if ax is ax_events else None,
            )
        ax.set_ylabel("RMS tracking error [rad]")
        ax.grid(True, alpha=0.3)
    ax_events.set_xlabel("events, all followers")
    ax_saved.set_xlabel("fraction of 1 kHz samples saved (mean over followers)")
    ax_events.legend(fontsize=7, loc="best")
    fig.suptitle(f"Event-triggering trade-off: {len(df)} cases, {horizon(header)}")
    fig.tight_layout()
    return fig


def horizon(header: dict) -> str:
    """The cases' t_final for a title: "20 s", or "per case, 0.05 to 0.1 s"
    when the study varies it."""
    if header.get("t_final") is not None:
        return f"t_final = {number(header['t_final'], 3)} s"
    lo, hi = header["t_final_range"]
    return f"t_final per case, {number(lo, 3)} to {number(hi, 3)} s"


def distributions_figure(study, df):
    """Histograms of the tracking error (last 10 % of each run) and of the
    events over the random draws, with the fraction that reached consensus."""
    import matplotlib.pyplot as plt

    tol = study.settings.consensus_tolerance
    ok = df[df["ended"] != StopKind.FAILED]
    fig, (ax_err, ax_ev) = plt.subplots(1, 2, figsize=(11, 4.2))
    err = ok["tracking_error_last_10pct"].dropna()
    if len(err):
        ax_err.hist(err, bins=min(30, max(5, len(err) // 2)), color="tab:blue")
    ax_err.axvline(tol, color="red", linestyle="--", label=f"tolerance {tol:g} rad")
    ax_err.set_xlabel("max |q_i - q_0| over the last 10 % of the run [rad]")
    ax_err.set_ylabel("cases")
    ax_err.legend(fontsize=8)
    ev = ok["events_total"].dropna()
    if len(ev):
        ax_ev.hist(ev, bins=min(30, max(5, len(ev) // 2)), color="tab:orange")
    ax_ev.set_xlabel("events, all followers")
    frac = consensus_fraction(df)
    fig.suptitle(
        f"{len(df)} random draws: {frac:.0%} reached consensus within {tol:g} rad"
        + (
            f" ({(df['ended'] == 'failed').sum()} failed)"
            if (df["ended"] == StopKind.FAILED).any()
            else ""
        )
    )
    fig.tight_layout()
    return fig


def consensus_fraction(df) -> float:
    """The fraction of the cases that reached consensus (a failed case
    counts as not)."""
    return float(df["consensus"].astype(bool).mean()) if len(df) else float("nan")


def write_figures(outdir: Path, study, rows: list[dict], header: dict) -> list[str]:
    """tradeoff.png for a grid, distributions.png for random draws
    (``header``: study.json's, for the horizon)."""
    import matplotlib.pyplot as plt

    from drake_el import plots

    df = table(rows)
    written = []
    for wanted, fig_of, name in (
        (study.grid, lambda: tradeoff_figure(study, df, header), "tradeoff.png"),
        (
            study.settings.random.samples,
            lambda: distributions_figure(study, df),
            "distributions.png",
        ),
    ):
        if wanted:
            fig = fig_of()
            try:
                plots.save_figure(fig, Path(outdir) / name)
            finally:  # pyplot keeps every figure it made until closed
                plt.close(fig)
            written.append(name)
    return written


# ---------------------------------------------------------------- study.md


def _fmt(x, digits: int = 3) -> str:
    """A Markdown table cell: text escaped, a bool as yes/no, an integer
    whole, a number by :func:`drake_el.text.number`."""
    if isinstance(x, str):
        return markdown_cell(x)
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return number(x, digits)


def _spread(series) -> str:
    s = series.dropna().astype(float)
    if not len(s):
        return "n/a"
    q = np.percentile(s, [5, 50, 95])
    return f"{_fmt(q[1])} [{_fmt(q[0])}, {_fmt(q[2])}]"


def markdown(study, rows: list[dict], header: dict) -> str:
    """study.md: what ran, how each case ended, and the numbers the study
    answers (per grid value: events and errors; over the draws: their
    spread and the consensus fraction)."""
    df = table(rows)
    n = len(df)
    ended = df["ended"].value_counts().to_dict()
    lines = [
        "# Study",
        "",
        f"{n} cases, {horizon(header)}, seed {header['seed']}; run on "
        f"{time.strftime('%Y-%m-%d')}, {header['machine']}, drake "
        f"{header['versions'].get('drake')}, drake_el {header['versions'].get('drake-el')}.",
        "How the cases ended: " + ", ".join(f"{k} {v}" for k, v in sorted(ended.items())) + ".",
        "",
    ]
    tol = study.settings.consensus_tolerance
    ok = df[df["ended"] != StopKind.FAILED]
    for key in study.grid:
        lines += [f"## By `{key}`", ""]
        lines += markdown_table(
            (
                "value",
                "cases",
                "events (all followers), mean",
                "fraction saved, mean",
                "RMS tracking error [rad], mean",
                "last-10 % error [rad], max",
                "consensus",
            ),
            (
                (
                    _fmt(v),
                    len(sel),
                    _fmt(sel["events_total"].mean()),
                    _fmt(sel["fraction_saved"].mean()),
                    _fmt(sel["rms_tracking_error"].mean()),
                    _fmt(sel["tracking_error_last_10pct"].max()),
                    f"{int(sel['consensus'].sum())} of {len(sel)}",
                )
                for v, sel in ok.groupby(key, sort=False)
            ),
        )
        lines.append("")
    if study.settings.random.samples:
        lines += [
            "## Over the random draws",
            "",
            "Median [5 %, 95 %] over the cases that have a result.",
            "",
            *markdown_table(
                ("quantity", "value"),
                (
                    ("RMS tracking error [rad]", _spread(ok["rms_tracking_error"])),
                    (
                        "max error over the last 10 % [rad]",
                        _spread(ok["tracking_error_last_10pct"]),
                    ),
                    ("events, all followers", _spread(ok["events_total"])),
                    ("fraction of 1 kHz samples saved", _spread(ok["fraction_saved"])),
                    ("RMS observer error", _spread(ok["rms_observer_error"])),
                    (
                        f"reached consensus (last-10 % error <= {tol:g} rad, run finished)",
                        f"{int(df['consensus'].sum())} of {n} "
                        f"({_fmt(100 * consensus_fraction(df))} %)",
                    ),
                ),
            ),
            "",
        ]
    lines += ["## Cases", ""]
    metric_cols = set(ROW_METRICS) | {"case", "grid_point", "sample"}
    varied_cols = [c for c in df.columns if c not in metric_cols and not c.startswith("events_")]
    cases = []
    for _, r in df.head(200).iterrows():
        varied = "; ".join(f"{c} = {_fmt(r[c], 4)}" for c in varied_cols[:4])
        if len(varied_cols) > 4:
            varied += f"; ... ({len(varied_cols)} values, see runs.csv)"
        cases.append(
            (
                r["case"],
                varied,
                _fmt(r["ended"]),
                _fmt(r["events_total"]),
                _fmt(r["rms_tracking_error"]),
                _fmt(r["consensus"]),
                _fmt(r["wall_time_s"]),
            )
        )
    if n > 200:
        cases.append(("...", f"{n - 200} more cases in runs.csv", *[""] * 5))
    lines += markdown_table(
        ("case", "varied", "ended", "events", "RMS tracking error [rad]", "consensus", "wall [s]"),
        cases,
    )
    lines.append("")
    return "\n".join(lines)


def write_markdown(outdir: Path, study, rows: list[dict], header: dict) -> None:
    atomic_write_text(Path(outdir) / "study.md", markdown(study, rows, header))
