"""Tests of drake_el.plots on synthetic Results, plus one short real run."""

import io
import os

import numpy as np
import pytest
from matplotlib.figure import Figure

from drake_el import plots
from drake_el.scenario import load_scenario, replace
from drake_el.simulate import Result

N, n = 4, 2


@pytest.fixture(scope="module")
def scenario():
    return load_scenario()


def make_result(
    scenario,
    *,
    K=201,
    t_final=2.0,
    events_per_follower=50,
    complete=True,
    reason="finished",
    order=None,
):
    """A made-up Result: decaying tracking errors, a sinusoidal disturbance
    and its estimate, events at log-spaced intervals."""
    rng = np.random.default_rng(0)
    sc = scenario
    if order is not None:
        gains = [20.0, 100.0, 50.0][:order]
        sc = replace(scenario, **{"observer.order": order, "observer.gains": gains})
    t = np.linspace(0.0, t_final, K)
    q_leader = np.stack([np.sin(t), np.cos(t)], axis=1)
    v_leader = np.stack([np.cos(t), -np.sin(t)], axis=1)
    decay = np.exp(-t)[:, None, None] * rng.uniform(0.5, 1.5, (1, N, n))
    q = q_leader[:, None, :] + decay
    v = v_leader[:, None, :] - decay
    tau = 0.3 * np.sin(t)[:, None, None] * np.ones((1, N, n))
    tau_hat = tau - 0.1 * np.exp(-(order or 3) * t)[:, None, None]
    events = []
    for i in range(N):
        if events_per_follower:
            dt = np.geomspace(1e-3, 5e-2, events_per_follower) * (1 + 0.1 * i)
            ev = np.cumsum(rng.permutation(dt))
            events.append(ev[ev <= t_final])
        else:
            events.append(np.zeros(0))
    return Result(
        scenario=sc,
        t=t,
        q=q,
        v=v,
        u=np.zeros_like(q),
        tau=tau,
        tau_hat=tau_hat,
        q_leader=q_leader,
        v_leader=v_leader,
        events=events,
        complete=complete,
        reason=reason,
        t_reached=float(t[-1]) if K else 0.0,
        wall_time_s=0.0,
    )


def legend_texts(fig: Figure) -> list[str]:
    out = [t.get_text() for lg in fig.legends for t in lg.get_texts()]
    for ax in fig.axes:
        lg = ax.get_legend()
        if lg is not None:
            out += [t.get_text() for t in lg.get_texts()]
    return out


def all_labels(fig: Figure) -> str:
    return " | ".join(ax.get_xlabel() + " | " + ax.get_ylabel() for ax in fig.axes)


def footnote(fig: Figure) -> str:
    return " ".join(t.get_text() for t in fig.texts)


def test_observer_figure_three_orders(scenario):
    rs = {m: make_result(scenario, order=m) for m in (1, 2, 3)}
    fig = plots.observer_figure(rs)
    assert isinstance(fig, Figure)
    # trailing RMS of every order, one raw-error panel per order, trajectory
    assert len(fig.axes) == 5
    rms, *raws, bottom = fig.axes
    assert len(rms.get_lines()) == 3
    for ax, m in zip(raws, (1, 2, 3)):
        err = rs[m].tau[:, 0, 0] - rs[m].tau_hat[:, 0, 0]
        (line,) = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]
        np.testing.assert_allclose(line.get_ydata(), err)
        assert ax.get_legend().get_texts()[0].get_text() == f"{plots.ORDER_NAMES[m]}-order DO"
    assert len({ax.get_ylim() for ax in raws}) == 1  # one y range
    rms_lines = [ln for ln in rms.get_lines()]
    for line, m in zip(rms_lines, (1, 2, 3)):
        err = rs[m].tau[:, 0, 0] - rs[m].tau_hat[:, 0, 0]
        np.testing.assert_allclose(
            line.get_ydata(), plots.trailing_rms(rs[m].t, err, plots.RMS_WINDOW)
        )
    texts = [t.get_text() for t in rms.get_legend().get_texts()]
    for name in ("first-order DO", "second-order DO", "third-order DO"):
        assert sum(name in s and "RMS, 2nd half" in s for s in texts) == 1
    assert any("third-order" in s for s in bottom.get_legend().get_texts() for s in [s.get_text()])
    labels = all_labels(fig)
    assert "time [s]" in labels
    assert all("[rad/s$^2$]" in ax.get_ylabel() for ax in fig.axes)
    assert "trigger: witness" in footnote(fig) and "min_interval" in footnote(fig)


def test_observer_figure_single_order_and_other_follower(scenario):
    fig = plots.observer_figure({3: make_result(scenario)}, follower=2, joint=1)
    assert len(fig.axes) == 3
    texts = legend_texts(fig)
    assert sum("-order DO" in s and "RMS" in s for s in texts) == 1
    assert r"\tau_{32}" in fig.axes[1].get_title()
    # -1 would be the last follower to numpy: refused as 7 is, by our message
    for follower in (7, -1):
        with pytest.raises(IndexError, match=rf"follower = {follower} is out of range \(0\.\.3\)"):
            plots.observer_figure({3: make_result(scenario)}, follower=follower)


@pytest.mark.parametrize(
    "t, x, window, expected",
    [
        # constant: RMS = |c| wherever the window starts
        ([0.0, 1.0, 2.0, 3.0], [-2.0, -2.0, -2.0, -2.0], 1.5, [2.0, 2.0, 2.0, 2.0]),
        # window (t - 2, t]: the last two samples, once there are two
        ([0.0, 1.0, 2.0, 3.0], [3.0, 4.0, 0.0, 0.0], 2.0, [3.0, 5 / 2**0.5, 2**0.5 * 2, 0.0]),
        # uneven sampling: the window is in seconds, not samples
        ([0.0, 0.1, 0.2, 1.0], [1.0, 1.0, 1.0, 3.0], 0.5, [1.0, 1.0, 1.0, 3.0]),
        ([], [], 1.0, []),
    ],
)
def test_trailing_rms_table(t, x, window, expected):
    got = plots.trailing_rms(np.array(t), np.array(x), window)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


def test_trailing_rms_of_a_sine_is_its_amplitude_over_sqrt2():
    t = np.arange(0.0, 10.0, 1e-3)
    x = 0.7 * np.sin(2 * np.pi * t)
    rms = plots.trailing_rms(t, x, 1.0)
    np.testing.assert_allclose(rms[t >= 1.0], 0.7 / np.sqrt(2), rtol=2e-3)


@pytest.mark.parametrize("window", [0.0, -1.0, float("nan"), float("inf")])
def test_trailing_rms_refuses_bad_windows(window):
    with pytest.raises(ValueError, match="window"):
        plots.trailing_rms(np.zeros(3), np.zeros(3), window)


def test_trailing_rms_refuses_mismatched_sizes():
    with pytest.raises(ValueError, match="one length"):
        plots.trailing_rms(np.zeros(3), np.zeros(4), 1.0)


def test_tracking_figure(scenario):
    r = make_result(scenario)
    fig = plots.tracking_figure(r)
    assert len(fig.axes) == 4
    # the curves are the errors: follower i's joint j less the leader's
    panels = [(r.q, r.q_leader, j) for j in range(n)] + [(r.v, r.v_leader, j) for j in range(n)]
    for ax, (x, x0, j) in zip(fig.axes, panels):
        curves = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]
        for i, line in enumerate(curves):
            np.testing.assert_allclose(line.get_xdata(), r.t)
            np.testing.assert_allclose(line.get_ydata(), x[:, i, j] - x0[:, j])
    labels = all_labels(fig)
    assert "[rad]" in labels and "[rad/s]" in labels and "time [s]" in labels
    texts = legend_texts(fig)
    for i in range(1, N + 1):
        assert f"follower {i}" in texts
    # one curve per follower in every panel
    for ax in fig.axes:
        assert len([ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]) == N
    assert "switching sign" in footnote(fig)


@pytest.mark.parametrize(
    "t, expected, unexpected",
    [
        (np.linspace(0.0, 2.0, 201), "logged every 0.01 s.", "and at"),
        # A finished run off the log grid: simulate adds a sample at t_final.
        (np.append(np.linspace(0.0, 2.05, 206), 2.055), "every 0.01 s and at t = 2.055 s.", None),
    ],
)
def test_tracking_footnote_names_the_log_times(scenario, t, expected, unexpected):
    r = make_result(scenario, K=t.size, t_final=float(t[-1]))
    r.t[:] = t
    text = " ".join(footnote(plots.tracking_figure(r)).split())
    assert expected in text
    if unexpected is not None:
        assert unexpected not in text


def test_triggers_figure(scenario):
    r = make_result(scenario)
    fig = plots.triggers_figure(r)
    assert len(fig.axes) == 3
    ax_ev, _ax_cum, ax_dt = fig.axes
    assert ax_dt.get_yscale() == "log"  # 1 ms .. 50 ms span more than a decade
    assert "[s]" in ax_dt.get_ylabel() and ax_dt.get_xlabel() == "time [s]"
    ticks = [t.get_text() for t in ax_ev.get_yticklabels()]
    assert ticks == [f"follower {i}" for i in range(1, N + 1)]
    texts = legend_texts(fig)
    for i in range(N):
        assert any(s.startswith(f"follower {i + 1}: {r.events[i].size} events") for s in texts)
    assert "min_interval 0.001 s" in footnote(fig)


def test_triggers_figure_many_events_draws_densities(scenario):
    """More events than pixel columns: one bar per column and follower (no
    timed assert: speed is the benchmark's business), darker where denser."""
    r = make_result(scenario, K=2001, t_final=20.0, events_per_follower=0)
    rng = np.random.default_rng(0)
    dense = np.sort(np.concatenate((rng.uniform(0, 10.0, 18000), rng.uniform(10.0, 20.0, 2000))))
    r.events = [dense] + [np.sort(rng.uniform(0, 20.0, 20000)) for _ in range(N - 1)]
    fig = plots.triggers_figure(r)
    fig.savefig(io.BytesIO(), format="png", dpi=150)
    assert any("20000 events" in s for s in legend_texts(fig))
    ax_ev = fig.axes[0]
    (bars,) = ax_ev.collections
    assert len(bars.get_paths()) <= N * plots.EVENT_COLUMNS
    alphas = bars.get_facecolors()[:, 3]
    corner = np.array([p.vertices[0] for p in bars.get_paths()])  # (x0, y0) of each bar
    row1 = np.abs(corner[:, 1] - (1 - 0.35)) < 1e-9  # follower 1: 9x denser in [0, 10 s]
    early, late = row1 & (corner[:, 0] < 10.0), row1 & (corner[:, 0] >= 10.0)
    assert alphas[early].mean() > alphas[late].mean() + 0.2


def test_stopped_and_empty_results(scenario, tmp_path):
    r = make_result(
        scenario,
        K=51,
        t_final=0.5,
        complete=False,
        reason="Zeno detection: follower2 had 20 events within 2e-07 s at t = 0.5 s "
        "(event rate 1e8 /s), far too many events to continue",
    )
    for fig in (plots.tracking_figure(r), plots.triggers_figure(r)):
        assert "(stopped at t = 0.5 s)" in " ".join(
            [fig.get_suptitle()] + [a.get_title() for a in fig.axes]
        )
    fig = plots.observer_figure({3: r})
    assert "(stopped at t = 0.5 s)" in fig.axes[-1].get_title()

    empty = make_result(scenario, K=0, events_per_follower=0, complete=False, reason="error")
    for fig in (
        plots.observer_figure({3: empty}),
        plots.tracking_figure(empty),
        plots.triggers_figure(empty),
        plots.compare_figure([("empty", empty)]),
        plots.observer_figure({}),
        plots.compare_figure([]),
    ):
        plots.save_figure(fig, tmp_path / "empty.png")
        assert (tmp_path / "empty.png").stat().st_size > 0


def test_compare_figure(scenario):
    base = make_result(scenario)
    cont = make_result(replace(scenario, **{"trigger.mode": "continuous"}), events_per_follower=0)
    stopped = make_result(scenario, complete=False, reason="Zeno detection: " + "x" * 300)
    rows = [("letter", base), ("continuous", cont), ("min_interval 0", stopped)]
    fig = plots.compare_figure(rows, follower=1)
    axes = list(fig.axes)
    assert len(axes) == 3
    assert axes[0].get_yscale() == "log"
    assert axes[-1].get_xlabel() == "time [s]"
    assert all("[s]" in ax.get_ylabel() for ax in axes)
    assert axes[0].get_title(loc="left").startswith(f"letter: {base.events[1].size} events")
    assert any("no events (continuous control)" in t.get_text() for t in axes[1].texts)
    title = axes[2].get_title(loc="left")
    assert "stopped at t = 2 s" in title and "Zeno detection" in title
    assert len(title) < 160  # the reason is shortened
    assert "follower 2" in fig.get_suptitle()


def test_save_figure_atomic(scenario, tmp_path):
    fig = plots.tracking_figure(make_result(scenario))
    out = plots.save_figure(fig, tmp_path / "sub" / "fig4.png")
    assert out == tmp_path / "sub" / "fig4.png"
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    assert os.listdir(out.parent) == ["fig4.png"]  # no temporary file left
    # overwriting works and still leaves one file
    plots.save_figure(plots.triggers_figure(make_result(scenario)), out)
    assert os.listdir(out.parent) == ["fig4.png"]


def test_save_figure_failure_leaves_no_temp(tmp_path):
    class Broken(Figure):
        def savefig(self, *a, **k):
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        plots.save_figure(Broken(), tmp_path / "x.png")
    assert os.listdir(tmp_path) == []


def test_real_short_run(scenario, tmp_path):
    from drake_el.simulate import run

    r = run(scenario, t_final=0.5)
    figs = {
        "fig3.png": plots.observer_figure({3: r}),
        "fig4.png": plots.tracking_figure(r),
        "fig5.png": plots.triggers_figure(r),
        "cmp.png": plots.compare_figure([("letter", r)]),
    }
    for name, fig in figs.items():
        path = plots.save_figure(fig, tmp_path / name)
        assert path.stat().st_size > 5000
    assert sorted(os.listdir(tmp_path)) == sorted(figs)
    assert len(figs["fig5.png"].axes) == 3


def test_compare_figure_shows_every_follower_by_default(scenario):
    base = make_result(scenario)
    fig = plots.compare_figure([("letter", base)])
    counts = ", ".join(str(len(e)) for e in base.events)
    assert fig.axes[0].get_title(loc="left").startswith(f"letter: events {counts}")
    assert "every follower" in fig.get_suptitle()
    legend = fig.axes[0].get_legend()
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels == [f"follower {i + 1}" for i in range(len(base.events))]
    colours = {ln.get_color() for ln in fig.axes[0].get_lines() if ln.get_label().startswith("f")}
    assert len(colours) == len(base.events)


def test_a_run_stopped_at_once_still_shows_its_one_sample(scenario):
    r = make_result(scenario, K=1, complete=False, reason="Zeno detection: x")
    fig = plots.tracking_figure(r)
    lines = [ln for ln in fig.axes[0].get_lines() if len(ln.get_xdata()) == 1]
    assert lines and all(ln.get_marker() == "o" for ln in lines)
