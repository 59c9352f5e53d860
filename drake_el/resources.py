"""What a run will cost, estimated from its scenario before it starts: the
memory of its logs and event lists, and its wall time.

Pure arithmetic on the scenario (no pydrake): ``simulate.run`` refuses a run
whose logs would not fit (:func:`check_memory`), and the command line
announces a long one (:func:`wall_time_estimate`).
"""

import math
import os

from drake_el.scenario import Scenario, ScenarioError
from drake_el.scenario_types import TriggerMode

BYTES_PER_FLOAT = 8
# Drake's VectorLog grows its storage by doubling, and the run copies the
# logs into its Result: up to about 4 copies of every logged value at once.
LOG_COPIES = 4
# Steps of the simulator per max_step of simulated time, about (the letter's
# 100 s took 114,855 steps at max_step 1 ms in periodic mode and 126,658 with
# the witness: `python benchmarks/run.py`).
STEPS_PER_MAX_STEP = 1.5
# Wall seconds per follower and simulated second at four followers, measured
# by `python benchmarks/run.py` (cases periodic_1ms and witness_1ms: 43.2 s
# and 61.8 s for the letter's 100 s on a 2-core x86_64; docs/performance.md).
# Dynamic mode: about twice witness mode's (eta_i's derivative is a Python
# callback at every stage of the integrator; 0.3 s of the letter's scenario
# with saturation took 13.5 s against 6.7 s).
WALL_PER_FOLLOWER_SECOND = {
    TriggerMode.PERIODIC: 0.108,
    TriggerMode.WITNESS: 0.155,
    TriggerMode.CONTINUOUS: 0.155,
    TriggerMode.DYNAMIC: 0.33,
}
# The cost per follower grows with the followers (Drake's dependency
# tracking): the benchmark's rings, periodic, 20 s, per follower against
# N = 4. Interpolated in log N; held beyond the last.
GROWTH_PER_FOLLOWER = ((4, 1.0), (16, 1.74), (64, 2.34), (256, 2.91))
# simulation.layout: team (drake_el.layouts), the same measures: at N = 4,
# per follower and simulated second, WALL_PER_FOLLOWER_SECOND times the
# team's simulation CPU time against per_follower's in one run of
# `python benchmarks/run.py` (2026-12-25, load 9-20, docs/performance.md "Team
# layout"): the letter over 10 s, periodic 4.29 s against 5.50 s (0.78),
# witness 20.22 s against 23.61 s (0.86). Continuous mode is not measured
# (per_follower's figure); dynamic from 0.3 s of the letter (6.2 s against
# 7.5 s wall, before the whole team's witness went row by row). The growth of the
# cost per follower with N: rings, periodic, 20 s, the run's wall time
# (building included) per follower against N = 4 in the same run: N = 256
# 287.8 s / 256 against 5.55 s / 4 = 0.81; N = 1024 1,621 s / 1024 = 1.14,
# half of it building the diagram (Drake's DiagramBuilder.Build on one plant
# of 1024 model instances).
TEAM_WALL_PER_FOLLOWER_SECOND = {
    TriggerMode.PERIODIC: 0.084,
    TriggerMode.WITNESS: 0.133,
    TriggerMode.CONTINUOUS: 0.155,
    TriggerMode.DYNAMIC: 0.27,
}
TEAM_GROWTH_PER_FOLLOWER = ((4, 1.0), (256, 0.81), (1024, 1.14))
# Runs expected to take longer than this (wall seconds) are announced.
LONG_RUN_S = 600.0


def machine_memory_bytes() -> int | None:
    """This machine's physical memory, or None where it cannot be read."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):
        return None


def default_memory_limit() -> int | None:
    """Half this machine's memory (None where it cannot be read)."""
    total = machine_memory_bytes()
    return None if total is None else total // 2


def log_memory_estimate(scenario: Scenario, t_final: float) -> int:
    """Bytes the logs of a run of ``scenario`` to ``t_final`` will hold.

    Args:
        scenario: the (validated) scenario.
        t_final: the simulated time [s].

    Returns:
        The estimate in bytes: the signal logs (every
        ``simulation.log_period``: t, the leader's q0, v0 and each
        follower's q, v, u, tau, tau-hat) and, outside continuous mode, the
        trigger logs (a sample per simulator step and follower) and, in
        dynamic mode, eta_i's log, times LOG_COPIES.
    """
    n, N = scenario.num_joints, scenario.num_followers
    samples = t_final / scenario.simulation.log_period + 2
    floats = samples * (1 + 2 * n + N * 5 * n)
    if scenario.trigger.mode is not TriggerMode.CONTINUOUS:
        steps = STEPS_PER_MAX_STEP * t_final / scenario.simulation.max_step_size + 2
        floats += steps * N * 3  # time, event count, h_i
    if scenario.trigger.mode is TriggerMode.DYNAMIC:
        floats += samples * (1 + N)  # eta_i's log: t and eta_i
    return int(LOG_COPIES * BYTES_PER_FLOAT * floats)


def _gib(b: float) -> str:
    return f"{b / 2**30:.3g} GiB"


def check_memory(scenario: Scenario, t_final: float, limit: int | None = None) -> int:
    """Refuses (ScenarioError) a run whose logs would exceed ``limit`` bytes
    (default: half this machine's memory), naming the keys that drive the
    estimate. Returns the estimate."""
    limit = default_memory_limit() if limit is None else limit
    need = log_memory_estimate(scenario, t_final)
    if limit is not None and need > limit:
        raise ScenarioError(
            f"t_final, simulation.log_period, simulation.max_step_size and the number of followers: "
            f"{t_final:g} s logged every {scenario.simulation.log_period:g} s for "
            f"{scenario.num_followers} followers needs about {_gib(need)} of memory, more than "
            f"the limit {_gib(limit)} (half this machine's); shorten t_final or raise "
            "simulation.log_period"
        )
    return need


def growth_per_follower(followers: int, table=GROWTH_PER_FOLLOWER) -> float:
    """The cost per follower of ``followers`` against that of four (``table``,
    GROWTH_PER_FOLLOWER or TEAM_GROWTH_PER_FOLLOWER, interpolated in log N;
    1 below four)."""
    if followers <= table[0][0]:
        return 1.0
    for (n0, g0), (n1, g1) in zip(table, table[1:]):
        if followers <= n1:
            w = math.log(followers / n0) / math.log(n1 / n0)
            return g0 + w * (g1 - g0)
    return table[-1][1]


def wall_time_estimate(scenario: Scenario, t_final: float) -> float:
    """Wall seconds a run may take on a machine like the benchmark's:
    WALL_PER_FOLLOWER_SECOND x followers x simulated seconds x the growth
    of the cost per follower with the followers (measured in periodic mode;
    the witness mode's events grow with the followers too, so a lower
    bound there). The layout is the one the run will use
    (:func:`drake_el.layouts.layout_for`, ``auto`` included), with its
    own measured costs (TEAM_WALL_PER_FOLLOWER_SECOND for team)."""
    from drake_el.layouts import layout_for

    N = scenario.num_followers
    try:
        team = layout_for(scenario) == "team"
    except ScenarioError:  # refused: the run says why
        team = False
    if team:
        per = TEAM_WALL_PER_FOLLOWER_SECOND[scenario.trigger.mode]
        return per * N * t_final * growth_per_follower(N, TEAM_GROWTH_PER_FOLLOWER)
    per = WALL_PER_FOLLOWER_SECOND[scenario.trigger.mode]
    return per * N * t_final * growth_per_follower(N)
