"""The floor: what Drake itself costs for the letter's diagram, with no Python at run time.

    python benchmarks/drake_floor.py [--t-final 100]

drake_el's diagram (builder.build_diagram) with each follower's two Python
LeafSystems, the HODO and the event-triggered controller, replaced by C++
``LinearSystem`` stand-ins with the same ports, the same sampling period
(1 ms) and the same discrete-state sizes. Everything else is the same
diagram: the four MultibodyPlant arms with the same integrator (RK3, error
controlled, accuracy 1e-6, max step 1 ms), the disturbance and leader
sources, the graph mux, tau-hat's MatrixGain, the loggers (the tau monitor,
evaluated at log times only, stays Python).

The stand-in controller is a sampled PD law on the local differences of
eq. (7) (u_i = -Kp x_i1r - Kd x_i2r, held 1 ms): the arms follow the leader,
and in the letter's scenario the integrator takes about as many steps as in
drake_el's periodic mode (113,996 against 114,855 in 100 s), but on a ring
of 64 it moves the arms otherwise and takes more. With ``replay=True`` the
stand-in instead drives its arm with drake_el's own u_i(t): computed first
(not timed) by the NumPy model of benchmarks/numpy_bar.py, which a test
holds to drake_el's periodic mode, and replayed through a C++
TrajectorySource sampled and held every 1 ms. Then the arms take drake_el's
trajectories (q within about 1e-8 over 2 s) and the integrator its steps;
but replay is open loop, so only short horizons (the ring cases: 2 s). The
stand-in observer is a stable linear filter of [v_i; u_i], sampled by a
discrete update (drake_el's observer update is an unrestricted one, handled
before the checks; the floor does not pay for that). Neither computes anything
of the letter at run time: the floor's wall time is the part of a run that
no change to drake_el's Python can remove (the plants' integration, Drake's
event dispatch, cache invalidation and logging).
"""

import argparse
import contextlib
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Demultiplexer,
    LinearSystem,
    Multiplexer,
    TrajectorySource,
    ZeroOrderHold,
)
from pydrake.trajectories import PiecewisePolynomial

from drake_el import builder as builder_module
from drake_el.errors import ScenarioError
from drake_el.scenario import load_scenario, replace


class FloorObserver(Diagram):
    """C++ stand-in for HighOrderDisturbanceObserver: z+ = 0.9 z + G [v; u],
    sampled every ``period`` (same ports and state size)."""

    def __init__(self, model, gains, period, initial_velocity=None):
        super().__init__()
        n, m = model.num_joints, len(gains)
        self.order = m
        self._n = n
        b = DiagramBuilder()
        inputs = b.AddNamedSystem("inputs", Multiplexer([2 * n, n]))
        G = np.zeros((m * n, 3 * n))
        G[:n, n : 2 * n] = 0.01 * np.eye(n)
        G[:n, 2 * n :] = 0.01 * np.eye(n)
        filt = b.AddNamedSystem(
            "filter",
            LinearSystem(0.9 * np.eye(m * n), G, np.eye(m * n), np.zeros((m * n, 3 * n)), period),
        )
        b.Connect(inputs.get_output_port(), filt.get_input_port())
        b.ExportInput(inputs.get_input_port(0), "state")
        b.ExportInput(inputs.get_input_port(1), "control")
        b.ExportOutput(filt.get_output_port(), "observer_state")
        b.BuildInto(self)

    def get_state_input_port(self):
        return self.GetInputPort("state")

    def get_control_input_port(self):
        return self.GetInputPort("control")

    def get_observer_state_output_port(self):
        return self.GetOutputPort("observer_state")

    def get_disturbance_estimate_output_port(self):
        # build_diagram replaces it by tau-hat's MatrixGain on [z; x].
        return self.GetOutputPort("observer_state")

    def estimate_matrix(self) -> np.ndarray:
        n, m = self._n, self.order
        E = np.zeros((n, m * n + 2 * n))
        E[:, :n] = np.eye(n)
        return E


class FloorController(Diagram):
    """C++ stand-in for EventTriggeredSlidingModeController: a PD law on the
    local differences, held every ``trigger.period``; discrete state [u; 3
    trigger values] (the trigger output is logged every step, as drake_el's).
    With ``replay`` = (breaks, samples) the control output is that recorded
    u_i(t), sampled and held every ``trigger.period``, instead of the PD law."""

    def __init__(
        self,
        model,
        controller,
        trigger,
        trigger_gain,
        label="controller",
        replay=None,
        trigger_law=None,
        unrestricted_update_at_every_check=False,
        dynamic=None,
        control_law=None,
        outbox=0,
    ):
        super().__init__()
        del control_law  # the floor's own PD law (or a replay) stands in for any law
        del outbox  # no network in the floor: no samples kept for one
        assert trigger_law is None, "the floor has no trigger function"
        assert dynamic is None, "the floor has no dynamic trigger"
        self.dynamic = None  # no dynamic trigger ...
        self.trigger_state_size = 0  # ... and no trigger state: the builder logs no eta
        # (No witness in the floor: the builder's promise has nothing to save.)
        del unrestricted_update_at_every_check
        n = model.num_joints
        b = DiagramBuilder()
        inputs = b.AddNamedSystem("inputs", Multiplexer([2 * n, 2 * n, n]))
        B = np.zeros((n + 3, 5 * n))
        B[:n, 2 * n : 3 * n] = -20.0 * np.eye(n)  # -Kp x_i1r
        B[:n, 3 * n : 4 * n] = -5.0 * np.eye(n)  # -Kd x_i2r
        hold = b.AddNamedSystem(
            "hold",
            LinearSystem(
                np.zeros((n + 3, n + 3)),
                B,
                np.eye(n + 3),
                np.zeros((n + 3, 5 * n)),
                float(trigger.period),
            ),
        )
        split = b.AddNamedSystem("split", Demultiplexer([n, 3]))
        b.Connect(inputs.get_output_port(), hold.get_input_port())
        b.Connect(hold.get_output_port(), split.get_input_port())
        for k, port in enumerate(("state", "local_differences", "disturbance_estimate")):
            b.ExportInput(inputs.get_input_port(k), port)
        if replay is None:
            b.ExportOutput(split.get_output_port(0), "control")
        else:  # u_i(t) replayed: the plants move as in drake_el
            breaks, samples = replay
            source = b.AddNamedSystem(
                "replayed_u", TrajectorySource(PiecewisePolynomial.ZeroOrderHold(breaks, samples))
            )
            # Sampled at each t_k and held, as drake_el's controller holds u:
            # the plants never see the source's jumps inside a step.
            hold_u = b.AddNamedSystem("hold_u", ZeroOrderHold(float(trigger.period), n))
            b.Connect(source.get_output_port(), hold_u.get_input_port())
            b.ExportOutput(hold_u.get_output_port(), "control")
        b.ExportOutput(split.get_output_port(1), "trigger")
        b.BuildInto(self)

    def get_state_input_port(self):
        return self.GetInputPort("state")

    def get_local_differences_input_port(self):
        return self.GetInputPort("local_differences")

    def get_disturbance_estimate_input_port(self):
        return self.GetInputPort("disturbance_estimate")

    def get_control_output_port(self):
        return self.GetOutputPort("control")

    def get_trigger_output_port(self):
        return self.GetOutputPort("trigger")


def _sparse_gain(rows, cols, values, shape):
    from pydrake.systems.primitives import SparseMatrixGain
    from scipy.sparse import csc_matrix

    return SparseMatrixGain(csc_matrix((values, (rows, cols)), shape=shape))


class TeamFloorObserver(Diagram):
    """C++ stand-in for drake_el.systems.team.TeamObserver (simulation.layout:
    team): z = a sample of G [v; u] held every ``period`` (one sparse gain
    and one ZeroOrderHold; the same ports and state size, m n per follower)."""

    def __init__(self, models, gains, period, state_index, initial_velocities):
        super().__init__()
        N, n, m = len(models), state_index.shape[1] // 2, len(gains)
        width = int(state_index.max()) + 1
        b = DiagramBuilder()
        inputs = b.AddNamedSystem("inputs", Multiplexer([width, N * n]))
        rows = (np.arange(N)[:, None] * m * n + np.arange(n)).reshape(-1)  # z_i1 of each
        v_cols = state_index[:, n:].reshape(-1)
        u_cols = width + np.arange(N * n)
        gain = b.AddNamedSystem(
            "gain",
            _sparse_gain(
                np.concatenate((rows, rows)),
                np.concatenate((v_cols, u_cols)),
                np.full(2 * N * n, 0.01),
                (N * m * n, width + N * n),
            ),
        )
        hold = b.AddNamedSystem("hold", ZeroOrderHold(float(period), N * m * n))
        estimate = b.AddNamedSystem(
            "estimate", _sparse_gain(np.arange(N * n), rows, np.ones(N * n), (N * n, N * m * n))
        )
        b.Connect(inputs.get_output_port(), gain.get_input_port())
        b.Connect(gain.get_output_port(), hold.get_input_port())
        b.Connect(hold.get_output_port(), estimate.get_input_port())
        b.ExportInput(inputs.get_input_port(0), "state")
        b.ExportInput(inputs.get_input_port(1), "control")
        b.ExportOutput(estimate.get_output_port(), "disturbance_estimate")
        b.ExportOutput(hold.get_output_port(), "observer_state")
        b.BuildInto(self)

    def get_state_input_port(self):
        return self.GetInputPort("state")

    def get_control_input_port(self):
        return self.GetInputPort("control")

    def get_disturbance_estimate_output_port(self):
        return self.GetOutputPort("disturbance_estimate")

    def get_observer_state_output_port(self):
        return self.GetOutputPort("observer_state")


class TeamFloorController(Diagram):
    """C++ stand-in for the whole team's controllers (drake_el.systems.team): the
    PD law u_i = -20 x_i1r - 5 x_i2r on eq. (7) from the graph's edges (one
    sparse gain), and a 3-per-follower trigger record, held every
    ``trigger.period`` (one ZeroOrderHold); with ``replay`` = (breaks,
    samples) u is the recorded [u_1; ...; u_N](t), sampled and held."""

    trigger_state_size = 0  # no eta: the builder logs none

    def __init__(self, *, models, trigger, edges, state_index, replay=None, **_):
        super().__init__()
        N, n = len(models), state_index.shape[1] // 2
        width = int(state_index.max()) + 1
        b = DiagramBuilder()
        inputs = b.AddNamedSystem("inputs", Multiplexer([width, n, n, N * n]))
        rows, cols, values = [], [], []
        for i in range(N):
            for c, w in zip(edges.terms[i].tolist(), edges.coefficients[i].tolist()):
                if w == 0.0:
                    continue
                for k in range(n):
                    for part, gain in ((0, -20.0), (n, -5.0)):  # x_i1r, x_i2r
                        col = (
                            state_index[c, part + k] if c < N else width + part + k
                        )  # the leader's q_0, v_0 follow the plant's state
                        rows.append(i * n + k)
                        cols.append(col)
                        values.append(gain * w)
        law = b.AddNamedSystem(
            "law", _sparse_gain(rows, cols, values, (N * n + 3 * N, width + 2 * n + N * n))
        )
        hold = b.AddNamedSystem("hold", ZeroOrderHold(float(trigger.period), N * n + 3 * N))
        split = b.AddNamedSystem("split", Demultiplexer([N * n, 3 * N]))
        b.Connect(inputs.get_output_port(), law.get_input_port())
        b.Connect(law.get_output_port(), hold.get_input_port())
        b.Connect(hold.get_output_port(), split.get_input_port())
        for k, port in enumerate(
            ("state", "leader_position", "leader_velocity", "disturbance_estimate")
        ):
            b.ExportInput(inputs.get_input_port(k), port)
        if replay is None:
            b.ExportOutput(split.get_output_port(0), "control")
        else:
            breaks, samples = replay
            source = b.AddNamedSystem(
                "replayed_u", TrajectorySource(PiecewisePolynomial.ZeroOrderHold(breaks, samples))
            )
            hold_u = b.AddNamedSystem("hold_u", ZeroOrderHold(float(trigger.period), N * n))
            b.Connect(source.get_output_port(), hold_u.get_input_port())
            b.ExportOutput(hold_u.get_output_port(), "control")
        b.ExportOutput(split.get_output_port(1), "trigger")
        b.BuildInto(self)

    def get_state_input_port(self):
        return self.GetInputPort("state")

    def get_leader_position_input_port(self):
        return self.GetInputPort("leader_position")

    def get_leader_velocity_input_port(self):
        return self.GetInputPort("leader_velocity")

    def get_disturbance_estimate_input_port(self):
        return self.GetInputPort("disturbance_estimate")

    def get_control_output_port(self):
        return self.GetOutputPort("control")

    def get_trigger_output_port(self):
        return self.GetOutputPort("trigger")


@contextlib.contextmanager
def team_floor_systems(replay=None):
    """team_builder.build_team_diagram with team-shaped stand-ins in place of the
    Python team systems (the lumped-disturbance monitor, evaluated at log
    times only, stays Python); ``replay`` = (breaks, [u_1; ...; u_N] samples)."""
    from drake_el import team_builder

    saved = (team_builder.TeamObserver, team_builder.team_controller_class)

    def controller_class(mode):
        def make(**kwargs):
            return TeamFloorController(replay=replay, **kwargs)

        return make

    team_builder.TeamObserver = TeamFloorObserver
    team_builder.team_controller_class = controller_class
    try:
        yield
    finally:
        team_builder.TeamObserver, team_builder.team_controller_class = saved


@contextlib.contextmanager
def floor_systems(replay: dict | None = None):
    """builder.build_diagram with the stand-ins in place of the Python systems;
    ``replay`` (follower name -> (breaks, u samples)) makes each stand-in
    controller output a recorded u_i(t) instead of its PD law."""
    saved = (builder_module.make_observer, builder_module.make_controller)

    def controller(*args, label="controller", **kwargs):
        return FloorController(*args, label=label, replay=(replay or {}).get(label), **kwargs)

    builder_module.make_observer = FloorObserver
    builder_module.make_controller = controller
    try:
        yield
    finally:
        builder_module.make_observer, builder_module.make_controller = saved


def python_leaf_systems(system) -> list[str]:
    """Names of the leaf systems under ``system`` whose class is written in
    Python (defined outside pydrake)."""
    if isinstance(system, Diagram):
        return [name for sub in system.GetSystems() for name in python_leaf_systems(sub)]
    return [] if type(system).__module__.startswith("pydrake") else [system.get_name()]


def replayed_controls(scenario, t_final: float) -> dict:
    """u_i(t) of drake_el's periodic mode for each follower, from the NumPy
    model of benchmarks/numpy_bar.py (which a test holds to drake_el: same
    events, q to 1e-8): follower name -> (breaks, samples), u held on each
    [t_k, t_k+1)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import numpy_bar

    data = numpy_bar.simulate_sampled(scenario, t_final)
    t, U = data["t"], data["u"]  # U[k] is the u held before t_k's update
    held = np.concatenate((U[1:], U[-1:]), axis=0)  # u held on [t_k, t_k+1)
    return {f"follower{i + 1}": (t, held[:, i, :].T.copy()) for i in range(U.shape[1])}


def simulate_floor(scenario, t_final: float, replay: bool = False) -> dict:
    """Runs the floor diagram for ``t_final`` s: wall time, steps, discrete
    updates, the calls into Python (the tau monitors', at log times only)
    and the followers' final q. With ``replay`` the arms are driven by
    drake_el's own u_i(t) (see replayed_controls, computed before the timed
    run), so they take drake_el's trajectories and steps; without it by the
    stand-in PD law. Replay is open loop: the arms drift away from drake_el's
    trajectories exponentially (after some seconds they tumble and the
    integrator's steps shrink), so replay only short horizons."""
    from drake_el.layouts import layout_for
    from drake_el.simulate import make_simulator
    from drake_el.systems.monitors import LumpedDisturbanceMonitor
    from drake_el.systems.team import TeamLumpedDisturbanceMonitor

    team = layout_for(scenario) == "team"
    monitor = TeamLumpedDisturbanceMonitor if team else LumpedDisturbanceMonitor
    calls = [0]
    calc = monitor._calc

    def counted(*args):
        calls[0] += 1
        return calc(*args)

    # Patched before the build: a system binds its output's calc at construction.
    monitor._calc = counted
    try:
        controls = replayed_controls(scenario, t_final) if replay else None
        if team:
            if controls is not None:  # the whole team's u: [u_1; ...; u_N] per sample
                breaks = controls["follower1"][0]
                names = [f"follower{i + 1}" for i in range(scenario.num_followers)]
                controls = (breaks, np.vstack([controls[name][1] for name in names]))
            systems = team_floor_systems(controls)
        else:
            systems = floor_systems(controls)
        with systems:
            built = builder_module.build_diagram(scenario)
        simulator = make_simulator(built)
        simulator.Initialize()
        t0, cpu0 = time.perf_counter(), time.process_time()
        simulator.AdvanceTo(t_final)
        wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    finally:
        monitor._calc = calc
    context = simulator.get_context()
    if team:
        plant = built.team.plant
        x = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context))
        q = x[built.team.state_index[:, : scenario.num_joints]]
    else:
        q = np.array(
            [p.plant.GetPositions(p.plant.GetMyContextFromRoot(context)) for p in built.followers]
        )
    return dict(
        wall_s=wall,
        cpu_s=cpu,
        steps=simulator.get_num_steps_taken(),
        discrete_updates=simulator.get_num_discrete_updates(),
        python_calls=calls[0],
        python_systems=python_leaf_systems(built.diagram),
        q_final=q,
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-final", default="100", help="simulated seconds (default 100)")
    args = parser.parse_args(argv)
    try:
        t_final = float(args.t_final)
        if not (np.isfinite(t_final) and t_final > 0):
            raise ValueError
    except ValueError:
        print(
            f"error: --t-final: expected a finite number > 0, got {args.t_final!r}", file=sys.stderr
        )
        return 2
    try:
        scenario = replace(load_scenario(), **{"trigger.mode": "periodic"})
    except ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = simulate_floor(scenario, t_final)
    print(
        f"floor: {t_final:g} s simulated in {out['wall_s']:.1f} s wall, "
        f"{out['steps']} steps, {out['discrete_updates']} discrete updates, "
        f"{out['python_calls']} Python calls (Python systems: {', '.join(out['python_systems'])})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
