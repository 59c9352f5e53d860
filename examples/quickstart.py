"""Build the letter's diagram, simulate it, and print what happened.

python examples/quickstart.py            # 10 s of the letter's scenario
python examples/quickstart.py --short    # 0.2 s (what the tests run)
"""

import argparse

import numpy as np

from drake_el.cli import positive_time
from drake_el.scenario import load_scenario
from drake_el.simulate import run


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--short", action="store_true", help="a 0.2 s run")
    parser.add_argument("--t-final", type=positive_time, default=10.0)
    args = parser.parse_args(argv)
    t_final = 0.2 if args.short else args.t_final

    scenario = load_scenario()  # the letter's scenario, with our documented choices
    result = run(scenario, t_final=t_final)
    print(f"complete: {result.complete} ({result.reason}); wall time {result.wall_time_s:.2f} s")
    for i in range(result.num_followers):
        err = np.abs(result.q[-1, i] - result.q_leader[-1]).max()
        iet = result.inter_event_times(i)
        print(
            f"follower{i + 1}: {len(result.events[i])} events, "
            f"min inter-event {iet.min() if iet.size else float('nan'):.4g} s, "
            f"|q - q0| at t = {result.t[-1]:.3g} s: {err:.3g} rad"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
