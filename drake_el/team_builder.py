"""The ``team`` layout's Diagram (simulation.layout: team): the closed loop of
builder.build_diagram with one MultibodyPlant [team/plant] holding every
follower as a model instance ``follower<i>`` (planar rods, or each
follower's robot: model file parsed with its models scoped ``follower<i>::``,
robot_files.add_robot_instance), and one system per kind for
the whole team: [team/disturbance] (C++), [team/observer], [team/controller],
[team/lumped_disturbance] (drake_el.systems.team). Each follower's nominal
model stays its own. The exported ports keep their per-follower names
(``follower2/state``, ``follower2/u``, ...; C++ Demultiplexers), and one
logger records the whole team's signals, sliced per follower by simulate.py.
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    LogVectorOutput,
    Multiplexer,
    Sine,
)

from drake_el import arms
from drake_el import team_laws as tl
from drake_el.built_diagram import BuiltDiagram, FollowerParts, add_signal_logger
from drake_el.robot_files import add_robot_instance
from drake_el.scenario import ScenarioError, dynamic_parameters, observer_gains
from drake_el.scenario_types import TriggerMode
from drake_el.systems.sources import ExternalDisturbance, LeaderTrajectory
from drake_el.systems.team import (
    TeamLumpedDisturbanceMonitor,
    TeamObserver,
    team_controller_class,
)


@dataclass
class TeamParts:
    """Handles to the ``team`` layout's systems and loggers. ``state_index``
    (N, 2n) picks x_i = [q_i; v_i] from the plant's state; ``instances`` the
    followers' model instances; ``loggers``: ``signals`` (the plant's state,
    then u, tau-hat and tau of every follower), ``trigger`` (per step,
    3 per follower), ``eta`` (dynamic mode)."""

    plant: object
    instances: list
    state_index: np.ndarray
    observer: object
    controller: object
    monitor: object
    disturbance: object
    loggers: dict = field(default_factory=dict)


def _add_team_plant(builder, scenario):
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(time_step=0.0)
    instances, joint_names = [], []
    robots = scenario.followers[0].actual.robot is not None
    gravity = float(scenario.followers[0].actual.gravity)
    for i, fc in enumerate(scenario.followers):
        name = f"follower{i + 1}"
        if robots:
            instance, names = add_robot_instance(
                plant, fc.actual.robot, gravity, name, key=f"followers[{i}].actual.robot"
            )
        else:
            instance = plant.AddModelInstance(name)
            arms.add_planar_arm(plant, fc.actual, instance)
            names = [f"joint{k + 1}" for k in range(len(fc.actual.masses))]
        instances.append(instance)
        joint_names.append(names)
    # Rods swing in the x-y plane (gravity along -y), model files along -z,
    # as in each follower's own plant (arms.make_arm).
    plant.mutable_gravity_field().set_gravity_vector(
        [0.0, 0.0, -gravity] if robots else [0.0, -gravity, 0.0]
    )
    plant.Finalize()
    plant.set_name("team/plant")
    builder.AddSystem(plant)
    n, nq = scenario.num_joints, plant.num_positions()
    q_index = np.zeros((len(instances), n), dtype=int)
    v_index = np.zeros((len(instances), n), dtype=int)
    # The actuation input's order: actuator indices, a removed one skipped.
    rank = {int(a): r for r, a in enumerate(sorted(plant.GetJointActuatorIndices()))}
    for i, (instance, names) in enumerate(zip(instances, joint_names)):
        if len(names) != n:
            raise ScenarioError(f"followers[{i}].actual: {len(names)} joints, the leader has {n}")
        for k, joint_name in enumerate(names):
            joint = plant.GetJointByName(joint_name, instance)
            q_index[i, k] = joint.position_start()
            v_index[i, k] = joint.velocity_start()
            acts = [
                a
                for a in plant.GetJointActuatorIndices(instance)
                if plant.get_joint_actuator(a).joint().index() == joint.index()
            ]
            if len(acts) != 1 or rank[int(acts[0])] != i * n + k:  # u stacked per follower
                raise ScenarioError(
                    f"followers[{i}].actual: joint {joint_name!r}'s actuator is not the "
                    f"follower's actuator {k + 1} in the whole team's plant (set actuate: all)"
                )
    return plant, instances, np.hstack((q_index, nq + v_index)), v_index


def _add_team_disturbance(builder, scenario, v_index):
    """Every follower's tau*_i(t), as the plant's applied generalized force
    (velocity order), C++: up to tl.SAME_BITS_UP_TO followers each
    follower's own ExternalDisturbance (a Sine and a MatrixGain, as in the
    per-follower layout: Eigen's vectorized sin rounds an element by where
    it sits in its vector, so one long Sine would differ in the last bit),
    stacked by a Multiplexer; above, one Sine and one sparse gain."""
    N, n = scenario.num_followers, scenario.num_joints
    flat = [
        (v_index[i, j], s)
        for i, fc in enumerate(scenario.followers)
        for j, joint in enumerate(fc.disturbance)
        for s in joint
    ]
    if not flat:
        return builder.AddNamedSystem("team/disturbance", ConstantVectorSource(np.zeros(N * n)))
    in_order = np.array_equal(v_index.reshape(-1), np.arange(N * n))
    if N <= tl.SAME_BITS_UP_TO and in_order:
        total = builder.AddNamedSystem("team/disturbance", Multiplexer([n] * N))
        for i, fc in enumerate(scenario.followers):
            own = builder.AddSystem(
                ExternalDisturbance(fc.disturbance, name=f"follower{i + 1}/disturbance")
            )
            builder.Connect(own.get_tau_star_output_port(), total.get_input_port(i))
        return total
    from pydrake.systems.primitives import SparseMatrixGain
    from scipy.sparse import csc_matrix

    sine = builder.AddNamedSystem(
        "team/disturbance_sines",
        Sine(
            np.array([s.amplitude for _, s in flat], dtype=float),
            np.array([s.frequency for _, s in flat], dtype=float),
            np.array([s.phase for _, s in flat], dtype=float),
        ),
    )
    # A sparse gain: a dense one would cost O(N^2) at every integrator stage.
    rows = np.array([row for row, _ in flat])
    S = csc_matrix((np.ones(len(flat)), (rows, np.arange(len(flat)))), shape=(N * n, len(flat)))
    total = builder.AddNamedSystem("team/disturbance", SparseMatrixGain(S))
    builder.Connect(sine.get_output_port(0), total.get_input_port())
    return total


def build_team_diagram(
    scenario,
    *,
    graph,
    lemma,
    k_m_lower: float,
    trigger_gain: float,
    log_events: bool,
    trigger_law,
    control_law,
    zoh_at_every_check: bool,
    leader_log,
    follower_log,
):
    """The ``team`` layout's BuiltDiagram (arguments computed by build_diagram)."""

    N, n = scenario.num_followers, scenario.num_joints
    log_period = scenario.simulation.log_period
    names = [f"follower{i + 1}" for i in range(N)]
    builder = DiagramBuilder()
    leader = builder.AddSystem(LeaderTrajectory(scenario.leader, name="leader"))
    leader_ports = {
        "position": leader.get_position_output_port(),
        "velocity": leader.get_velocity_output_port(),
    }
    leader_loggers = {
        "signals": add_signal_logger(
            builder, "leader", [leader_ports[key] for key in leader_log], log_period
        )
    }
    for key in leader_log:
        builder.ExportOutput(leader_ports[key], f"leader/{key}")

    plant, instances, state_index, v_index = _add_team_plant(builder, scenario)
    models = [arms.nominal_model(fc.nominal) for fc in scenario.followers]
    disturbance = _add_team_disturbance(builder, scenario, v_index)
    builder.Connect(disturbance.get_output_port(), plant.get_applied_generalized_force_input_port())
    state = plant.get_state_output_port()
    mode = scenario.trigger.mode
    controller = builder.AddNamedSystem(
        "team/controller",
        team_controller_class(mode)(
            models=models,
            controller=scenario.controller,
            trigger=scenario.trigger,
            trigger_gain=trigger_gain,
            edges=tl.GraphEdges.from_matrix(graph.adjacency, graph.pinning, n),
            state_index=state_index,
            labels=names,
            trigger_law=trigger_law,
            control_law=control_law,
            dynamic=(
                [dynamic_parameters(scenario.trigger, i) for i in range(N)]
                if mode is TriggerMode.DYNAMIC
                else None
            ),
            unrestricted_update_at_every_check=zoh_at_every_check,
        ),
    )
    u = controller.get_control_output_port()
    builder.Connect(u, plant.get_actuation_input_port())
    builder.Connect(state, controller.get_state_input_port())
    builder.Connect(leader_ports["position"], controller.get_leader_position_input_port())
    builder.Connect(leader_ports["velocity"], controller.get_leader_velocity_input_port())
    monitor = builder.AddNamedSystem(
        "team/lumped_disturbance", TeamLumpedDisturbanceMonitor(models, state_index, v_index)
    )
    builder.Connect(state, monitor.get_state_input_port())
    builder.Connect(
        plant.get_generalized_acceleration_output_port(), monitor.get_acceleration_input_port()
    )
    builder.Connect(u, monitor.get_control_input_port())
    kind = scenario.observer.kind
    observer = None
    if kind == "hodo":
        observer = builder.AddNamedSystem(
            "team/observer",
            TeamObserver(
                models,
                observer_gains(scenario),
                scenario.observer.period,
                state_index,
                np.array([fc.v0 for fc in scenario.followers], dtype=float),
            ),
        )
        builder.Connect(state, observer.get_state_input_port())
        builder.Connect(u, observer.get_control_input_port())
        tau_hat = observer.get_disturbance_estimate_output_port()
    elif kind == "none":
        zero = builder.AddNamedSystem("team/no_observer", ConstantVectorSource(np.zeros(N * n)))
        tau_hat = zero.get_output_port()
    else:  # ideal
        if controller.HasDirectFeedthrough(
            controller.get_disturbance_estimate_input_port().get_index(),
            controller.get_control_output_port().get_index(),
        ):
            raise ScenarioError(
                f"observer.kind: {kind} needs a held control (the lumped disturbance depends "
                "on u_i through the plant's acceleration): not with trigger.mode continuous "
                "or a control law that needs current values"
            )
        tau_hat = monitor.get_lumped_disturbance_output_port()
    builder.Connect(tau_hat, controller.get_disturbance_estimate_input_port())
    tau = monitor.get_lumped_disturbance_output_port()

    team_signals = {"state": state, "u": u, "tau_hat": tau_hat, "tau": tau}
    loggers = {
        "signals": add_signal_logger(
            builder, "team", [team_signals[key] for key in follower_log], log_period
        )
    }
    if log_events and mode is not TriggerMode.CONTINUOUS:
        logger = LogVectorOutput(controller.get_trigger_output_port(), builder, 0.0)
        logger.set_name("team/trigger_logger")
        loggers["trigger"] = logger
    if controller.trigger_state_size:
        logger = LogVectorOutput(controller.get_eta_output_port(), builder, log_period)
        logger.set_name("team/eta_logger")
        loggers["eta"] = logger
    # The per-follower ports, by name, as in the per-follower layout.
    demuxes = {}
    for key in ("u", "tau_hat", "tau"):
        demuxes[key] = builder.AddNamedSystem(f"team/{key}_demux", Demultiplexer(N * n, n))
        builder.Connect(team_signals[key], demuxes[key].get_input_port())
    followers = []
    for i, name in enumerate(names):
        builder.ExportOutput(plant.get_state_output_port(instances[i]), f"{name}/state")
        for key in ("u", "tau_hat", "tau"):
            builder.ExportOutput(demuxes[key].get_output_port(i), f"{name}/{key}")
        followers.append(
            FollowerParts(name, plant, observer, controller, monitor, disturbance, loggers={})
        )
    diagram = builder.Build()
    diagram.set_name("drake_el")
    team = TeamParts(
        plant, instances, state_index, observer, controller, monitor, disturbance, loggers
    )
    return BuiltDiagram(
        diagram=diagram,
        scenario=scenario,
        graph=graph,
        leader=leader,
        graph_mux=None,
        followers=followers,
        leader_loggers=leader_loggers,
        norm_WH=lemma.norm_WH,
        k_m_lower=k_m_lower,
        layout="team",
        team=team,
    )
