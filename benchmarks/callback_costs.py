"""Where a drake_el run's time goes beyond Drake's floor: per Python callback
and per pybind11 call.

    python benchmarks/callback_costs.py [--t-final 2] [--mode periodic]

Three measurements of the letter's scenario, after 0.5 s of warm-up:

1. Each Python callback's inclusive wall time (a timing wrapper around it:
   its own Python, the pybind11 calls it makes and what Drake computes for
   them, such as an input port's upstream outputs), its calls per simulated
   second and its share of the run.
2. The pybind11 calls each callback makes (Eval, get_mutable_value, ...),
   counted by a profile hook in a separate, untimed stretch of the run.
3. What one of those calls costs, timed in a loop on the live context of
   the end of the run (cached ports: the cost of the crossing itself), and
   what Drake's entering a Python callback costs: a 1 ms discrete update
   written in Python that does nothing, against the same update of a C++
   ZeroOrderHold.

The table it prints splits each callback's time into its pybind11 calls
(count x cost) and the rest (the interpreter running drake_el's code, NumPy,
and Drake's work inside the calls when a cache is cold).
"""

import argparse
import collections
import sys
import time
import timeit
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from run import CALLBACKS, ring_scenario  # noqa: E402 (benchmarks/ is not a package)

WARM_UP = 0.5  # s simulated before anything is measured


def _callback_methods() -> list[tuple[type, str]]:
    import importlib

    out = []
    for path, names in CALLBACKS.items():
        module_name, cls_name = path.rsplit(".", 1)
        cls = getattr(importlib.import_module(module_name), cls_name)
        out += [(cls, name) for name in names if name in cls.__dict__]
    return out


class _Patched:
    """Replaces each callback method by ``wrap(label, method)`` while the
    block runs (before the diagram is built: a system binds its callbacks
    at construction)."""

    def __init__(self, wrap):
        self._wrap = wrap
        self._originals = []

    def __enter__(self):
        for cls, name in _callback_methods():
            f = cls.__dict__[name]
            self._originals.append((cls, name, f))
            setattr(cls, name, self._wrap(f"{cls.__name__}.{name}", f))
        return self

    def __exit__(self, *exc):
        for cls, name, f in self._originals:
            setattr(cls, name, f)


def _build(mode: str, ring: int | None = None):
    """The letter's scenario (``ring`` None) or benchmarks/run.py's ring of
    ``ring`` followers, in trigger mode ``mode``, initialized."""
    from drake_el.builder import build_diagram
    from drake_el.scenario import load_scenario, replace
    from drake_el.simulate import make_simulator

    base = load_scenario() if ring is None else ring_scenario(ring)
    built = build_diagram(replace(base, **{"trigger.mode": mode}))
    simulator = make_simulator(built)
    simulator.Initialize()
    return built, simulator


def callback_times(mode: str, t_final: float, ring: int | None = None) -> tuple[dict, float]:
    """{callback: (calls, inclusive seconds)} over [WARM_UP, WARM_UP + t_final]
    and the wall time of that stretch."""
    totals = collections.defaultdict(lambda: [0, 0.0])
    active = [False]
    clock = time.perf_counter

    def wrap(label, f):
        entry = totals[label]

        def timed(*args, **kwargs):
            if not active[0]:
                return f(*args, **kwargs)
            t0 = clock()
            try:
                return f(*args, **kwargs)
            finally:
                entry[0] += 1
                entry[1] += clock() - t0

        return timed

    with _Patched(wrap):
        _, simulator = _build(mode, ring)
        simulator.AdvanceTo(WARM_UP)
        active[0] = True
        t0 = clock()
        simulator.AdvanceTo(WARM_UP + t_final)
        wall = clock() - t0
    return {k: tuple(v) for k, v in totals.items() if v[0]}, wall


def crossings_per_callback(mode: str, t_final: float, ring: int | None = None) -> dict:
    """{callback: Counter(pybind11 function name -> calls)}, and the calls of
    each callback, over t_final simulated seconds after the warm-up."""
    stack: list[str] = []
    counts = collections.defaultdict(collections.Counter)
    calls = collections.Counter()

    def wrap(label, f):
        def counted(*args, **kwargs):
            stack.append(label)
            calls[label] += 1
            try:
                return f(*args, **kwargs)
            finally:
                stack.pop()

        return counted

    def hook(frame, event, arg):
        if event == "c_call" and stack:
            name = getattr(arg, "__qualname__", "")
            if name.startswith("PyCapsule."):  # a pybind11 function
                counts[stack[-1]][name.removeprefix("PyCapsule.")] += 1

    with _Patched(wrap):
        _, simulator = _build(mode, ring)
        simulator.AdvanceTo(WARM_UP)
        calls.clear()
        sys.setprofile(hook)
        try:
            simulator.AdvanceTo(WARM_UP + t_final)
        finally:
            sys.setprofile(None)
    return {label: (calls[label], counts[label]) for label in calls}


def crossing_costs(mode: str, ring: int | None = None, loops: int = 20000) -> dict:
    """Seconds per call of the pybind11 calls the callbacks make, timed on
    the live context of follower 1's controller and observer (cached)."""
    from pydrake.systems.framework import EventStatus

    built, simulator = _build(mode, ring)
    simulator.AdvanceTo(WARM_UP)
    part = built.followers[0]
    controller, observer = part.controller, part.observer
    root = simulator.get_context()
    ctx = controller.GetMyContextFromRoot(root)
    discrete = ctx.get_discrete_state().Clone()  # a copy: no cache invalidated
    # A clone's state: no cache of the run's context is invalidated.
    state = observer.GetMyContextFromRoot(root.Clone()).get_mutable_state()
    held = controller.discrete_state_index("held")
    state_port = controller.get_state_input_port()
    state_port.Eval(ctx)
    cases = {
        "Eval": lambda: state_port.Eval(ctx),
        "get_time": lambda: ctx.get_time(),
        "get_discrete_state": lambda: ctx.get_discrete_state(),
        "get_mutable_value": lambda: discrete.get_mutable_value(held),
        "get_value": lambda: discrete.get_value(held),
        "get_mutable_discrete_state": lambda: state.get_mutable_discrete_state(0),
        "Succeeded": EventStatus.Succeeded,
    }
    empty = min(timeit.repeat(lambda: None, number=loops, repeat=5)) / loops
    costs = {
        name: max(min(timeit.repeat(fn, number=loops, repeat=5)) / loops - empty, 0.0)
        for name, fn in cases.items()
    }
    # The work behind a check and an observer update: h_i of eq. (10) from
    # the inputs (three Evals and the two-joint math), and the HODO's step,
    # with the inputs cached, and after a change of the arms' state (as
    # after every integrator step: the inputs' upstream is computed again).
    clone = root.Clone()
    cctx = controller.GetMyContextFromRoot(clone)
    octx = observer.GetMyContextFromRoot(clone)
    held_terms = cctx.get_discrete_state(held).value()
    z = octx.get_discrete_state().get_vector(0).CopyToVector()
    invalidate = clone.get_mutable_continuous_state_vector  # notifies every x dependent
    work = {
        "h_i from the inputs, cached": lambda: controller._rule_value(cctx, held_terms),
        "h_i from the inputs, after a state change": lambda: (
            invalidate(),
            controller._rule_value(cctx, held_terms),
        ),
        "HODO step from the inputs, cached": lambda: observer._affine_map(octx, z),
        "HODO step from the inputs, after a state change": lambda: (
            invalidate(),
            observer._affine_map(octx, z),
        ),
        "the state change alone": invalidate,
    }
    work_loops = max(1, loops // 4)
    for name, fn in work.items():
        costs[name] = max(
            min(timeit.repeat(fn, number=work_loops, repeat=5)) / work_loops - empty, 0.0
        )
    for name in ("h_i", "HODO step"):
        key = f"{name} from the inputs, after a state change"
        costs[key] = max(costs[key] - costs["the state change alone"], 0.0)
    return costs


def python_entry_cost() -> float:
    """Seconds Drake spends more per discrete update when the update is a
    Python callback that does nothing than when it is a C++ ZeroOrderHold."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder, LeafSystem
    from pydrake.systems.primitives import ConstantVectorSource, ZeroOrderHold

    class Idle(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareDiscreteState(1)
            self.DeclarePeriodicDiscreteUpdateEvent(0.001, 0.0, lambda context, values: None)

    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource([1.0]))
    hold = builder.AddSystem(ZeroOrderHold(0.001, 1))
    builder.Connect(source.get_output_port(), hold.get_input_port())
    cpp = builder.Build()

    def per_update(system) -> float:
        simulator = Simulator(system)
        simulator.Initialize()
        t0 = time.perf_counter()
        simulator.AdvanceTo(10.0)
        return (time.perf_counter() - t0) / 10000

    rounds = [(per_update(Idle()), per_update(cpp)) for _ in range(3)]  # interleaved
    return sorted(py - c for py, c in rounds)[1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-final", type=float, default=2.0, help="simulated seconds measured")
    parser.add_argument("--mode", default="periodic", choices=("periodic", "witness"))
    parser.add_argument(
        "--ring", type=int, default=None, help="a directed ring of N followers (run.py's rings)"
    )
    parser.add_argument(
        "--loops", type=int, default=20000, help="calls per timing loop of the call costs"
    )
    args = parser.parse_args(argv)
    if not 0 < args.t_final <= 100:
        parser.error("--t-final: expected a number in (0, 100]")

    if args.ring is not None and not 2 <= args.ring <= 1024:
        parser.error("--ring: expected a number of followers in [2, 1024]")
    if not 1 <= args.loops <= 10**7:
        parser.error("--loops: expected an integer in [1, 10000000]")
    times, wall = callback_times(args.mode, args.t_final, args.ring)
    crossings = crossings_per_callback(args.mode, min(args.t_final, 0.5), args.ring)
    costs = crossing_costs(args.mode, args.ring, args.loops)
    entry = python_entry_cost()

    what = "letter" if args.ring is None else f"ring of {args.ring}"
    print(f"{what}, {args.mode} mode, {args.t_final:g} s after {WARM_UP:g} s: {wall:.2f} s wall")
    print("\ncost of one call, in a loop (pybind11 calls on cached values; then the work")
    print("behind a check and an observer update):")
    for name, seconds in costs.items():
        print(f"  {name}: {seconds * 1e6:.3f} us")
    print(f"  Drake entering an idle Python update, above a C++ one: {entry * 1e6:.3f} us")
    print(
        "\n| callback | calls / sim s | us per call | share of the run | pybind11 calls per call "
        "| their us per call | rest us per call |"
    )
    print("|---|---|---|---|---|---|---|")
    total = 0.0
    for label, (calls, seconds) in sorted(times.items(), key=lambda kv: -kv[1][1]):
        total += seconds
        n_calls, counter = crossings.get(label, (0, collections.Counter()))
        per = {k: v / n_calls for k, v in counter.items()} if n_calls else {}
        crossing_us = sum(c * costs.get(k, 0.0) for k, c in per.items()) * 1e6 + entry * 1e6
        us = seconds / calls * 1e6
        listed = ", ".join(f"{k} {v:.2g}" for k, v in sorted(per.items(), key=lambda kv: -kv[1]))
        print(
            f"| {label} | {calls / args.t_final:.0f} | {us:.2f} | {seconds / wall:.0%} | "
            f"{listed or '-'} | {crossing_us:.2f} | {us - crossing_us:.2f} |"
        )
    print(f"\nPython callbacks, inclusive: {total / wall:.0%} of the run's wall time")
    print("(the timing wrappers add their own cost: compare shares, not totals)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
