"""benchmarks/numpy_bar.py: an independent NumPy model of drake_el's periodic loop."""

import numpy as np
import pytest
from support import BENCHMARKS, load_module

from drake_el import simulate
from drake_el.scenario import load_scenario, replace

BAR = BENCHMARKS / "numpy_bar.py"


@pytest.fixture(scope="module")
def bar():
    return load_module(BAR)


@pytest.mark.parametrize(
    "min_interval",
    # 0: examples/periodic.yaml; no event at t = 0 itself, the initial
    # sample's instant (numpy_bar fired there once the check saw the
    # observer's first update).
    [0.001, 0.0],
)
def test_numpy_bar_agrees_with_drake_el_periodic_mode(bar, min_interval):
    scenario = replace(
        load_scenario(), **{"trigger.mode": "periodic", "trigger.min_interval": min_interval}
    )
    T = scenario.trigger.period
    ref = simulate.run(scenario, t_final=0.3)
    assert ref.complete, ref.reason
    out = bar.simulate_sampled(scenario, 0.3)
    assert out["trigger_gain"] == pytest.approx(ref.stats["trigger_gain"], rel=1e-12)

    # Events: both models check on the same grid k T, so the instants must be
    # the same; a state difference of ~1e-9 could flip a check whose h_i is
    # within ~1e-7 of 0, hence at most two mismatches per follower.
    for i, (mine, theirs) in enumerate(zip(out["events"], ref.events)):
        a = set(np.round(mine / T).astype(int).tolist())
        b = set(np.round(theirs / T).astype(int).tolist())
        only = sorted(a ^ b)
        if only:
            print(f"follower {i + 1}: events in one model only, at k =", only)
        assert len(only) <= 2, f"follower {i + 1}: {len(only)} mismatched events"
        assert len(mine) > 10  # sign(s) makes the trigger fire often

    # drake_el logs every log_period at the instants t_j (before the updates
    # due at t_j, as numpy_bar records tau_hat and u).
    idx = np.round(ref.t / T).astype(int)
    assert np.allclose(out["t"][idx], ref.t, rtol=0, atol=1e-12)
    # Tolerance: with identical events the two loops differ only by their
    # integrators over each 1 ms interval (drake_el: error-controlled RK3,
    # accuracy 1e-6, steps capped at 1 ms; here: one RK4 step, local error
    # ~T^5 ~ 1e-15). The observed differences over 0.3 s are 5.6e-10 in q and
    # 2.8e-10 in v (3e-9, 2e-9 over 5 s), far below drake's nominal 1e-6:
    # each step is already short. 1e-8 gives a ~20x margin on q, v; tau_hat
    # and u carry the observer gains (K up to 100) and the inertia, so they
    # differ ~10x more (8e-9, 5e-9): 1e-7.
    for key, atol in (("q", 1e-8), ("v", 1e-8), ("tau_hat", 1e-7), ("u", 1e-7), ("tau", 1e-7)):
        err = np.abs(out[key][idx] - getattr(ref, key)).max()
        assert err < atol, f"{key}: max difference {err:.3g} >= {atol:g}"


def test_numpy_bar_refuses_different_periods(bar):
    scenario = replace(load_scenario(), **{"trigger.mode": "periodic", "observer.period": 0.002})
    with pytest.raises(ValueError, match="observer.period"):
        bar.simulate_sampled(scenario, 0.01)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--t-final", "-1"], "t_final"),
        (["--t-final", "nan"], "t_final"),
        (["--scenario", "/nonexistent.yaml"], "no such scenario file"),
    ],
)
def test_numpy_bar_bad_input_is_one_line(bar, capsys, argv, message):
    assert bar.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_numpy_bar_main_runs(bar, capsys):
    assert bar.main(["--t-final", "0.05"]) == 0
    text = capsys.readouterr().out
    assert "wall" in text and "follower 4:" in text
