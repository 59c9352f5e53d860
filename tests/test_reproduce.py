"""report.md's verdicts (drake_el.reproduce.claims_report) on runs whose
errors are set by hand."""

import dataclasses

import numpy as np
import pytest

from drake_el.reproduce import claims_report
from drake_el.scenario import load_scenario
from drake_el.simulate import run


@pytest.fixture(scope="module")
def short_run():
    return run(load_scenario(), t_final=0.05)


@pytest.mark.parametrize(
    "velocity_error, verdict",
    [
        (0.0, "holds"),
        (0.01, "holds approximately"),
        # Positions on the leader's but velocities 1 rad/s off: it said
        # "holds approximately", judging the positions only.
        (1.0, "does not hold"),
    ],
)
def test_the_fig4_verdict_needs_both_errors_small(short_run, velocity_error, verdict):
    r = dataclasses.replace(
        short_run,
        q=np.repeat(short_run.q_leader[:, None, :], 4, axis=1),
        v=np.repeat(short_run.v_leader[:, None, :], 4, axis=1) + velocity_error,
    )
    _, rows = claims_report({1: r, 2: r, 3: r}, r, None, "2026-12-14")
    (row,) = [x for x in rows if x["claim"].startswith("Fig. 4")]
    assert row["verdict"].split(":")[0] == verdict
