"""Your own consensus law in place of the letter's eq. (11), and the two compared.

The law below is a smooth sliding-mode law: tanh(s_i / width) in place of
sign(s_i), with computed torque through the nominal model, all held from
the last event:

    u_i = M-hat_i (-k1 s_i - k2 tanh(s_i / width) - f_i - tau-hat_i)(t_k),
    s_i = x_i2r + kappa x_i1r.

It follows drake_el.control_laws.ControlLaw: ``terms`` samples what is held
at an event, ``control`` makes u_i from the held terms. Its trigger is the
relative one (an event when ||held - current|| reaches sigma ||s_i|| +
a e^(-c t)). From Python: ``run(scenario, control_law=law)``; from YAML,
``controller: {law: tanh_smc}`` once installed as an entry point
(docs/extending.md, "Your own controller").

python examples/custom_controller.py            # 10 s
python examples/custom_controller.py --short    # 0.2 s (what the tests run)
"""

import argparse

import numpy as np

from drake_el.cli import positive_time
from drake_el.control_laws import ControlLaw, LocalInformation
from drake_el.scenario import load_scenario
from drake_el.simulate import run


class TanhSlidingModeLaw(ControlLaw):
    """u_i = M-hat_i (-k1 s_i - k2 tanh(s_i / width) - f_i - tau-hat_i), held."""

    name = "tanh_smc"

    def __init__(self, kappa=1.0, k1=2.0, k2=1.2, width=0.05):
        self.kappa, self.k1, self.k2, self.width = kappa, k1, k2, width

    def sizes(self, n):
        return 4 * n, n  # four held terms of n floats each; the signal s_i

    def terms(self, info: LocalInformation):
        s = info.x2r + self.kappa * info.x1r
        smooth = np.tanh(s / self.width)
        terms = np.array((s, smooth, info.bias, info.tau_hat)) @ info.M.T  # M-hat times each
        terms[2] = -info.bias  # g^-1 f_i = -(C-hat v + G-hat)
        return terms.reshape(-1), s

    def control(self, held, current):
        s, smooth, f, tau_hat = held.reshape(4, -1)
        return -self.k1 * s - self.k2 * smooth - f - tau_hat


law = TanhSlidingModeLaw()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--short", action="store_true", help="a 0.2 s run")
    parser.add_argument("--t-final", type=positive_time, default=10.0)
    args = parser.parse_args(argv)
    t_final = 0.2 if args.short else args.t_final

    scenario = load_scenario()
    print(f"letter's scenario, {t_final:g} s: events per follower, RMS |q_i - q_0|")
    for label, control_law in (("eq. (11)", None), (law.name, law)):
        result = run(scenario, t_final=t_final, control_law=control_law)
        rms = np.sqrt(np.mean((result.q - result.q_leader[:, None, :]) ** 2))
        ended = "finished" if result.complete else f"stopped: {result.reason}"
        events = [len(e) for e in result.events]
        print(f"{label:>10}: {ended}, events {events}, RMS error {rms:.3g} rad")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
