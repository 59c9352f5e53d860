"""Replace the letter's trigger function, eq. (10), by your own and compare.

The letter's threshold sigma/2 ||s_i|| + a e^(-c t) shrinks towards zero, so
nearly every 1 ms check triggers (docs/modelling-choices.md, "Why the
trigger fires so often"; the counts: docs/results.md). This script
gives every follower a law with a floor under the decaying part,

    h_i = ||WH|| / k_m * sum_k w_k ||e_ik|| - sigma/2 ||s_i|| - max(a e^(-c t), floor),

(the same weights w = (kappa, k1, k2, 1, 1) as eq. (10)), runs the letter's
scenario with both laws and prints events and tracking errors side by side.
Any function h(held, current, s, t, params) -> float can be passed the same
way: ``run(scenario, trigger_law=h)`` or ``build_diagram(scenario, trigger_law=h)``.

python examples/custom_trigger.py                # 10 s, floor 0.2
python examples/custom_trigger.py --floor 0.5    # another floor
python examples/custom_trigger.py --short        # 0.2 s (what the tests run)
"""

import argparse
import math

import numpy as np

from drake_el import laws
from drake_el.cli import positive_time
from drake_el.scenario import load_scenario
from drake_el.simulate import run


def floored_trigger_law(floor: float) -> laws.TriggerLaw:
    """Eq. (10) with the threshold's decaying part kept above ``floor``."""
    if not (math.isfinite(floor) and floor >= 0):
        raise ValueError(f"floor: must be a finite number >= 0, got {floor!r}")

    def floored_eq10(held, current, s, t, params):
        # eq. (10) adds back its own a e^(-ct); subtract the floored one instead
        h = laws.trigger_function(held, current, s, t, params) + laws.decay_term(t, params)
        return h - max(laws.decay_term(t, params), floor)

    # One name per floor in Result.trigger_law and summary.json.
    floored_eq10.__qualname__ = f"floored_trigger_law(floor={floor:g})"
    return floored_eq10


def _non_negative(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--short", action="store_true", help="a 0.2 s run")
    parser.add_argument("--t-final", type=positive_time, default=10.0)
    parser.add_argument("--floor", type=_non_negative, default=0.2)
    args = parser.parse_args(argv)
    t_final = 0.2 if args.short else args.t_final

    scenario = load_scenario()
    rows = []
    for label, law in (
        ("eq. (10)", None),
        (f"floor {args.floor:g}", floored_trigger_law(args.floor)),
    ):
        result = run(scenario, t_final=t_final, trigger_law=law)
        k = result.t >= 0.9 * result.t[-1]
        err = np.abs(result.q[k] - result.q_leader[k][:, None, :]).max()
        events = [len(e) for e in result.events]
        samples = result.t_reached / 1e-3
        saved = 100 * (1 - np.mean(events) / samples)
        rows.append((label, result.complete, events, saved, err, result.wall_time_s))
    print(f"letter's scenario, {t_final:g} s; law: events per follower, 1 kHz samples saved,")
    print("max |q_i - q_0| over the last 10 % of the run")
    for label, complete, events, saved, err, wall in rows:
        ended = "finished" if complete else "stopped"
        print(
            f"{label:>12}: {ended}, events {events}, saved {saved:.1f} %, "
            f"error {err:.3g} rad, wall {wall:.1f} s"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
