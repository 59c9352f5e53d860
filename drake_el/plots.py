"""Figures of the letter (Figs. 3-5) and a comparison of trigger variants.

Matplotlib's object API only (no pyplot, no global state): every function
takes data and returns a :class:`matplotlib.figure.Figure`;
:func:`save_figure` writes it as a PNG, atomically.

* :func:`observer_figure` -- Fig. 3: HODO estimate errors for several orders
  (trailing RMS together, raw errors one panel each) and the trajectory of
  tau_11 against its estimate.
* :func:`tracking_figure` -- Fig. 4: position and velocity tracking errors.
* :func:`triggers_figure` -- Fig. 5: triggering instants of each follower and
  the inter-event times.
* :func:`compare_figure` -- inter-event times of every follower for several
  variants (trigger modes, switching kinds, ...).

The lumped disturbance tau_i of eq. (3) is an acceleration
(tau_i = M_i^-1 tau-bar_i), hence the unit rad/s^2. Each figure carries a
footnote with the settings that shape it (trigger mode, min_interval,
switching, observer). Results of runs that stopped early (``complete`` False)
are plotted as far as they go, with "(stopped at t = ... s)" in the title.
"""

import io
import os
import textwrap
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from drake_el.figure_parts import (
    ORDER_NAMES,
    check_index,
    controller_note,
    finish,
    fmt_list,
    follower_colors,
    footnote,
    inter_event,
    log_grid,
    log_note,
    mark_stop,
    max_rate,
    no_data,
    observer_note,
    order_name,
    plural,
    scatter_inter_event,
    set_time_axis,
    short_reason,
    stopped,
    time_reached,
    trigger_note,
    use_log,
)
from drake_el.files import atomic_write_bytes
from drake_el.scenario_types import TriggerMode, event_keys

DPI = 150
_LINESTYLES = ["-", "--", "-.", ":"]


# ------------------------------------------------------------------ helpers


def save_figure(fig: Figure, path: str | os.PathLike) -> Path:
    """Writes ``fig`` as a PNG at ``path`` (dpi 150) atomically: a temporary
    file in the same directory, then ``os.replace``. Returns the path."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return atomic_write_bytes(path, buf.getvalue())


# ----------------------------------------------------------------- Fig. 3


def trailing_rms(t: np.ndarray, x: np.ndarray, window: float) -> np.ndarray:
    """RMS of ``x`` over the trailing window (t_k - window, t_k] at every
    sample t_k (``t`` increasing; shorter windows at the start). Any
    sampling: cumulative sums, not a fixed number of samples."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.shape != x.shape or t.ndim != 1:
        raise ValueError(f"t and x must be 1-D of one length, got {t.shape} and {x.shape}")
    if not (np.isfinite(window) and window > 0):
        raise ValueError(f"window: must be a finite number > 0, got {window!r}")
    sums = np.concatenate(([0.0], np.cumsum(x * x)))
    hi = np.arange(1, t.size + 1)
    lo = np.searchsorted(t, t - window, side="right")
    return np.sqrt((sums[hi] - sums[lo]) / (hi - lo))


RMS_WINDOW = 1.0  # s, the window of Fig. 3's trailing RMS


def observer_figure(results_by_order: dict, follower: int = 0, joint: int = 0) -> Figure:
    """Fig. 3 for the HODO orders given (``{order: Result}``): first the RMS
    of the estimate error tau_ij - tau_hat_ij over a trailing
    :data:`RMS_WINDOW` for every order (the comparison: the raw errors
    chatter in bands of similar width, so drawn over each other the last
    one hides the others), then the raw error of each order in a panel of
    its own (one y range for all), last tau_ij and tau_hat_ij of the
    highest order. ``follower`` and ``joint`` are 0-based (0, 0 is tau_11)."""
    orders = sorted(results_by_order)
    rows = len(orders) + 2 if orders else 2
    ratios = [1.3] + [0.8] * len(orders) + [1.3] if orders else [1, 1]
    fig = Figure(figsize=(8.0, 4.4 + 1.4 * len(orders)))
    axes = fig.subplots(rows, 1, sharex=True, gridspec_kw={"height_ratios": ratios})
    ax_rms, ax_traj = axes[0], axes[-1]
    i, j = follower + 1, joint + 1
    sub = f"{{{i}{j}}}"
    tau_s, hat_s = rf"$\tau_{sub}$", rf"$\hat\tau_{sub}$"
    if not orders:
        for ax in (ax_rms, ax_traj):
            no_data(ax, "no results")
        fig.suptitle("Disturbance observer: no results")
        return finish(fig, footnote(fig, "no HODO results given"))

    t_end = max(time_reached(results_by_order[m]) for m in orders)
    colors = {m: c for m, c in zip(orders, ["C1", "C2", "C0", "C3", "C4", "C5", "C6"])}
    unit = "[rad/s$^2$]"
    for ax_raw, m in zip(axes[1:-1], orders):
        r = results_by_order[m]
        check_index("follower", follower, r.tau.shape[1] if r.tau.ndim == 3 else 0)
        check_index("joint", joint, r.tau.shape[2])
        err = r.tau[:, follower, joint] - r.tau_hat[:, follower, joint]
        label = f"{order_name(m)}-order DO"
        tail = err[r.t >= 0.5 * time_reached(r)] if err.size else err
        if tail.size:
            label += f" (RMS, 2nd half: {np.sqrt(np.mean(tail**2)):.3g})"
        label += stopped(r)
        ax_rms.plot(r.t, trailing_rms(r.t, err, RMS_WINDOW), color=colors[m], lw=1.2, label=label)
        ax_raw.plot(r.t, err, color=colors[m], lw=0.6, label=f"{order_name(m)}-order DO")
        ax_raw.axhline(0.0, color="0.5", lw=0.6)
        ax_raw.set_ylabel(f"error {unit}", fontsize=8)
        ax_raw.legend(loc="lower right", fontsize=7.5, framealpha=0.85)
        ax_raw.grid(True, alpha=0.3)
    raws = axes[1:-1]
    lims = [ax.get_ylim() for ax in raws]
    for ax in raws:  # one y range: the panels compare by eye
        ax.set_ylim(min(lo for lo, _ in lims), max(hi for _, hi in lims))
    raws[0].set_title(
        f"Estimate error {tau_s} $-$ {hat_s}, one panel per order (same y range)", fontsize=10
    )
    ax_rms.set_ylim(bottom=0.0)
    ax_rms.set_ylabel(f"RMS of the error {unit}")
    ax_rms.set_title(
        f"Estimate error of the disturbance observer, follower {i}, joint {j}: "
        f"RMS over the last {RMS_WINDOW:g} s",
        fontsize=10,
    )
    ax_rms.legend(loc="upper right", fontsize=8, framealpha=0.85)
    ax_rms.grid(True, alpha=0.3)

    m_top = orders[-1]
    r = results_by_order[m_top]
    ax_traj.plot(r.t, r.tau[:, follower, joint], color="k", lw=1.2, label=f"{tau_s} (actual)")
    ax_traj.plot(
        r.t,
        r.tau_hat[:, follower, joint],
        color=colors[m_top],
        lw=1.0,
        ls="--",
        label=f"{hat_s} ({order_name(m_top)}-order DO)",
    )
    ax_traj.set_xlabel("time [s]")
    ax_traj.set_ylabel(f"{tau_s}, {hat_s} {unit}")
    ax_traj.set_title(f"Trajectory of {tau_s} and its estimate{stopped(r)}", fontsize=10)
    ax_traj.legend(loc="upper right", fontsize=8, framealpha=0.85)
    ax_traj.grid(True, alpha=0.3)
    set_time_axis(ax_traj, t_end)

    gains = "; ".join(
        f"order {m}: gains {fmt_list(results_by_order[m].scenario.observer.gains)}" for m in orders
    )
    sc = r.scenario
    obs = sc.observer
    period = f"ZOH period {obs.period:g} s" if obs.period > 0 else "continuous-time"
    note = (
        f"HODO eq. (5), K_ij = gain·I, {period} ({gains}). τ is the lumped disturbance of "
        f"eq. (3), an acceleration (M⁻¹ τ̄). {trigger_note(sc)}; {controller_note(sc)}."
    )
    return finish(fig, footnote(fig, note))


# ----------------------------------------------------------------- Fig. 4


def tracking_figure(result) -> Figure:
    """Fig. 4: position errors q_ij - q_0j (top row) and velocity errors
    v_ij - v_0j (bottom row), one column per joint, one curve per follower
    (colour and line style), one legend for the figure."""
    r = result
    n = r.q.shape[2] if r.q.ndim == 3 else len(r.scenario.leader.amplitude)
    n = max(n, 1)
    N = r.q.shape[1] if r.q.ndim == 3 else 0
    # 5 in per joint up to 16 in, and never under 2.7 in (a panel's title)
    fig = Figure(figsize=(max(min(5.0 * n, 16.0), 2.7 * n) + 0.5, 6.8))
    axes = np.asarray(fig.subplots(2, n, sharex=True, squeeze=False))
    t_end = time_reached(r)
    colors = follower_colors(N)
    quantities = [
        ("position", r.q, r.q_leader, "q", "rad"),
        ("velocity", r.v, r.v_leader, r"\dot q", "rad/s"),
    ]
    for row, (name, x, x0, sym, unit) in enumerate(quantities):
        for j in range(n):
            ax = axes[row, j]
            for i in range(N):
                style = dict(color=colors[i], ls=_LINESTYLES[i % len(_LINESTYLES)], lw=1.0)
                if r.t.shape[0] < 3:  # a run stopped at once: lines would not show
                    style.update(marker="o", ms=4)
                if x.shape[0] and x0.shape[0]:
                    ax.plot(r.t, x[:, i, j] - x0[:, j], **style)
                else:
                    ax.plot([], [], **style)
            ax.axhline(0.0, color="0.5", lw=0.6)
            ax.set_ylabel(rf"${sym}_{{i{j + 1}}} - {sym}_{{0{j + 1}}}$ [{unit}]")
            ax.set_title(f"{name} tracking error, joint {j + 1}", fontsize=10)
            ax.grid(True, alpha=0.3)
            if row == 1:
                ax.set_xlabel("time [s]")
            set_time_axis(ax, t_end)
            if not r.t.shape[0]:
                no_data(ax, "no samples")
    top = 0.96
    if N:
        handles = [
            Line2D(
                [],
                [],
                color=colors[i],
                ls=_LINESTYLES[i % len(_LINESTYLES)],
                lw=1.2,
                label=f"follower {i + 1}",
            )
            for i in range(N)
        ]
        fig.legend(
            handles=handles,
            loc="upper center",
            ncol=min(N, 6),
            fontsize=9,
            bbox_to_anchor=(0.5, 0.96),
            frameon=False,
        )
        top = 0.945 - 0.035 * ((N - 1) // 6)
    fig.suptitle(f"Position and velocity tracking errors{stopped(r)}", y=0.995)
    note = (
        f"{trigger_note(r.scenario)}; {controller_note(r.scenario)}; "
        f"{observer_note(r.scenario)}; {log_note(r)}."
    )
    return finish(fig, footnote(fig, note), top=top)


# ----------------------------------------------------------------- Fig. 5


EVENT_COLUMNS = 1100  # about the pixel columns of Fig. 5's time axis


def _event_density_rows(ax, events, t_end: float, colors, alpha: float) -> None:
    """Fig. 5 (a) when events outnumber the pixel columns: one bar per
    column and follower, as opaque as ``c`` overlapping ticks of opacity
    ``alpha`` would make it (1 - (1 - alpha)^c). Looks like the tick raster
    at this resolution, with ~1000 rectangles instead of ~10^5 paths."""
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import to_rgba

    edges = np.linspace(0.0, max(t_end, 1e-12), EVENT_COLUMNS + 1)
    polys, rgba = [], []
    for i, ev in enumerate(events):
        counts, _ = np.histogram(ev, bins=edges)
        y0, y1 = i + 1 - 0.35, i + 1 + 0.35
        base = to_rgba(colors[i])
        for k in np.flatnonzero(counts):
            x0, x1 = edges[k], edges[k + 1]
            polys.append(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))
            rgba.append((*base[:3], 1.0 - (1.0 - alpha) ** counts[k]))
    ax.add_collection(PolyCollection(polys, facecolors=rgba, edgecolors="none"))
    ax.set_xlim(0.0, t_end)


def _plot_transmissions(ax, r, N: int, colors) -> None:
    """With ``network.transmit: events``: each follower's cumulative
    transmissions (thin, dotted) over its events in panel (b)."""
    net = getattr(r.scenario, "network", None)
    packets = getattr(r, "packets", None)
    if net is None or net.transmit != "events" or packets is None:
        return
    for i in range(N):
        sent = np.unique(packets.send_time[packets.sender == i + 1])
        if sent.size:
            ax.step(
                np.concatenate(([0.0], sent)),
                np.arange(sent.size + 1),
                where="post",
                color=colors[i],
                ls=":",
                lw=0.8,
                label="transmissions (dotted)" if i == 0 else None,
            )


def triggers_figure(result) -> Figure:
    """Fig. 5: (a) a row per follower with a tick at each triggering instant
    over [0, t_final] (dense stretches shade darker), (b) the cumulative
    number of events, (c) the inter-event times t_k - t_{k-1} against t_k
    (log scale when they span a decade or more); in dynamic mode (d) eta_i
    of the dynamic rule against t."""
    r = result
    N = max(r.q.shape[1] if r.q.ndim == 3 else 0, len(r.events))
    t_end = time_reached(r)
    eta = getattr(r, "eta", None)
    ratios = [max(N, 1) * 0.45 + 0.5, 1.6, 2.1] + ([1.6] if eta is not None else [])
    fig = Figure(figsize=(9.0, 8.6 + (2.0 if eta is not None else 0.0)))
    axes = fig.subplots(
        len(ratios),
        1,
        sharex=True,
        gridspec_kw=dict(height_ratios=ratios),
    )
    ax_ev, ax_cum, ax_dt = axes[:3]
    colors = follower_colors(N)
    continuous = r.scenario.trigger.mode is TriggerMode.CONTINUOUS
    events = [
        np.asarray(r.events[i], dtype=float) if i < len(r.events) else np.zeros(0) for i in range(N)
    ]
    counts = [e.size for e in events]

    # (a) raster of the triggering instants
    if N:
        # ~1100 pixel columns: when several events share a column, translucent
        # ticks make the density visible instead of a uniform band.
        per_px = max(counts) / EVENT_COLUMNS
        if per_px <= 1.0:
            ax_ev.eventplot(
                events,
                orientation="horizontal",
                lineoffsets=np.arange(1, N + 1),
                linelengths=0.7,
                linewidths=0.7 if per_px <= 0.5 else 0.4,
                colors=colors,
                rasterized=True,
            )
        else:
            _event_density_rows(ax_ev, events, t_end, colors, max(0.12, 1.0 / per_px**0.75))
        ax_ev.set_yticks(np.arange(1, N + 1))
        ax_ev.set_yticklabels([f"follower {i + 1}" for i in range(N)])
        ax_ev.set_ylim(N + 0.6, 0.4)  # follower 1 on top
        for i in range(N):
            rate = f"\n{counts[i] / t_end:.3g} /s" if t_end > 0 and counts[i] else ""
            ax_ev.text(
                1.008,
                i + 1,
                plural(counts[i], "event") + rate,
                transform=ax_ev.get_yaxis_transform(),
                va="center",
                ha="left",
                fontsize=7.5,
                color=colors[i],
            )
    else:
        ax_ev.set_yticks([])
    if continuous:
        no_data(ax_ev, "no events (continuous control)")
    elif not any(counts):
        no_data(ax_ev, "no events")
    ax_ev.set_title(f"Triggering instants over [0, {t_end:.4g} s]{stopped(r)}")
    ax_ev.grid(True, axis="x", alpha=0.3)
    mark_stop(ax_ev, r)

    # (b) cumulative number of events
    for i in range(N):
        ev = events[i]
        if ev.size:
            ax_cum.step(
                np.concatenate(([0.0], ev)),
                np.arange(ev.size + 1),
                where="post",
                color=colors[i],
                ls=_LINESTYLES[i % len(_LINESTYLES)],
                lw=1.0,
            )
    _plot_transmissions(ax_cum, r, N, colors)
    rate = max_rate(r.scenario)
    if rate is not None and t_end > 0 and any(counts):
        ax_cum.plot(
            [0.0, t_end],
            [0.0, rate * t_end],
            color="0.4",
            ls=(0, (1, 2)),
            lw=0.9,
            label=f"bound t / {1.0 / rate:g} s (highest allowed rate)",
        )
        ax_cum.legend(loc="upper left", fontsize=7.5, framealpha=0.85)
    if continuous:
        no_data(ax_cum, "no events (continuous control)")
    ax_cum.set_ylabel("events so far [-]")
    ax_cum.set_title("Cumulative number of events", fontsize=10)
    ax_cum.grid(True, alpha=0.3)
    mark_stop(ax_cum, r)

    # (c) inter-event times
    all_dt, labels = [], []
    for i in range(N):
        ev, dt = inter_event(r, i)
        if dt.size:
            lbl = (
                f"follower {i + 1}: {plural(ev.size, 'event')}, min {dt.min():.3g} s, "
                f"median {np.median(dt):.3g} s"
            )
            scatter_inter_event(ax_dt, ev, dt, colors[i], alpha=0.7)
        else:
            lbl = f"follower {i + 1}: {plural(counts[i], 'event')}"
        labels.append(lbl)
        all_dt.append(dt)
    all_dt = np.concatenate(all_dt) if all_dt else np.zeros(0)
    if use_log(all_dt):
        ax_dt.set_yscale("log")
    trg = event_keys(r.scenario.trigger)
    if not continuous and trg.min_interval > 0 and all_dt.size:
        ax_dt.axhline(trg.min_interval, color="k", ls="--", lw=0.8)
        ax_dt.text(
            0.003,
            trg.min_interval,
            f"min_interval {trg.min_interval:g} s",
            transform=ax_dt.get_yaxis_transform(),
            va="bottom",
            ha="left",
            fontsize=7,
            bbox=dict(boxstyle="square,pad=0.1", fc="white", ec="none", alpha=0.8),
        )
    if continuous:
        no_data(ax_dt, "no events (continuous control)")
    elif not all_dt.size:
        no_data(ax_dt, "no inter-event times")
    if N:
        handles = [
            Line2D([], [], ls="none", marker="o", ms=4, color=colors[i], label=labels[i])
            for i in range(N)
        ]
        ax_dt.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.85)
    ax_dt.set_ylabel(r"inter-event time $t_k^i - t_{k-1}^i$ [s]")
    ax_dt.set_title("Inter-event times", fontsize=10)
    log_grid(ax_dt)
    mark_stop(ax_dt, r)
    ax_last = ax_dt
    if eta is not None:
        ax_eta = axes[3]
        for i in range(min(N, eta.shape[1] if eta.ndim == 2 else 0)):
            ax_eta.plot(
                r.t[: eta.shape[0]],
                eta[:, i],
                color=colors[i],
                ls=_LINESTYLES[i % len(_LINESTYLES)],
                lw=1.0,
                label=f"follower {i + 1}",
            )
        ax_eta.set_ylabel(r"$\eta_i$ [-]")
        ax_eta.set_title(
            r"Dynamic rule: $\eta_i$ (event when $\theta_i h_i \geq \eta_i$)", fontsize=10
        )
        ax_eta.grid(True, alpha=0.3)
        if N:
            ax_eta.legend(loc="upper right", fontsize=7, framealpha=0.85)
        mark_stop(ax_eta, r)
        ax_last = ax_eta
    ax_last.set_xlabel("time [s]")
    set_time_axis(ax_last, t_end)
    note = (
        f"{trigger_note(r.scenario)}; {controller_note(r.scenario)}; "
        f"{observer_note(r.scenario)}. Events are t_k, k ≥ 1 (t_0 = 0 is not an event)."
    )
    if not r.complete:
        note += f" Stopped: {short_reason(r, 120)}"
    return finish(fig, footnote(fig, note))


# ------------------------------------------------------------ comparison


def compare_figure(rows: list, follower: int | None = None) -> Figure:
    """Inter-event times of every follower (or of one, 0-based ``follower``)
    for each variant ``(label, Result)``, one subplot per variant, shared
    axes, one colour per follower; log y when the values span a decade or
    more. A red line marks where a run stopped."""
    rows = list(rows)
    k = max(len(rows), 1)
    fig = Figure(figsize=(9.0, 1.85 * k + 1.3))
    axes = np.atleast_1d(fig.subplots(k, 1, sharex=True, sharey=True, squeeze=False)[:, 0])
    data = []
    for _label, r in rows:
        if follower is None:
            which = list(range(len(r.events)))
        else:
            check_index("follower", follower, len(r.events))
            which = [follower]
        data.append([(i, *inter_event(r, i)) for i in which])
    all_dt = np.concatenate([dt for d in data for _, _, dt in d] or [np.zeros(0)])
    log = use_log(all_dt)
    t_end = max([time_reached(r) for _, r in rows] or [0.0])

    for ax, (label, r), per in zip(axes, rows, data):
        continuous = r.scenario.trigger.mode is TriggerMode.CONTINUOUS
        counts = [ev.size for _, ev, _ in per]
        dts = np.concatenate([dt for _, _, dt in per] or [np.zeros(0)])
        if follower is None:
            title = f"{label}: events {', '.join(str(c) for c in counts)}"
        else:
            title = f"{label}: {plural(counts[0] if counts else 0, 'event')}"
        if dts.size:
            title += f", min {dts.min():.3g} s, median {np.median(dts):.3g} s"
        if not r.complete:
            title += f"  (stopped at t = {time_reached(r):.4g} s: {short_reason(r)})"
        title = "\n".join(textwrap.wrap(title, 105))
        ax.set_title(title, fontsize=9, loc="left", color="k" if r.complete else "C3")
        for i, ev, dt in per:
            if dt.size:
                scatter_inter_event(ax, ev, dt, f"C{i % 10}", alpha=0.6, label=f"follower {i + 1}")
        if not dts.size:
            no_data(ax, "no events (continuous control)" if continuous else "no events")
        trg = event_keys(r.scenario.trigger)
        if not continuous and trg.min_interval > 0 and dts.size:
            ax.axhline(trg.min_interval, color="k", ls="--", lw=0.8)
        ax.text(
            0.995,
            0.96,
            trigger_note(r.scenario),
            transform=ax.transAxes,
            ha="right",
            va="top",
            fontsize=7,
            color="0.3",
            bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.8),
        )
        mark_stop(ax, r)
        ax.set_ylabel(r"$t_k - t_{k-1}$ [s]")
        log_grid(ax)
    if log:
        axes[0].set_yscale("log")
        pos = all_dt[all_dt > 0]
        axes[0].set_ylim(pos.min() / 2.0, pos.max() * 4.0)
    if not rows:
        no_data(axes[0], "no variants")
    axes[-1].set_xlabel("time [s]")
    set_time_axis(axes[-1], t_end)
    who = "every follower" if follower is None else f"follower {follower + 1}"
    fig.suptitle(f"Inter-event times of {who}")
    handles = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    if len(handles) > 1:
        labels = sorted(handles, key=lambda lab: int(lab.split()[-1]))
        axes[-1].legend(
            [handles[lab] for lab in labels],
            labels,
            loc="lower left",
            ncol=min(len(labels), 8),
            fontsize=7,
            markerscale=4,
            framealpha=0.8,
        )
    note = (
        f"Each panel: the inter-event times t_k - t_(k-1) of {who} at t_k; "
        "dashed line: the variant's min_interval (time regularization); red title and "
        "vertical line: the run stopped early there."
    )
    return finish(fig, footnote(fig, note))


__all__ = [
    "ORDER_NAMES",
    "compare_figure",
    "observer_figure",
    "save_figure",
    "tracking_figure",
    "triggers_figure",
]
