"""Writes tests/data/speed_reference.npz, the reference of
tests/test_speed_equivalence.py: 0.5 s of the letter in periodic and
witness modes (event times of every follower; q, v, u and tau-hat at the
log times).

    PYTHONPATH=. python tests/data/make_speed_reference.py

The stored file was written by the code of commit dd80fce, before the
two-joint fast path and the per-mode controller classes: rerunning this
script with later code overwrites that reference with the new code's own
results, so rerun it only on purpose.
"""

from pathlib import Path

import numpy as np

from drake_el.scenario import load_scenario, replace
from drake_el.simulate import run

HORIZON = 0.5
MODES = ("periodic", "witness")
OUT = Path(__file__).resolve().parent / "speed_reference.npz"


def reference_arrays(mode: str, horizon: float = HORIZON) -> dict[str, np.ndarray]:
    """The arrays stored for ``mode``, keyed ``<mode>/<name>``."""
    result = run(replace(load_scenario(), **{"trigger.mode": mode}), t_final=horizon)
    out = {f"{mode}/{key}": getattr(result, key) for key in ("t", "q", "v", "u", "tau_hat")}
    for i, times in enumerate(result.events):
        out[f"{mode}/events{i}"] = np.asarray(times)
    return out


def main() -> None:
    arrays = {}
    for mode in MODES:
        arrays.update(reference_arrays(mode))
    np.savez_compressed(OUT, **arrays)
    print(f"{OUT}: {len(arrays)} arrays")


if __name__ == "__main__":
    main()
