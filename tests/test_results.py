"""A results folder holds the run's own numbers: trajectories.npz and
events.csv read back as the Result's arrays, and summary.json's metrics
equal values worked out by hand for a made-up run."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from drake_el.results import metrics, read_run, write_run
from drake_el.scenario import ScenarioError, load_scenario, replace, to_dict
from drake_el.simulate import Result

N, n = 4, 2
T_FINAL = 2.0
# Follower i+1 sits c_i (1 + t) away from the leader in every joint, its
# velocity d_i (1 + t) away; its estimate is off by e_i over the second half of the
# run only.
C = np.array([0.1, -0.2, 0.3, -0.4])
D = np.array([0.05, 0.0, -0.15, 0.25])
E = np.array([0.01, 0.02, 0.03, 0.04])
EVENTS = [
    np.array([0.002, 0.005, 0.009]),  # intervals 2, 3, 4 ms from t_0 = 0
    np.array([0.5]),  # one interval, 0.5 s
    np.zeros(0),  # no event: no interval
    np.array([0.001, 0.002, 0.004, 0.010, 0.011]),  # 1, 1, 2, 6, 1 ms
]


def made_up_result(mode: str = "witness") -> Result:
    sc = replace(load_scenario(), **{"trigger.mode": mode})
    t = np.linspace(0.0, T_FINAL, 201)
    q_leader = np.stack([np.sin(t), np.cos(t)], axis=1)
    v_leader = np.stack([np.cos(t), -np.sin(t)], axis=1)
    q = q_leader[:, None, :] + C[None, :, None] * (1 + t)[:, None, None]
    v = v_leader[:, None, :] + D[None, :, None] * (1 + t)[:, None, None]
    tau = np.sin(3 * t)[:, None, None] * np.ones((1, N, n))
    second_half = (t >= 0.5 * T_FINAL)[:, None, None]
    tau_hat = tau - np.where(second_half, E[None, :, None], 7.0)  # 7: the 1st half
    return Result(
        scenario=sc,
        t=t,
        q=q,
        v=v,
        u=np.arange(q.size, dtype=float).reshape(q.shape),
        tau=tau,
        tau_hat=tau_hat,
        q_leader=q_leader,
        v_leader=v_leader,
        events=[e.copy() for e in EVENTS] if mode != "continuous" else [np.zeros(0)] * N,
        complete=True,
        reason="finished",
        t_reached=T_FINAL,
        wall_time_s=1.5,
    )


def test_metrics_are_the_runs_numbers():
    m = metrics(made_up_result())
    assert m["events_per_follower"] == [3, 1, 0, 5]
    np.testing.assert_allclose(m["min_inter_event_time"][0], 0.002)
    np.testing.assert_allclose(m["min_inter_event_time"][1], 0.5)
    assert m["min_inter_event_time"][2] is None and m["median_inter_event_time"][2] is None
    np.testing.assert_allclose(m["min_inter_event_time"][3], 0.001)
    np.testing.assert_allclose(m["median_inter_event_time"][0], 0.003)
    np.testing.assert_allclose(m["median_inter_event_time"][3], 0.001)
    # at t_final: |c_i| (1 + 2); over the whole run, RMS of c_i (1 + t)
    np.testing.assert_allclose(m["final_position_error"], 3 * np.abs(C), rtol=1e-12)
    np.testing.assert_allclose(m["final_velocity_error"], 3 * np.abs(D), atol=1e-15)
    t = np.linspace(0.0, T_FINAL, 201)
    rms_growth = np.sqrt(np.mean((1 + t) ** 2))  # about 2.08
    np.testing.assert_allclose(m["rms_position_error"], np.abs(C) * rms_growth, rtol=1e-12)
    # the second half only (the 1st half's error of 7 is left out)
    np.testing.assert_allclose(m["rms_observer_error"], E, rtol=1e-12)
    # 2 s hold 2000 samples at 1 kHz
    np.testing.assert_allclose(
        m["fraction_of_1khz_samples_saved"], [1 - 3 / 2000, 1 - 1 / 2000, 1.0, 1 - 5 / 2000]
    )


def test_continuous_control_saves_no_samples_to_count():
    m = metrics(made_up_result("continuous"))
    assert m["fraction_of_1khz_samples_saved"] == [None] * N
    assert m["min_inter_event_time"] == [None] * N


def test_the_folder_reads_back_as_the_run(tmp_path):
    r = made_up_result()
    summary = write_run(tmp_path, r, figures=False)
    with np.load(tmp_path / "trajectories.npz") as z:
        assert set(z.files) == {"t", "q", "v", "u", "tau", "tau_hat", "q_leader", "v_leader"}
        for key in z.files:
            np.testing.assert_array_equal(z[key], getattr(r, key), err_msg=key)
    with open(tmp_path / "events.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["follower", "time"]
    for i in range(N):
        times = [float(t) for k, t in rows[1:] if int(k) == i + 1]
        np.testing.assert_array_equal(times, EVENTS[i])  # repr: bit-exact
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(summary))
    for key, value in metrics(r).items():
        assert on_disk[key] == pytest.approx(value, nan_ok=True), key
    assert on_disk["complete"] is True and on_disk["t_reached"] == T_FINAL
    assert on_disk["files"] == ["scenario.yaml", "trajectories.npz", "events.csv"]


@pytest.mark.parametrize("t_requested", [None, 5.0])
def test_scenario_yaml_is_the_run_scenario_with_the_end_it_was_asked_to_reach(
    tmp_path, t_requested
):
    r = made_up_result("periodic")
    extra = None if t_requested is None else {"t_requested": t_requested}
    write_run(tmp_path, r, figures=False, extra=extra)
    recorded = load_scenario(tmp_path / "scenario.yaml")
    expected = r.scenario if t_requested is None else replace(r.scenario, t_final=t_requested)
    assert recorded == expected and recorded.trigger.mode == "periodic"
    assert read_run(tmp_path).scenario == expected
    # summary.json holds the same scenario, in the same loadable form.
    document = json.loads((tmp_path / "summary.json").read_text())["scenario"]
    assert load_scenario(data=json.dumps(document)) == expected


def test_a_folder_without_scenario_yaml_reads_summary_jsons_scenario(tmp_path):
    """A folder written before scenario.yaml was: its summary.json's
    scenario held masses and lengths beside every robot (now refused in a
    scenario file) and is read all the same."""
    team = load_scenario(Path(__file__).resolve().parent.parent / "examples" / "acrobot_team.yaml")
    r = made_up_result()
    r.scenario = team
    write_run(tmp_path, r, figures=False)
    (tmp_path / "scenario.yaml").unlink()
    summary = json.loads((tmp_path / "summary.json").read_text())
    summary["scenario"] = json.loads(json.dumps(to_dict(team)))
    assert "masses" in summary["scenario"]["followers"][0]["nominal"]
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    assert read_run(tmp_path).scenario == team


def _as_an_older_drake_el_wrote_it(document: dict) -> dict:
    """A scenario document in the keys an older drake_el wrote: every
    mode's trigger keys, simulation's integrator and max_step (no
    use_error_control)."""
    old = json.loads(json.dumps(document))
    old["trigger"] = {"rate": [1.0], "theta": [1.0], "eta0": [1.0], **old["trigger"]}
    old["trigger"].setdefault("min_interval", 0.001)
    sim = old["simulation"]
    sim["integrator"] = sim.pop("integration_scheme")
    sim["max_step"] = sim.pop("max_step_size")
    del sim["use_error_control"]
    return old


@pytest.mark.parametrize("where", ["scenario.yaml", "summary.json"])
def test_a_run_folder_an_older_drake_el_wrote_still_loads(tmp_path, where):
    import yaml

    from drake_el.scenario import scenario_document

    r = made_up_result("periodic")
    write_run(tmp_path, r, figures=False)
    old = _as_an_older_drake_el_wrote_it(scenario_document(r.scenario))
    if where == "scenario.yaml":
        (tmp_path / "scenario.yaml").write_text(yaml.safe_dump(old))
    else:
        (tmp_path / "scenario.yaml").unlink()
        summary = json.loads((tmp_path / "summary.json").read_text())
        summary["scenario"] = old
        (tmp_path / "summary.json").write_text(json.dumps(summary))
    assert read_run(tmp_path).scenario == r.scenario
    with pytest.raises(ScenarioError, match="simulation.integrator: renamed simulation.integ"):
        load_scenario(data=yaml.safe_dump(old))  # a user's file: refused


@pytest.mark.parametrize("law, layout", [("smc", "per_follower"), ("my_law", "team")])
def test_the_control_law_and_the_layout_are_written_and_read_back(tmp_path, law, layout):
    import dataclasses

    from drake_el.results import read_run

    r = dataclasses.replace(made_up_result("periodic"), control_law=law, layout=layout)
    summary = write_run(tmp_path, r, figures=False)
    assert summary["controller"] == {"law": law} and summary["layout"] == layout
    back = read_run(tmp_path)
    assert (back.control_law, back.layout) == (law, layout)
