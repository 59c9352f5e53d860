"""build_diagram(scenario): the letter's closed loop as one Drake Diagram.

Per follower i (subsystem names in brackets):
  plant [followeri/plant]  MultibodyPlant of the actual arm
  tau*  [followeri/disturbance]  external disturbance, applied to the plant
        as a generalized force (the plant adds it to u_i)
  HODO  [followeri/observer]  eq. (5) (observer.kind: hodo; ``none``: a
        zero source [followeri/no_observer]; ``ideal``: the lumped
        disturbance below; a user's kind: the system its factory builds)
  ETC   [followeri/controller]  eqs. (8)-(11), or controller.law
  tau   [followeri/lumped_disturbance]  true lumped disturbance of eq. (3)
shared: [leader] q0(t), [graph] the local differences of eq. (7); with a
``network`` section, [network] between the arms' states and [graph] (every
link's sampled, delayed, lossy packets; drake_el.systems.network).
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder, System
from pydrake.systems.primitives import (
    ConstantVectorSource,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
)

from drake_el import arms, control_laws, laws, layouts, observer_kinds
from drake_el import network_laws as nl
from drake_el.built_diagram import (  # noqa: F401  (re-exported: builder's own names)
    FOLLOWER_LOG,
    LEADER_LOG,
    BuiltDiagram,
    FollowerParts,
    add_signal_logger,
    log_rows,
)
from drake_el.graph import CommunicationGraph
from drake_el.scenario import (
    Scenario,
    ScenarioError,
    dynamic_parameters,
    observer_gains,
    scheduled_graphs,
    union_graph,
    validate,
)
from drake_el.scenario_types import TriggerMode, event_keys
from drake_el.systems.controller import make_controller
from drake_el.systems.graph_mux import GraphMux, NetworkGraphMux
from drake_el.systems.monitors import LumpedDisturbanceMonitor
from drake_el.systems.network import Network
from drake_el.systems.observer import make_observer
from drake_el.systems.sources import ExternalDisturbance, LeaderTrajectory
from drake_el.text import shown


@dataclass(frozen=True)
class ObserverWiring:
    """What an observer kind's ``wire`` gets for one follower: the builder,
    the follower's name, nominal model, the scenario and its FollowerConfig,
    and the plant's state, the control u_i and the lumped-disturbance
    monitor's system (its output is the true lumped disturbance)."""

    builder: object
    name: str
    model: object
    scenario: Scenario
    follower: object
    state: object
    control: object
    monitor: LumpedDisturbanceMonitor


@dataclass(frozen=True)
class ObserverKind:
    """One ``observer.kind``: ``wire(wiring) -> (the observer system or
    None, the tau-hat_i output port)``; ``zero_order_hold``: its updates are
    unrestricted updates on the observer.period grid (the HODO's, which lets
    the controllers leave a silent witness out); ``needs_held_control``: its
    estimate depends on u_i without delay (the controller's u_i must not
    depend on tau-hat_i directly)."""

    wire: Callable
    zero_order_hold: bool = False
    needs_held_control: bool = False


def _wire_hodo(w: ObserverWiring):
    n = w.scenario.num_joints
    builder = w.builder
    observer = builder.AddNamedSystem(
        f"{w.name}/observer",
        make_observer(
            w.model,
            observer_gains(w.scenario),
            w.scenario.observer.period,
            initial_velocity=np.array(w.follower.v0),
        ),
    )
    builder.Connect(w.state, observer.get_state_input_port())
    builder.Connect(w.control, observer.get_control_input_port())
    tau_hat = observer.get_disturbance_estimate_output_port()
    if observer.get_observer_state_output_port() is not None:
        # tau-hat = z_1 + K_1 v by C++ primitives: the controller's
        # trigger function reads it often, and no Python runs for it.
        z_and_x = builder.AddNamedSystem(
            f"{w.name}/observer_mux", Multiplexer([observer.order * n, 2 * n])
        )
        gain = builder.AddNamedSystem(f"{w.name}/tau_hat", MatrixGain(observer.estimate_matrix()))
        builder.Connect(observer.get_observer_state_output_port(), z_and_x.get_input_port(0))
        builder.Connect(w.state, z_and_x.get_input_port(1))
        builder.Connect(z_and_x.get_output_port(), gain.get_input_port())
        tau_hat = gain.get_output_port()
    return observer, tau_hat


def _wire_none(w: ObserverWiring):
    zero = w.builder.AddNamedSystem(
        f"{w.name}/no_observer", ConstantVectorSource(np.zeros(w.scenario.num_joints))
    )
    return None, zero.get_output_port()


def _wire_ideal(w: ObserverWiring):
    return None, w.monitor.get_lumped_disturbance_output_port()


def _user_kind(factory) -> ObserverKind:
    def wire(w: ObserverWiring):
        system = factory(w.model, w.scenario.observer, np.array(w.follower.v0, dtype=float))
        if not isinstance(system, System) or not system.HasOutputPort("disturbance_estimate"):
            raise ScenarioError(
                f"observer.kind: the factory of {w.scenario.observer.kind} returned "
                f"{shown(system)}; expected a System with an output port "
                "disturbance_estimate"
            )
        w.builder.AddNamedSystem(f"{w.name}/observer", system)
        for port, source in (("state", w.state), ("control", w.control)):
            if system.HasInputPort(port):
                w.builder.Connect(source, system.GetInputPort(port))
        return system, system.GetOutputPort("disturbance_estimate")

    return ObserverKind(wire)


#: The built-in observer kinds (observer.kind; scenario_types.OBSERVER_KINDS).
OBSERVER_KINDS = {
    "hodo": ObserverKind(_wire_hodo, zero_order_hold=True),
    "none": ObserverKind(_wire_none),
    "ideal": ObserverKind(_wire_ideal, needs_held_control=True),
}


def observer_kind(kind: str) -> ObserverKind:
    """The :class:`ObserverKind` ``observer.kind`` names: a built-in one, or
    an installed ``drake_el.observers`` entry point's factory."""
    if kind in OBSERVER_KINDS:
        return OBSERVER_KINDS[kind]
    return _user_kind(observer_kinds.factory_for(kind))


def build_diagram(
    scenario: Scenario,
    *,
    log_events: bool = True,
    trigger_law: laws.TriggerLaw | None = None,
    arm_factory: arms.ArmFactory | None = None,
    control_law: control_laws.ControlLaw | None = None,
) -> BuiltDiagram:
    """Builds the whole closed loop of the letter for ``scenario``.

    ``trigger_law`` replaces eq. (10) in every follower's controller (see
    :class:`EventTriggeredSlidingModeController`); None is the control
    law's own (eq. (10) for the letter's). ``control_law`` replaces the law
    ``controller.law`` names in every follower (see
    :class:`drake_el.control_laws.ControlLaw`).
    ``arm_factory`` replaces the planar arm of rods: each follower's plant
    is ``arm_factory(followers[i].actual)`` and its nominal model the plant
    ``arm_factory(followers[i].nominal)`` (see :data:`drake_el.arms.ArmFactory`);
    k_m of eq. (10) then comes from a search over q. ``log_events`` (True
    or False) adds a logger of each controller's trigger output (not in
    continuous mode, which has no event)."""
    validate(scenario)
    if not isinstance(log_events, bool):  # as the controller's flag: "no" is truthy
        raise ScenarioError(f"log_events: expected True or False, got {shown(log_events)}")
    n = scenario.num_joints
    switching = bool(scenario.graph.schedule)
    # A schedule: eq. (10)'s ||WH|| of the union of its graphs (each graph
    # alone need not satisfy Assumption 1).
    graph = CommunicationGraph(
        *(
            union_graph(scenario.graph)
            if switching
            else (scenario.graph.adjacency, scenario.graph.pinning)
        )
    )
    lemma = graph.lemma1()
    bounds = arms.per_distinct_nominal_arm(
        scenario.followers, lambda params, key: arms.mass_bounds(params, arm_factory, key)
    )
    k_m_lower = min(lo for lo, _ in bounds)
    trigger_gain = lemma.norm_WH / k_m_lower
    log_period = scenario.simulation.log_period
    # The observers' zero-order holds (unrestricted updates, offset 0) fall
    # on every check time when the periods are equal (Drake computes both
    # grids as k * period: one update of each kind per instant, see
    # tests/test_diagram.py::test_checks_and_observer_updates_share_their_instants):
    # the controllers may then leave a silent witness out
    # (WitnessController.DoGetWitnessFunctions; a run
    # compared with one without the promise in tests/test_diagram.py).
    kind = observer_kind(scenario.observer.kind)
    zoh_at_every_check = (
        kind.zero_order_hold and 0 < scenario.observer.period == event_keys(scenario.trigger).period
    )
    if control_law is None:  # one law for every follower (it keeps no state)
        control_law = control_laws.law_for(scenario.controller)
    if layouts.layout_for(scenario, trigger_law=trigger_law, arm_factory=arm_factory) == "team":
        from drake_el.team_builder import build_team_diagram

        return build_team_diagram(
            scenario,
            graph=graph,
            lemma=lemma,
            k_m_lower=k_m_lower,
            trigger_gain=trigger_gain,
            log_events=log_events,
            trigger_law=trigger_law,
            control_law=control_law,
            zoh_at_every_check=zoh_at_every_check,
            leader_log=LEADER_LOG,
            follower_log=FOLLOWER_LOG,
        )

    builder = DiagramBuilder()
    leader = builder.AddSystem(LeaderTrajectory(scenario.leader, name="leader"))
    network = network_logger = None
    outbox = 0  # the samples each controller keeps for a network transmitting at events
    if scenario.network is not None and scenario.network.transmit == "events":
        t = scenario.trigger
        outbox = nl.outbox_size(
            scenario.network.sample_period,
            t.mode is TriggerMode.PERIODIC,
            t.min_interval,
            t.period,
            t.zeno_events,
            t.zeno_window,
        )
    if scenario.network is None and not switching:
        mux = builder.AddSystem(GraphMux(graph, n, name="graph"))
        leader_sink = mux
    else:
        graphs = scheduled_graphs(scenario.graph)
        all_links = nl.links([(a, b) for _, a, b in graphs])
        mux = builder.AddSystem(
            NetworkGraphMux(
                graphs,
                float(scenario.graph.schedule_period),
                all_links,
                n,
                ideal=scenario.network is None,
                name="graph",
            )
        )
        leader_sink = mux
        if scenario.network is not None:
            network = builder.AddSystem(
                Network(
                    scenario.network,
                    all_links,
                    scenario.num_followers,
                    n,
                    horizon=float(scenario.t_final),
                    outbox=outbox,
                )
            )
            leader_sink = network
            if scenario.network.transmit == "events":
                # Per step (every event ends one): the send times of the run
                # (periodic transmission: the samples, known without a log).
                network_logger = LogVectorOutput(network.get_events_output_port(), builder, 0.0)
                network_logger.set_name("network/logger")
    if leader_sink is not None:
        builder.Connect(
            leader.get_position_output_port(), leader_sink.get_leader_position_input_port()
        )
        builder.Connect(
            leader.get_velocity_output_port(), leader_sink.get_leader_velocity_input_port()
        )
    leader_ports = {
        "position": leader.get_position_output_port(),
        "velocity": leader.get_velocity_output_port(),
    }
    leader_loggers = {
        "signals": add_signal_logger(
            builder, "leader", [leader_ports[key] for key in LEADER_LOG], log_period
        )
    }
    for key in LEADER_LOG:
        builder.ExportOutput(leader_ports[key], f"leader/{key}")

    followers = []
    for i, fc in enumerate(scenario.followers):
        name = f"follower{i + 1}"
        plant = arms.make_arm(fc.actual, arm_factory)
        if any(plant is part.plant for part in followers):
            raise ScenarioError(
                f"arm_factory: returned the same plant for {name} as for an earlier follower; "
                "it must build a new plant on each call"
            )
        plant.set_name(f"{name}/plant")
        builder.AddSystem(plant)
        model = arms.nominal_model(fc.nominal, arm_factory)
        controller = builder.AddNamedSystem(
            f"{name}/controller",
            make_controller(
                model=model,
                controller=scenario.controller,
                trigger=scenario.trigger,
                trigger_gain=trigger_gain,
                label=name,
                trigger_law=trigger_law,
                unrestricted_update_at_every_check=zoh_at_every_check,
                dynamic=(
                    dynamic_parameters(scenario.trigger, i)
                    if scenario.trigger.mode is TriggerMode.DYNAMIC
                    else None
                ),
                control_law=control_law,
                outbox=outbox,
            ),
        )
        if kind.needs_held_control and controller.HasDirectFeedthrough(
            controller.get_disturbance_estimate_input_port().get_index(),
            controller.get_control_output_port().get_index(),
        ):
            raise ScenarioError(
                f"observer.kind: {scenario.observer.kind} needs a held control (the lumped "
                "disturbance depends on u_i through the plant's acceleration): not with "
                "trigger.mode continuous or a control law that needs current values"
            )
        disturbance = builder.AddSystem(
            ExternalDisturbance(fc.disturbance, name=f"{name}/disturbance")
        )
        monitor = builder.AddNamedSystem(
            f"{name}/lumped_disturbance", LumpedDisturbanceMonitor(model)
        )
        state = plant.get_state_output_port()
        u = controller.get_control_output_port()
        # M q'' + C q' + G = u_i + tau*_i: u_i drives the actuators (B = I),
        # tau*_i enters as an applied generalized force (the plant adds both).
        builder.Connect(u, plant.get_actuation_input_port())
        builder.Connect(
            disturbance.get_tau_star_output_port(), plant.get_applied_generalized_force_input_port()
        )
        builder.Connect(state, mux.get_state_input_port(i))
        if network is not None:
            builder.Connect(state, network.get_state_input_port(i + 1))
            if network.get_trigger_input_port(i + 1) is not None:
                builder.Connect(
                    controller.get_trigger_output_port(), network.get_trigger_input_port(i + 1)
                )
                builder.Connect(
                    controller.get_samples_output_port(), network.get_samples_input_port(i + 1)
                )
            builder.Connect(network.get_received_output_port(i + 1), mux.get_received_input_port(i))
        builder.Connect(state, controller.get_state_input_port())
        builder.Connect(
            mux.get_local_differences_output_port(i),
            controller.get_local_differences_input_port(),
        )
        wiring = ObserverWiring(builder, name, model, scenario, fc, state, u, monitor)
        observer, tau_hat = kind.wire(wiring)
        builder.Connect(tau_hat, controller.get_disturbance_estimate_input_port())
        builder.Connect(state, monitor.get_state_input_port())
        builder.Connect(
            plant.get_generalized_acceleration_output_port(),
            monitor.get_acceleration_input_port(),
        )
        builder.Connect(u, monitor.get_control_input_port())

        tau = monitor.get_lumped_disturbance_output_port()
        signals = {"state": state, "u": u, "tau_hat": tau_hat, "tau": tau}
        loggers = {
            "signals": add_signal_logger(
                builder, name, [signals[key] for key in FOLLOWER_LOG], log_period
            )
        }
        if log_events and scenario.trigger.mode is not TriggerMode.CONTINUOUS:
            # Per-step log of [t_k, count, last check] (a step ends at every
            # event); none in continuous mode (no event).
            logger = LogVectorOutput(controller.get_trigger_output_port(), builder, 0.0)
            logger.set_name(f"{name}/trigger_logger")
            loggers["trigger"] = logger
        if controller.trigger_state_size:
            eta = controller.get_eta_output_port()
            # eta_i of the dynamic rule, or a StatefulTriggerLaw's state, on
            # the signals' grid.
            logger = LogVectorOutput(eta, builder, log_period)
            logger.set_name(f"{name}/eta_logger")
            loggers["eta"] = logger
        for key, port in signals.items():
            builder.ExportOutput(port, f"{name}/{key}")
        followers.append(
            FollowerParts(name, plant, observer, controller, monitor, disturbance, loggers)
        )

    diagram = builder.Build()
    diagram.set_name("drake_el")
    return BuiltDiagram(
        diagram=diagram,
        scenario=scenario,
        graph=graph,
        leader=leader,
        graph_mux=mux,
        followers=followers,
        leader_loggers=leader_loggers,
        norm_WH=lemma.norm_WH,
        k_m_lower=k_m_lower,
        network=network,
        network_logger=network_logger,
    )


def set_initial_conditions(built: BuiltDiagram, context) -> None:
    """Writes q_i(0), v_i(0) of the scenario into a diagram Context."""
    if built.team is not None:
        plant = built.team.plant
        plant_context = plant.GetMyMutableContextFromRoot(context)
        for instance, fc in zip(built.team.instances, built.scenario.followers):
            plant.SetPositions(plant_context, instance, np.array(fc.q0, dtype=float))
            plant.SetVelocities(plant_context, instance, np.array(fc.v0, dtype=float))
        return
    for part, fc in zip(built.followers, built.scenario.followers):
        plant_context = part.plant.GetMyMutableContextFromRoot(context)
        part.plant.SetPositions(plant_context, np.array(fc.q0, dtype=float))
        part.plant.SetVelocities(plant_context, np.array(fc.v0, dtype=float))
