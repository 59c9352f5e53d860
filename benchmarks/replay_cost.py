"""Cost of drake_el.replay.write_replay: seconds and megabytes of the HTML.

    python benchmarks/replay_cost.py                    # 4 and 64 followers, 100 s
    python benchmarks/replay_cost.py --followers 16 --t-final 20

The runs are synthetic (no simulation): the letter's leader, and followers
that start away from it and converge (errors decaying as exp(-t) with a
small wobble), logged every 0.01 s as drake_el logs by default. Each case
prints one line: followers, horizon, seconds to write, file size in MB,
and the animation keys kept out of the frames at 30 fps.
"""

import argparse
import copy
import tempfile
import time
from pathlib import Path

import numpy as np

from drake_el import arm_kinematics, replay
from drake_el.scenario import Scenario, letter_followers
from drake_el.simulate import Result


def synthetic_result(num_followers: int, t_final: float, log_period: float = 0.01) -> Result:
    """A Result of ``num_followers`` two-link followers converging to the
    letter's leader over ``t_final`` seconds."""
    base = letter_followers()
    followers = [copy.deepcopy(base[i % len(base)]) for i in range(num_followers)]
    scenario = Scenario(followers=followers)
    scenario.graph.adjacency = np.eye(num_followers, k=-1).tolist()  # a chain, for shape
    scenario.graph.pinning = [1.0] + [0.0] * (num_followers - 1)
    t = np.arange(0.0, t_final + 0.5 * log_period, log_period)
    lead = scenario.leader
    q_leader = np.stack(
        [
            a * np.sin(w * t + p) + o
            for a, w, p, o in zip(lead.amplitude, lead.frequency, lead.phase, lead.offset)
        ],
        axis=1,
    )
    rng = np.random.default_rng(0)
    start = rng.uniform(-1.5, 1.5, size=(num_followers, 2))
    wobble = 0.05 * np.sin(3.0 * t)[:, None, None] * rng.uniform(0.5, 1.0, (1, num_followers, 2))
    q = (
        q_leader[:, None, :]
        + np.exp(-t)[:, None, None] * start[None]
        + wobble * np.exp(-0.2 * t)[:, None, None]
    )
    zeros = np.zeros_like(q)
    return Result(
        scenario=scenario,
        t=t,
        q=q,
        v=zeros,
        u=zeros,
        tau=zeros,
        tau_hat=zeros,
        q_leader=q_leader,
        v_leader=np.zeros_like(q_leader),
        events=[np.zeros(0)] * num_followers,
        complete=True,
        reason="finished",
        t_reached=float(t[-1]),
        wall_time_s=0.0,
    )


def measure(num_followers: int, t_final: float, folder: Path) -> dict:
    result = synthetic_result(num_followers, t_final)
    path = folder / f"replay{num_followers}.html"
    t0 = time.perf_counter()
    replay.write_replay(result, path)
    seconds = time.perf_counter() - t0
    _, qf = arm_kinematics.resample(result.t, result.q, fps=replay.DEFAULT_FPS)
    frames = qf.shape[0]
    keys = sum(len(arm_kinematics.keyframes(qf[:, i])) for i in range(num_followers))
    return dict(
        followers=num_followers,
        t_final=t_final,
        seconds=seconds,
        mb=path.stat().st_size / 1e6,
        follower_keys_per_frame=keys / (frames * num_followers),
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--followers", type=int, nargs="*", default=[4, 64])
    p.add_argument("--t-final", type=float, default=100.0)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.followers:
            m = measure(n, args.t_final, Path(tmp))
            print(
                f"{m['followers']:3d} followers, {m['t_final']:g} s: {m['seconds']:.1f} s to write, "
                f"{m['mb']:.1f} MB; follower keys {100 * m['follower_keys_per_frame']:.0f}% of "
                "the frames",
                flush=True,
            )


if __name__ == "__main__":
    main()
