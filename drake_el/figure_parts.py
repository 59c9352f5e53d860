"""The pieces drake_el's figures share: the notes and footnotes that state a
run's settings, time axes, the marks of a run that stopped early, and the
inter-event scatter (Matplotlib's object API only, no global state)."""

import textwrap

import numpy as np
from matplotlib.figure import Figure

from drake_el.laws import GRID_SLACK
from drake_el.scenario_types import TriggerMode

ORDER_NAMES = {1: "first", 2: "second", 3: "third", 4: "fourth", 5: "fifth"}
FOOT_FONTSIZE = 7
REASON_WIDTH = 70


def order_name(m: int) -> str:
    """'first', 'second', ... for HODO order ``m`` ('<m>th' beyond the fifth)."""
    return ORDER_NAMES.get(m, f"{m}th")


def fmt_list(values) -> str:
    """``values`` as '[a, b, ...]' with %g numbers."""
    return "[" + ", ".join(f"{float(v):g}" for v in values) + "]"


def time_reached(result) -> float:
    """The time the run reached (the x range of time plots)."""
    t_end = getattr(result, "t_reached", float("nan"))
    if not (isinstance(t_end, (int, float)) and np.isfinite(t_end) and t_end > 0):
        t = np.asarray(result.t)
        t_end = float(t[-1]) if t.size else 0.0
    return float(t_end)


def set_time_axis(ax, t_end: float) -> None:
    """The time axis from 0 to ``t_end`` (left as it is when ``t_end`` is 0)."""
    if t_end > 0:
        ax.set_xlim(0.0, t_end)


def stopped(result) -> str:
    """'' for a complete run, else ' (stopped at t = ... s)'."""
    if result.complete:
        return ""
    return f" (stopped at t = {time_reached(result):.4g} s)"


def log_note(result) -> str:
    """'logged every <log_period> s', and the final sample's time when a
    finished run ends off that grid (simulate adds a sample at t_final)."""
    period = result.scenario.simulation.log_period
    note = f"logged every {period:g} s"
    if result.t.size:
        last = float(result.t[-1])
        if abs(last - period * round(last / period)) > GRID_SLACK * max(period, last):
            note += f" and at t = {last:.6g} s"
    return note


def short_reason(result, width: int = REASON_WIDTH) -> str:
    """A run's stop reason on one line, shortened to ``width`` characters."""
    reason = " ".join(str(result.reason).split())
    return textwrap.shorten(reason, width=width, placeholder=" …") if reason else ""


def trigger_note(scenario) -> str:
    """'trigger: <mode> ..., min_interval <x> s, switching <kind>'."""
    trg, ctl = scenario.trigger, scenario.controller
    if trg.mode is TriggerMode.CONTINUOUS:
        trig = "trigger: continuous (no holding)"
    else:
        trig = f"trigger: {trg.mode} (σ = {trg.sigma:g}, a = {trg.a:g}, c = {trg.c:g})"
        if trg.mode is TriggerMode.PERIODIC:
            trig += f", period {trg.period:g} s"
        if trg.mode is TriggerMode.DYNAMIC:
            lists = [
                ", ".join(f"{v:g}" for v in getattr(trg, k)) for k in ("rate", "theta", "eta0")
            ]
            trig += f", λ = {lists[0]}, θ = {lists[1]}, η0 = {lists[2]}"
        trig += f", min_interval {trg.min_interval:g} s"
    sw = f"switching {ctl.switching}"
    if ctl.switching == "saturation":
        sw += f" (boundary layer {ctl.boundary_layer:g})"
    return f"{trig}, {sw}"


def controller_note(scenario) -> str:
    """'kappa = ..., k1 = ..., k2 = ...': the gains of eq. (11)."""
    ctl = scenario.controller
    return f"κ = {ctl.kappa:g}, k1 = {ctl.k1:g}, k2 = {ctl.k2:g}"


def observer_note(scenario) -> str:
    """The HODO's order, gains and zero-order-hold period (eq. (5))."""
    obs = scenario.observer
    gains = "matrices" if obs.gain_matrices else fmt_list(obs.gains)
    period = f"ZOH period {obs.period:g} s" if obs.period > 0 else "continuous-time"
    return f"HODO order {obs.order}, gains {gains}, {period}"


def footnote(fig: Figure, text: str, width_chars: int | None = None) -> float:
    """Writes ``text`` at the bottom left of ``fig``, wrapped to the figure
    width; returns the fraction of the height it takes (for tight_layout)."""
    if width_chars is None:
        width_chars = int(fig.get_figwidth() * 19)
    lines = textwrap.wrap(text, width=width_chars) or [""]
    fig.text(
        0.01,
        0.005,
        "\n".join(lines),
        ha="left",
        va="bottom",
        fontsize=FOOT_FONTSIZE,
        color="0.3",
    )
    line_h = FOOT_FONTSIZE * 1.35 / 72.0 / fig.get_figheight()
    return min(0.3, len(lines) * line_h + 0.012)


def finish(fig: Figure, bottom: float, top: float = 1.0) -> Figure:
    """``fig`` laid out above a footnote taking ``bottom`` of its height."""
    fig.tight_layout(rect=(0.0, bottom, 1.0, top))
    return fig


def no_data(ax, text: str) -> None:
    """``text`` in grey at the centre of ``ax`` (an empty panel)."""
    ax.text(
        0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=10, color="0.35"
    )


def follower_colors(n: int) -> list:
    """Matplotlib's ten cycle colours for ``n`` followers, repeated past ten."""
    base = [f"C{k}" for k in range(10)]
    return [base[k % 10] for k in range(n)]


def check_index(name: str, value: int, size: int) -> None:
    """Refuses (IndexError naming ``name``) an index outside 0..size-1."""
    if not (0 <= value < size):
        raise IndexError(f"{name} = {value} is out of range (0..{size - 1})")


def inter_event(result, i: int) -> tuple[np.ndarray, np.ndarray]:
    """(t_k, t_k - t_{k-1}) of follower i, k >= 1 (t_0 = 0)."""
    ev = np.asarray(result.events[i], dtype=float) if i < len(result.events) else np.zeros(0)
    dt = np.asarray(result.inter_event_times(i), dtype=float) if ev.size else np.zeros(0)
    if dt.shape != ev.shape:  # continuous mode reports no intervals
        return np.zeros(0), np.zeros(0)
    return ev, dt


def scatter_inter_event(ax, ev: np.ndarray, dt: np.ndarray, color, **style) -> None:
    """Inter-event times dt at the event times ev, as dots sized for their
    number (rasterized: there may be 10^5 of them)."""
    ax.plot(
        ev,
        dt,
        ls="none",
        marker=".",
        ms=marker_size(dt.size),
        color=color,
        rasterized=True,
        **style,
    )


def use_log(values: np.ndarray) -> bool:
    """Whether the positive ``values`` span a decade or more (a log axis)."""
    pos = values[values > 0]
    return pos.size > 0 and pos.max() / pos.min() >= 10.0


def marker_size(count: int) -> float:
    """A dot size for ``count`` dots: smaller as they get more."""
    return 4.0 if count < 300 else (2.0 if count < 5000 else 1.0)


def plural(count: int, word: str) -> str:
    """'1 event', '2 events'."""
    return f"{count} {word}" if count == 1 else f"{count} {word}s"


def max_rate(scenario) -> float | None:
    """The highest event rate the trigger allows [1/s], None if unbounded."""
    trg = scenario.trigger
    if trg.mode is TriggerMode.CONTINUOUS:
        return None
    floor = (
        max(trg.period, trg.min_interval) if trg.mode is TriggerMode.PERIODIC else trg.min_interval
    )
    return 1.0 / floor if floor > 0 else None


def log_grid(ax) -> None:
    """Major grid lines, and minor ones on the y axis."""
    ax.grid(True, which="major", alpha=0.35)
    ax.grid(True, which="minor", axis="y", alpha=0.12)


def mark_stop(ax, result) -> None:
    """A red vertical line where a run that stopped early ended."""
    if not result.complete:
        ax.axvline(time_reached(result), color="C3", lw=1.0, ls="-", alpha=0.8)
