"""drake-el compare on a short horizon: the numbers come from the runs."""

import csv
import json
import re
import shutil

import numpy as np
import pytest
from support import REPO, check_results_markdown, load_module

from drake_el.compare import VARIANTS, compare, observer_paragraph, variant_scenario
from drake_el.scenario import ScenarioError, load_scenario, replace
from drake_el.text import number


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"t_final": 0}, "t_final: must be a finite number > 0, got 0"),
        ({"t_final": -1.0}, "t_final: must be a finite number > 0, got -1.0"),
        ({"t_final": float("nan")}, "t_final: must be a finite number > 0, got nan"),
        ({"t_final": "1"}, "t_final: expected a number, got '1'"),
        ({"t_final": 0.05, "jobs": 0}, "jobs: expected None or an integer >= 1, got 0"),
        ({"t_final": 0.05, "jobs": "2"}, "jobs: expected None or an integer >= 1, got '2'"),
    ],
)
@pytest.mark.parametrize("entry", ["compare", "reproduce"])
def test_bad_arguments_are_refused_before_any_file(entry, kwargs, message, tmp_path):
    from drake_el.reproduce import reproduce

    out = tmp_path / "out"
    with pytest.raises(ScenarioError, match=f"^{re.escape(message)}$"):
        if entry == "compare":
            compare(out, load_scenario(), **kwargs)
        else:
            reproduce(out, base=load_scenario(), **kwargs)
    assert not out.exists()


@pytest.mark.parametrize("entry", ["compare", "reproduce"])
@pytest.mark.parametrize("kind", ["file", "dangling link"])
def test_an_outdir_that_cannot_be_a_folder_is_refused_before_any_run(entry, kind, tmp_path):
    """The library checks its folder as the CLI does (examples/trigger_study.py
    with --output at a file gave a traceback after the runs started)."""
    from drake_el.reproduce import reproduce

    out = tmp_path / "out"
    if kind == "file":
        out.write_text("mine")
        message = f"outdir: {out} exists and is not a folder"
    else:
        out.symlink_to(tmp_path / "missing")
        message = f"outdir: {out} is a symbolic link to a missing target"
    with pytest.raises(ScenarioError, match=f"^{re.escape(message)}$"):
        if entry == "compare":
            compare(out, load_scenario(), t_final=0.05, jobs=1)
        else:
            reproduce(out, base=load_scenario(), t_final=0.05, jobs=1)
    assert out.is_symlink() or out.read_text() == "mine"


def test_compare_refuses_a_base_that_is_not_a_scenario(tmp_path):
    with pytest.raises(ScenarioError, match="^scenario: expected a Scenario, got NoneType$"):
        compare(tmp_path / "out", None, t_final=0.05)
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def study(tmp_path_factory, dask_client):
    out = tmp_path_factory.mktemp("compare")
    data = compare(out, load_scenario(), t_final=0.1, client=dask_client)
    return out, data


def rows_by_key(data):
    return {r["key"]: r for r in data["variants"]}


def events_csv(out, key):
    with open(out / "variants" / key / "events.csv") as f:
        return list(csv.DictReader(f))


def inter_event_times(rows, follower):
    t = np.array([float(r["time"]) for r in rows if r["follower"] == str(follower)])
    return np.diff(np.concatenate(([0.0], t)))


def test_every_variant_is_reported(study):
    out, data = study
    assert [r["key"] for r in data["variants"]] == [v.key for v in VARIANTS]
    text = (out / "compare.md").read_text()
    for v in VARIANTS:
        assert v.label in text
    assert (out / "compare.png").stat().st_size > 0


def test_letter_as_written_stops_on_zeno_and_the_study_goes_on(study):
    _, data = study
    rows = rows_by_key(data)
    assert rows["letter"]["ended"].startswith("stopped by Zeno detection")
    assert rows["regularized"]["complete"] and rows["periodic"]["complete"]


def test_continuous_control_has_no_events(study):
    out, data = study
    row = rows_by_key(data)["continuous"]
    assert row["events_per_follower"] == [0, 0, 0, 0]
    assert events_csv(out, "continuous") == []
    # No sampling at all: nothing is "saved" against 1 kHz sampling.
    assert row["fraction_saved"] == [None] * 4
    assert "n/a (no sampling: continuous control)" in (out / "compare.md").read_text()


def test_a_stopped_variant_says_over_which_span_its_errors_are(study):
    out, data = study
    t = rows_by_key(data)["letter"]["t_reached"]
    assert t < 1e-4
    line = next(x for x in (out / "compare.md").read_text().splitlines() if x.startswith("| 1."))
    # Tracking errors over the whole run, the observer's over its 2nd half.
    assert line.count(f"(over [0, {t:.3g}] s)") == 1
    assert line.count(f"(over [{t / 2:.3g}, {t:.3g}] s)") == 1
    assert "RMS observer error, 2nd half" in (out / "compare.md").read_text()
    # The study itself finished; the variants that stopped are listed.
    assert data["complete"] is True
    # The dynamic rule on the letter's trigger as written (sign) stops too.
    assert [v["key"] for v in data["stopped_variants"]] == ["letter", "dynamic_sign"]
    assert data["stopped_variants"][0]["stop_kind"] == "zeno"
    # Each variant's folder records the horizon asked for.
    sub = json.loads((out / "variants" / "letter" / "summary.json").read_text())
    assert sub["t_requested"] == 0.1
    # Not one 1 kHz sample: nothing saved to report.
    assert rows_by_key(data)["letter"]["fraction_saved"] == [None] * 4


def test_periodic_checks_never_come_faster_than_their_period(study):
    out, _ = study
    rows = events_csv(out, "periodic")
    assert rows
    for i in range(1, 5):
        iet = inter_event_times(rows, i)
        assert iet.min() >= 1e-3 * (1 - 1e-9)


@pytest.mark.parametrize("key", ["regularized", "constant_threshold"])
def test_regularized_runs_respect_min_interval(study, key):
    out, _ = study
    rows = events_csv(out, key)
    assert rows
    for i in range(1, 5):
        assert inter_event_times(rows, i).min() >= 1e-3 * (1 - 1e-9)


def test_event_counts_equal_the_rows_of_events_csv(study):
    out, data = study
    for row in data["variants"]:
        csv_rows = events_csv(out, row["key"])
        assert len(csv_rows) == sum(row["events_per_follower"])
        summary = json.loads((out / "variants" / row["key"] / "summary.json").read_text())
        assert summary["events_per_follower"] == row["events_per_follower"]


def test_dynamic_variants_fire_no_more_than_their_static_ones(study):
    _, data = study
    rows = rows_by_key(data)
    assert rows["dynamic_sign"]["ended"].startswith("stopped by Zeno detection")
    assert rows["dynamic_saturation"]["complete"]
    dyn, static = rows["dynamic_saturation"], rows["saturation"]
    assert sum(dyn["events_per_follower"]) < sum(static["events_per_follower"])


ONE_FOLLOWER = {"graph.adjacency": [[0.0]], "graph.pinning": [1.0]}


def one_follower(base, **changes):
    return replace(base, followers=base.followers[:1], **ONE_FOLLOWER, **changes)


def md_line(out, prefix):
    return next(x for x in (out / "compare.md").read_text().splitlines() if x.startswith(prefix))


def test_compare_variants_on_a_minimum_period_base_do_not_stall(tmp_path, dask_client):
    """With trigger.period 1e-5 s (the smallest allowed) in the base, the
    variants that keep it stalled: the period asked for the default stall
    limit itself. The limit now follows each variant's scenario."""
    from drake_el.simulate import forced_step_rates, step_rate_limit

    base = one_follower(load_scenario(), **{"trigger.mode": "periodic", "trigger.period": 1e-5})
    for v in VARIANTS:
        s = variant_scenario(base, v)
        assert step_rate_limit(s) >= 10 * sum(forced_step_rates(s).values())
    keep = ("regularized", "dynamic_saturation")  # two of the four that stalled
    data = compare(
        tmp_path / "out",
        base,
        t_final=0.021,  # past the stall monitor's second window of 1000 steps
        variants=[v for v in VARIANTS if v.key in keep],
        figure=False,
        client=dask_client,
    )
    assert [r["stop_kind"] for r in data["variants"]] == ["finished"] * len(keep)


def test_compare_variants_keep_base_switching(tmp_path, dask_client):
    """The variants that do not vary the switching law (2, 4, 5) set it to
    sign whatever the base's; compare.md now lists what each variant sets."""
    base = replace(load_scenario(), **{"controller.switching": "saturation"})
    by_key = {v.key: variant_scenario(base, v).controller.switching for v in VARIANTS}
    assert by_key == {
        "letter": "sign",  # the letter's trigger as written
        "regularized": "saturation",
        "saturation": "saturation",
        "periodic": "saturation",
        "constant_threshold": "saturation",
        "continuous": "saturation",
        "dynamic_sign": "sign",
        "dynamic_saturation": "saturation",
        "smc_no_observer": "saturation",
        "smc_ideal_observer": "saturation",
        "pd_hodo": "saturation",  # (PD has no switching term)
        "pd_no_observer": "saturation",
    }
    periodic_base = replace(base, **{"trigger.mode": "periodic"})
    variants = [v for v in VARIANTS if v.key in ("letter", "regularized")]
    compare(
        tmp_path / "out",
        periodic_base,
        t_final=5e-4,
        variants=variants,
        figure=False,
        client=dask_client,
    )
    out = tmp_path / "out"
    assert "## What each variant sets" in (out / "compare.md").read_text()
    assert md_line(out, "- 1. ") == (
        f"- {variants[0].label}: trigger.mode: periodic -> witness; "
        "controller.switching: saturation -> sign; trigger.min_interval: 0.001 -> 0"
    )
    assert md_line(out, "- 2. ") == (
        f"- {variants[1].label}: trigger.mode: periodic -> witness; "
        "trigger.min_interval: 0.001 (as the base)"
    )
    sub = json.loads((out / "variants" / "regularized" / "summary.json").read_text())
    assert sub["trigger"]["switching"] == "saturation"


def test_compare_finished_run_not_na(tmp_path, dask_client):
    """A horizon under 1 ms: the runs that finished said "stopped before
    1 ms"; a continuous run said so too instead of "no sampling"."""
    variants = [v for v in VARIANTS if v.key in ("letter", "regularized", "continuous")]
    data = compare(
        tmp_path / "out",
        load_scenario(),
        t_final=5e-4,
        variants=variants,
        figure=False,
        client=dask_client,
    )
    rows = rows_by_key(data)
    assert rows["regularized"]["complete"] and not rows["letter"]["complete"]
    out = tmp_path / "out"
    cell = 4  # | variant | ended | events | min / median | saved |
    assert md_line(out, "| 2.").split(" | ")[cell] == "n/a (horizon 0.0005 s, under 1 ms)"
    assert md_line(out, "| 1.").split(" | ")[cell] == "n/a (stopped before 1 ms)"
    assert md_line(out, "| 6.").split(" | ")[cell] == "n/a (no sampling: continuous control)"


def test_the_baselines_swap_the_observer_and_the_law(study):
    out, data = study
    rows = rows_by_key(data)
    for key in ("smc_no_observer", "smc_ideal_observer", "pd_hodo", "pd_no_observer"):
        assert rows[key]["complete"], rows[key]["reason"]
    # The ideal observer's estimate is the true lumped disturbance; none's is 0.
    assert rows["smc_ideal_observer"]["rms_observer_error"] < 1e-9
    assert rows["smc_no_observer"]["rms_observer_error"] > 0.1
    summary = json.loads((out / "variants" / "pd_hodo" / "summary.json").read_text())
    assert summary["scenario"]["controller"]["law"] == "pd"
    assert summary["scenario"]["observer"]["kind"] == "hodo"
    text = (out / "compare.md").read_text()
    assert "## What the observer buys" in text
    h, z = rows["regularized"], rows["smc_no_observer"]
    ratio = z["rms_tracking_error"] / h["rms_tracking_error"]
    line = next(x for x in text.splitlines() if x.startswith("- The letter's SMC"))
    assert f"({number(ratio, 3)} x)" in line
    assert number(h["rms_tracking_error"]) in line


def test_the_observer_paragraph_in_numbers():
    def row(key, rms, events):
        return {
            "key": key,
            "complete": True,
            "rms_tracking_error": rms,
            "events_per_follower": events,
        }

    rows = [
        row("regularized", 0.02, [10, 12]),
        row("smc_no_observer", 0.08, [30, 34]),
        row("smc_ideal_observer", 0.01, [8, 8]),
        row("pd_hodo", 0.5, [5, 5]),
        {"key": "pd_no_observer", "complete": False},
    ]
    lines = observer_paragraph(rows)
    assert lines[0] == "## What the observer buys"
    smc = next(x for x in lines if x.startswith("- The letter's SMC"))
    assert "0.02 rad with the HODO, 0.08 rad without an observer (4 x)" in smc
    assert "0.01 rad with the ideal one (2 x the HODO's)" in smc
    assert "events per follower (mean) 11 with the HODO, 32 without, 8 with the ideal one" in smc
    assert not any(x.startswith("- PD") for x in lines)  # its no-observer run stopped
    assert observer_paragraph(rows[3:]) == []


def test_make_results_writes_the_page_from_a_reproduce_and_a_compare(
    study, tmp_path, dask_client, monkeypatch
):
    """docs/make_results.py end to end at 0.1 s: a real reproduce (on the
    shared cluster) and this module's compare (copied where make_results
    asks for it, with the arguments it passes checked), then the page from
    them, and the same page again from its --workdir."""
    import drake_el.compare
    import drake_el.reproduce

    out, _ = study
    real_reproduce = drake_el.reproduce.reproduce
    asked = {}

    def reproduce_on_the_shared_cluster(outdir, **kwargs):
        asked["reproduce"] = kwargs
        return real_reproduce(outdir, t_final=kwargs["t_final"], client=dask_client)

    def compare_done_already(outdir, base, **kwargs):
        asked["compare"] = (base, kwargs)
        shutil.copytree(out, outdir)

    monkeypatch.setattr(drake_el.reproduce, "reproduce", reproduce_on_the_shared_cluster)
    monkeypatch.setattr(drake_el.compare, "compare", compare_done_already)
    make_results = load_module(REPO / "docs" / "make_results.py")
    page, workdir = tmp_path / "results.md", tmp_path / "runs"
    args = ["--t-final", "0.1", "--workdir", str(workdir), "--jobs", "2"]
    assert make_results.main([*args, "--output", str(page)]) == 0
    assert asked["reproduce"] == {"t_final": 0.1, "jobs": 2}
    base, kwargs = asked["compare"]
    assert base == load_scenario() and kwargs == {"t_final": 0.1, "jobs": 2, "figure": False}
    text = page.read_text()
    check_results_markdown(text)
    assert "- horizon: 0.1 s" in text
    assert (workdir / "reproduce" / "report.md").is_file()
    again = tmp_path / "again.md"
    assert make_results.main(["--from-workdir", str(workdir), "--output", str(again)]) == 0
    assert again.read_text() == text
