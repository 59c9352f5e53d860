"""The ``team`` layout's systems (simulation.layout: team): the HODOs, the
controllers and the lumped-disturbance monitors of all N followers, each
kind one LeafSystem vectorized over the followers (drake_el.team_laws).

Each follower keeps its own events: its own witness function and trigger
event, its own blackout, Zeno detection and held sample (rows of the whole team's
state), as in the per-follower layout; a follower's law reads only its own
state and its local differences of eq. (7), computed from the graph's edges.
"""

import math

import numpy as np
from pydrake.systems.framework import (
    BasicVector,
    LeafSystem,
    UnrestrictedUpdateEvent,
    WitnessFunctionDirection,
)

from drake_el import arms, control_laws, laws, observer_laws
from drake_el import team_laws as tl
from drake_el.errors import ZenoError
from drake_el.keys import trigger_mode
from drake_el.scenario import ScenarioError, TriggerConfig
from drake_el.scenario_types import TriggerMode, event_keys
from drake_el.systems.controller import zeno_detection_possible
from drake_el.systems.controller_checks import checked_arguments


def _two_link_team(models) -> bool:
    return all(isinstance(m, arms.TwoLinkNominalModel) for m in models)


class TeamObserver(LeafSystem):
    """The HODOs of eq. (5) of every follower (the discrete observer, a
    zero-order hold every ``period``), one row of z per follower.

    .. pydrake_system::

        name: TeamObserver
        input_ports:
        - state
        - control
        output_ports:
        - disturbance_estimate
        - observer_state

    ``state`` is the one plant's state; ``state_index`` (N, 2n) picks
    x_i = [q_i; v_i] from it. ``control`` is [u_1; ...; u_N];
    ``disturbance_estimate`` [tau-hat_1; ...; tau-hat_N]; ``observer_state``
    the rows z_i, stacked. The updates are those of
    :class:`drake_el.systems.observer.HighOrderDisturbanceObserver`: a
    periodic unrestricted update (before the controllers' checks at the
    same instant), z_i(0) = -K v_i(0) set by an initialization event.
    """

    def __init__(self, models, gains, period: float, state_index, initial_velocities):
        super().__init__()
        self._models = list(models)
        N = len(self._models)
        n = state_index.shape[1] // 2
        self._N, self._n = N, n
        self._gains = observer_laws.checked_observer_gains(gains, n, period)
        self._m = len(self._gains)
        self._K1 = self._gains[0]
        self._index = np.asarray(state_index)
        self._two_link = _two_link_team(self._models)
        if self._two_link:
            self._k = tl.TwoLinkTeamConstants.of(self._models)
        self._period = float(period)
        if self._period <= 0:
            raise ScenarioError("observer.period: layout team needs the discrete HODO (> 0)")
        self._W = observer_laws.observer_update_matrix(self._gains, self._period)
        z0 = tl.observer_initial_state(np.asarray(initial_velocities, dtype=float), self._gains)
        width = int(self._index.max()) + 1
        self._state_input = self.DeclareVectorInputPort("state", width)
        self._control_input = self.DeclareVectorInputPort("control", N * n)
        self._z_index = self.DeclareDiscreteState(z0.reshape(-1))
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._zoh_update)
        self.DeclareForcedUnrestrictedUpdateEvent(self._zoh_update)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        deps = {self.xd_ticket(), self.input_port_ticket(self._state_input.get_index())}
        self._estimate_output = self.DeclareVectorOutputPort(
            "disturbance_estimate", N * n, self._calc_estimate, prerequisites_of_calc=deps
        )
        self._z_output = self.DeclareStateOutputPort("observer_state", self._z_index)

    @property
    def order(self) -> int:
        return self._m

    def get_state_input_port(self):
        return self._state_input

    def get_control_input_port(self):
        return self._control_input

    def get_disturbance_estimate_output_port(self):
        return self._estimate_output

    def get_observer_state_output_port(self):
        return self._z_output

    def _X(self, context) -> np.ndarray:
        return self._state_input.Eval(context)[self._index]

    def _initialize(self, context, state):
        V = self._X(context)[:, self._n :]
        z0 = tl.observer_initial_state(V, self._gains)
        state.get_mutable_discrete_state(self._z_index).set_value(z0.reshape(-1))

    def _zoh_update(self, context, state):
        """Every follower's zero-order-hold step of eq. (5) at once."""
        z = state.get_mutable_discrete_state(self._z_index).get_mutable_value()
        X = self._X(context)
        n = self._n
        Q, V = X[:, :n], X[:, n:]
        U = self._control_input.Eval(context).reshape(self._N, n)
        if self._two_link:
            A = tl.two_link_nominal_acceleration(self._k, Q, V, U)
        else:
            A = tl.nominal_acceleration(self._models, Q, V, U)
        z[:] = tl.observer_update(self._W, z.reshape(self._N, -1), V, A).reshape(-1)

    def _calc_estimate(self, context, output: BasicVector):
        Z = context.get_discrete_state(self._z_index).value().reshape(self._N, -1)
        V = self._X(context)[:, self._n :]
        output.SetFromVector(tl.observer_estimates(Z, V, self._K1).reshape(-1))


class TeamLumpedDisturbanceMonitor(LeafSystem):
    """The true lumped disturbance tau_i of eq. (3) of every follower:
    tau_i = xdot_i2 - f_i - g_i u_i (logged; fed back for observer.kind: ideal).

    .. pydrake_system::

        name: TeamLumpedDisturbanceMonitor
        input_ports:
        - state
        - acceleration
        - control
        output_ports:
        - lumped_disturbance
    """

    def __init__(self, models, state_index, acceleration_index):
        super().__init__()
        self._models = list(models)
        self._index = np.asarray(state_index)
        self._accel_index = np.asarray(acceleration_index)
        N, n = self._accel_index.shape
        self._N, self._n = N, n
        self._two_link = _two_link_team(self._models)
        if self._two_link:
            self._k = tl.TwoLinkTeamConstants.of(self._models)
        self._state_input = self.DeclareVectorInputPort("state", int(self._index.max()) + 1)
        self._acceleration_input = self.DeclareVectorInputPort(
            "acceleration", int(self._accel_index.max()) + 1
        )
        self._control_input = self.DeclareVectorInputPort("control", N * n)
        self._output = self.DeclareVectorOutputPort(
            "lumped_disturbance",
            N * n,
            self._calc,
            prerequisites_of_calc={self.all_input_ports_ticket()},
        )

    def get_state_input_port(self):
        return self._state_input

    def get_acceleration_input_port(self):
        return self._acceleration_input

    def get_control_input_port(self):
        return self._control_input

    def get_lumped_disturbance_output_port(self):
        return self._output

    def _calc(self, context, output: BasicVector):
        X = self._state_input.Eval(context)[self._index]
        qdd = self._acceleration_input.Eval(context)[self._accel_index]
        U = self._control_input.Eval(context).reshape(self._N, self._n)
        Q, V = X[:, : self._n], X[:, self._n :]
        if self._two_link:
            A = tl.two_link_nominal_acceleration(self._k, Q, V, U)
        else:
            A = tl.nominal_acceleration(self._models, Q, V, U)
        output.SetFromVector((qdd - A).reshape(-1))


class TeamController(LeafSystem):
    """The controllers (11) of every follower, one row each (the held modes:
    the base of :class:`TeamPeriodicController`, :class:`TeamWitnessController`,
    :class:`TeamDynamicController`; :class:`TeamContinuousController` holds nothing).

    .. pydrake_system::

        name: TeamController
        input_ports:
        - state
        - leader_position
        - leader_velocity
        - disturbance_estimate
        output_ports:
        - control
        - trigger
        - current_terms
        - trigger_function
        - eta

    ``state`` is the one plant's state (``state_index`` (N, 2n) picks x_i
    from it); the leader's q_0, v_0; [tau-hat_1; ...]. Outputs stacked per
    follower: ``control`` [u_1; ...], ``trigger`` [t_k, events, last check]
    per follower (3N), ``current_terms`` [terms of eq. (9) of every
    follower; s of every follower], ``trigger_function`` the rule's value
    per follower (h_i of eq. (10), w_i in dynamic mode), ``eta`` eta_i per
    follower (dynamic mode; empty otherwise). Each follower's events are its
    own, by the rules of
    :class:`drake_el.systems.controller.EventTriggeredSlidingModeController`
    (the same check, blackout, Zeno detection and initial sample, row by row).
    """

    trigger_modes: tuple[TriggerMode, ...] = ()
    has_eta = False

    def __init__(
        self,
        *,
        models,
        controller,
        trigger: TriggerConfig,
        trigger_gain: float,
        edges: tl.GraphEdges,
        state_index,
        labels,
        trigger_law=None,
        control_law=None,
        dynamic=None,
        unrestricted_update_at_every_check: bool = False,
    ):
        super().__init__()
        if not any(m is trigger.mode for m in self.trigger_modes):
            raise ScenarioError(
                f"trigger.mode: {trigger.mode} needs another team controller class "
                f"than {type(self).__name__} (see team_controller_class)"
            )
        if isinstance(trigger_law, laws.StatefulTriggerLaw):
            raise ScenarioError(
                "trigger_law: a StatefulTriggerLaw runs in simulation.layout per_follower only"
            )
        self._models = list(models)
        N = len(self._models)
        n = models[0].num_joints
        self._N, self._n = N, n
        self._labels = list(labels)
        self._edges = edges
        self._index = np.asarray(state_index)
        stateful, static_law, _, law, sizes = checked_arguments(
            controller=controller,
            trigger=trigger,
            trigger_gain=trigger_gain,
            label="team",
            trigger_law=trigger_law,
            unrestricted_update_at_every_check=unrestricted_update_at_every_check,
            fast_path=True,
            dynamic=None if dynamic is None else dynamic[0],
            control_law=control_law,
            num_joints=n,
        )
        self._law = law
        self._T, self._S = sizes
        smc = law if type(law) is control_laws.SlidingModeLaw else None
        self._smc = smc
        self._mode = trigger.mode
        self._two_joint = (
            _two_link_team(self._models) and static_law is laws.trigger_function and smc is not None
        )
        if self._two_joint:
            self._k = tl.TwoLinkTeamConstants.of(self._models)
        self._static_law = static_law
        gains = controller if smc is None else smc
        self.params = laws.TriggerParameters(
            gain=float(trigger_gain),
            kappa=float(gains.kappa),
            k1=float(gains.k1),
            k2=float(gains.k2),
            sigma=float(trigger.sigma),
            a=float(trigger.a),
            c=float(trigger.c),
        )
        if dynamic is not None:
            self._rate = np.array([d.rate for d in dynamic])
            self._theta = np.array([d.theta for d in dynamic])
            eta0 = np.array([d.eta0 for d in dynamic])
        self._dynamic = dynamic
        events = event_keys(trigger)  # a continuous trigger's: the defaults
        self._min_interval = float(events.min_interval)
        self._zeno_events = int(events.zeno_events)
        self._zeno_window = float(events.zeno_window)
        self._zeno_possible = zeno_detection_possible(trigger)
        self._check_period = float(events.period)
        self._witness_left_out_while_silent = unrestricted_update_at_every_check

        self._state_input = self.DeclareVectorInputPort("state", int(self._index.max()) + 1)
        self._leader_q_input = self.DeclareVectorInputPort("leader_position", n)
        self._leader_v_input = self.DeclareVectorInputPort("leader_velocity", n)
        self._tau_hat_input = self.DeclareVectorInputPort("disturbance_estimate", N * n)
        inputs = {
            self.input_port_ticket(p.get_index())
            for p in (
                self._state_input,
                self._leader_q_input,
                self._leader_v_input,
                self._tau_hat_input,
            )
        }
        self._held_index = self.DeclareDiscreteState(N * self._T)
        self._u_index = self.DeclareDiscreteState(N * n)
        self._trigger_index = self.DeclareDiscreteState(3 * N)
        self._recent_index = self.DeclareDiscreteState(np.full(N * self._zeno_events, -np.inf))
        if self.has_eta:
            self.DeclareContinuousState(BasicVector(eta0))
        self._control_output = self._declare_control_output(inputs)
        self._trigger_output = self.DeclareStateOutputPort("trigger", self._trigger_index)
        self._terms_output = self.DeclareVectorOutputPort(
            "current_terms", N * (self._T + self._S), self._calc_terms, prerequisites_of_calc=inputs
        )
        rule_deps = inputs | {self.xd_ticket(), self.xc_ticket(), self.time_ticket()}
        self._h_output = self.DeclareVectorOutputPort(
            "trigger_function", N, self._calc_trigger_function, prerequisites_of_calc=rule_deps
        )
        self._eta_output = self.DeclareVectorOutputPort(
            "eta",
            N if self.has_eta else 0,
            self._calc_eta,
            prerequisites_of_calc={self.xc_ticket()},
        )
        self._declare_trigger_events(rule_deps)

    # -- declarations per mode
    def _declare_control_output(self, inputs):
        if self._law.needs_current:
            port = self.DeclareVectorOutputPort(
                "control",
                self._N * self._n,
                self._calc_mixed_control,
                prerequisites_of_calc=inputs | {self.xd_ticket()},
            )
        else:
            port = self.DeclareStateOutputPort("control", self._u_index)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        return port

    def _declare_trigger_events(self, rule_deps) -> None:
        self.DeclareForcedUnrestrictedUpdateEvent(self._on_forced)
        self.DeclarePeriodicDiscreteUpdateEvent(self._check_period, 0.0, self._on_check)

    # -- port handles
    def get_state_input_port(self):
        return self._state_input

    def get_leader_position_input_port(self):
        return self._leader_q_input

    def get_leader_velocity_input_port(self):
        return self._leader_v_input

    def get_disturbance_estimate_input_port(self):
        return self._tau_hat_input

    def get_control_output_port(self):
        return self._control_output

    def get_trigger_output_port(self):
        return self._trigger_output

    def get_trigger_function_output_port(self):
        return self._h_output

    def get_eta_output_port(self):
        return self._eta_output

    @property
    def mode(self) -> str:
        return self._mode

    @property
    def control_law(self) -> control_laws.ControlLaw:
        return self._law

    @property
    def trigger_state_size(self) -> int:
        """1 per follower in dynamic mode (eta_i), else 0."""
        return 1 if self.has_eta else 0

    @property
    def num_followers(self) -> int:
        return self._N

    def discrete_state_index(self, group: str) -> int:
        """The index of a discrete-state group ("held", "u", "trigger", "recent")."""
        groups = {
            "held": self._held_index,
            "u": self._u_index,
            "trigger": self._trigger_index,
            "recent": self._recent_index,
        }
        if group not in groups:
            raise ValueError(f"group: {group!r} is not one of {', '.join(groups)}")
        return groups[group]

    # -- math on the current inputs
    def _terms(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(current terms of eq. (9), (N, T); signals s, (N, S)) of every follower."""
        N, n = self._N, self._n
        X = self._state_input.Eval(context)[self._index]
        x0 = np.concatenate(
            (self._leader_q_input.Eval(context), self._leader_v_input.Eval(context))
        )
        local = tl.edge_local_differences(self._edges, X, x0)
        tau_hat = self._tau_hat_input.Eval(context).reshape(N, n)
        Q, V = X[:, :n], X[:, n:]
        if self._two_joint and N <= tl.ROWS_BY_LIST:
            return self._terms_by_rows(X, local, tau_hat)
        if self._two_joint:
            smc = self._smc
            S = local[:, n:] + self.params.kappa * local[:, :n]  # eq. (8)
            m11, m12, m22, b1, b2 = tl.two_link_terms(self._k, Q, V)
            switch = laws.switching_term(S, smc.switching, smc.boundary_layer)
            return tl.held_terms_2(m11, m12, m22, V, S, switch, b1, b2, tau_hat), S
        current = np.empty((N, self._T))
        S = np.empty((N, self._S))
        for i, model in enumerate(self._models):
            M, bias = model.mass_and_bias(Q[i], V[i])
            info = control_laws.LocalInformation(
                Q[i], V[i], local[i, :n], local[i, n:], tau_hat[i], M, bias
            )
            current[i], S[i] = self._law.terms(info)
        return current, S

    def _terms_by_rows(self, X, local, tau_hat) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_terms` of the two-joint path for a few followers, row by
        row on Python floats (the per-follower controller's own functions:
        cheaper than NumPy's per-call overhead on a few rows, same values)."""
        kappa = self.params.kappa
        smc = self._smc
        held, signals = [], []
        for model, x, d, tau in zip(self._models, X.tolist(), local.tolist(), tau_hat.tolist()):
            q1, q2, v1, v2 = x
            a1, a2, b1, b2 = d
            s = (b1 + kappa * a1, b2 + kappa * a2)  # eq. (8)
            m11, m12, m22, c1, c2 = model.terms_2(q1, q2, v1, v2)
            switch = laws.switching_term_2(s[0], s[1], smc.switching, smc.boundary_layer)
            held.append(laws.held_terms_2((m11, m12, m22), (v1, v2), s, switch, (c1, c2), tau))
            signals.append(s)
        return np.array(held), np.array(signals)

    def _current(self, context) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_terms` through the cached ``current_terms`` port."""
        both = self._terms_output.Eval(context)
        N, T = self._N, self._T
        return both[: N * T].reshape(N, T), both[N * T :].reshape(N, self._S)

    def _calc_terms(self, context, output: BasicVector):
        current, S = self._terms(context)
        output.SetFromVector(np.concatenate((current.reshape(-1), S.reshape(-1))))

    def _static_values(self, held, current, S, t) -> np.ndarray:
        if self._two_joint:
            return tl.trigger_function(held, current, S, t, self.params)
        h = self._static_law
        return np.array([h(held[i], current[i], S[i], t, self.params) for i in range(self._N)])

    def _rule_values(self, context, held, current, S) -> np.ndarray:
        """The value each follower's rule compares with 0: h_i (eq. (10) or
        the trigger law), or w_i = theta_i h_i - eta_i in dynamic mode."""
        t = context.get_time()
        h = self._static_values(held, current, S, t)
        if not self.has_eta:
            return h
        eta = context.get_continuous_state_vector().CopyToVector()
        return self._theta * h - eta

    def _held(self, context) -> np.ndarray:
        return context.get_discrete_state(self._held_index).value().reshape(self._N, self._T)

    def _control_of(self, terms: np.ndarray) -> np.ndarray:
        """u_i from held terms, row by row (eq. (11) or the control law)."""
        p = self.params
        if self._two_joint:
            return tl.control_from_held_terms_2(terms, p.kappa, p.k1, p.k2)
        if self._smc is not None:
            return terms @ self._smc.gain_matrix(self._n).T
        return np.array([self._law.control(c, c) for c in terms]).reshape(-1, self._n)

    def _blackout_cutoff(self, t_last: np.ndarray) -> np.ndarray:
        return (
            tl.blackout_end(t_last, self._min_interval, self._check_period)
            - laws.GRID_SLACK * self._check_period
        )

    def _silent(self, t: float, trigger: np.ndarray) -> np.ndarray:
        """Per follower: the witness is silent (see WitnessController._witness_silent)."""
        if self._min_interval <= 0:
            return np.zeros(self._N, dtype=bool)
        t_end = self._blackout_cutoff(trigger[:, 0])
        return (t < t_end) | (trigger[:, 2] < t_end)

    def _sample(self, discrete, rows, current, t, count_event, t_check=None) -> None:
        """Re-samples the followers ``rows`` (an index array): their held
        terms, u_i, trigger row and, for an event, their Zeno record."""
        N = self._N
        held = discrete.get_mutable_value(self._held_index).reshape(N, self._T)
        u = discrete.get_mutable_value(self._u_index).reshape(N, self._n)
        trigger = discrete.get_mutable_value(self._trigger_index).reshape(N, 3)
        held[rows] = current[rows]
        u[rows] = self._control_of(current[rows])
        trigger[rows, 0] = t
        if count_event:
            trigger[rows, 1] += 1.0
        trigger[rows, 2] = t if t_check is None else t_check
        if count_event and self._zeno_possible:
            recent = discrete.get_mutable_value(self._recent_index).reshape(N, self._zeno_events)
            span = t - recent[rows, 1]
            recent[rows, :-1] = recent[rows, 1:]
            recent[rows, -1] = t
            late = np.flatnonzero(span < self._zeno_window)
            if late.size:
                k = late[0]
                i = int(np.atleast_1d(rows)[k])
                raise ZenoError(self._labels[i], t, self._zeno_events, float(span[k]))

    # -- callbacks
    def _initialize(self, context, discrete_state):
        current, _ = self._terms(context)
        rows = np.arange(self._N)
        self._sample(discrete_state, rows, current, context.get_time(), False, t_check=-np.inf)

    def _on_forced(self, context, state):
        current, _ = self._terms(context)
        rows = np.arange(self._N)
        self._sample(state.get_mutable_discrete_state(), rows, current, context.get_time(), True)

    def _on_check(self, context, discrete_state):
        """Every trigger.period, each follower's check
        (EventTriggeredSlidingModeController._on_check, row by row)."""
        t = context.get_time()
        N = self._N
        trigger = discrete_state.get_mutable_value(self._trigger_index).reshape(N, 3)
        t_last, t_check = trigger[:, 0].copy(), trigger[:, 2]
        first = (t_check == -math.inf) & (t - t_last <= laws.GRID_SLACK * self._check_period)
        eligible = ~first & (t > t_last)
        if self._min_interval > 0:
            eligible &= ~(t < self._blackout_cutoff(t_last))
        fire = np.zeros(N, dtype=bool)
        current = None
        if eligible.any() or first.any():
            current, S = self._terms(context)
            if eligible.any():
                held = discrete_state.get_mutable_value(self._held_index).reshape(N, self._T)
                values = self._rule_values(context, held, current, S)
                fire = eligible & (values >= 0)
        if first.any():
            self._sample(discrete_state, np.flatnonzero(first), current, t, False)
        if fire.any():
            self._sample(discrete_state, np.flatnonzero(fire), current, t, True)
        trigger[:, 2] = t  # the check ran, for every follower

    def _calc_mixed_control(self, context, output: BasicVector):
        held = self._held(context)
        current, _ = self._current(context)
        u = [self._law.control(held[i], current[i]) for i in range(self._N)]
        output.SetFromVector(np.concatenate(u))

    def _calc_trigger_function(self, context, output: BasicVector):
        current, S = self._current(context)
        output.SetFromVector(self._rule_values(context, self._held(context), current, S))

    def _calc_eta(self, context, output: BasicVector):
        if self.has_eta:
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector())


class TeamPeriodicController(TeamController):
    """The whole team's controllers, each follower checked every trigger.period.

    .. pydrake_system::

        name: TeamPeriodicController
        input_ports:
        - state
        - leader_position
        - leader_velocity
        - disturbance_estimate
        output_ports:
        - control
        - trigger
        - current_terms
        - trigger_function
        - eta
    """

    trigger_modes = (TriggerMode.PERIODIC,)


class TeamContinuousController(TeamController):
    """The whole team's controllers on the current values (trigger.mode: continuous).

    .. pydrake_system::

        name: TeamContinuousController
        input_ports:
        - state
        - leader_position
        - leader_velocity
        - disturbance_estimate
        output_ports:
        - control
        - trigger
        - current_terms
        - trigger_function
        - eta
    """

    trigger_modes = (TriggerMode.CONTINUOUS,)

    def _declare_control_output(self, inputs):
        return self.DeclareVectorOutputPort(
            "control",
            self._N * self._n,
            self._calc_continuous_control,
            prerequisites_of_calc=inputs,
        )

    def _declare_trigger_events(self, rule_deps) -> None:
        pass

    def _calc_continuous_control(self, context, output: BasicVector):
        current, _ = self._current(context)
        if self._smc is not None:
            output.SetFromVector((current @ self._smc.gain_matrix(self._n).T).reshape(-1))
        else:
            output.SetFromVector(self._control_of(current).reshape(-1))


class TeamWitnessController(TeamController):
    """The whole team's controllers with one witness function h_i per follower
    (trigger.mode: witness), each with its own event, and the periodic check.

    .. pydrake_system::

        name: TeamWitnessController
        input_ports:
        - state
        - leader_position
        - leader_velocity
        - disturbance_estimate
        output_ports:
        - control
        - trigger
        - current_terms
        - trigger_function
        - eta
        - witness_values
    """

    trigger_modes = (TriggerMode.WITNESS,)

    def _declare_trigger_events(self, rule_deps) -> None:
        # Every follower's witness value at once, cached: the N witnesses
        # read it at the same context (ends of steps, isolation searches).
        self._witness_output = self.DeclareVectorOutputPort(
            "witness_values", self._N, self._calc_witness_values, prerequisites_of_calc=rule_deps
        )
        # For the row guards: whom each follower hears (and itself), and
        # the plant state's indices of each follower's x_i.
        self._heard = [
            sorted({j for j in self._edges.terms[i].tolist() if j < self._N} | {i})
            for i in range(self._N)
        ]
        self._rows_index = [np.asarray(r) for r in self._index]
        self._witnesses = [
            self.MakeWitnessFunction(
                f"{label}/h_i",
                WitnessFunctionDirection.kNegativeThenNonNegative,
                self._guard_of(i),
                UnrestrictedUpdateEvent(self._on_witness_of(i)),
            )
            for i, label in enumerate(self._labels)
        ]
        super()._declare_trigger_events(rule_deps)

    def _guard_of(self, i: int):
        if self._N <= tl.ROWS_BY_LIST and self._two_joint:
            return lambda context: self._row_guard(context, i)
        port = self._witness_output

        def guard(context) -> float:
            return float(port.Eval(context)[i])

        return guard

    def _row_guard(self, context, i: int) -> float:
        """Follower i's witness value alone, on floats (few followers): an
        isolation search evaluates only the witnesses that triggered, so the
        team's vector would compute the other rows for nothing. The values
        of :meth:`_calc_witness_values` (the same functions, row i)."""
        t = context.get_time()
        trigger = context.get_discrete_state(self._trigger_index).value()
        t_last, _, t_check = trigger[3 * i : 3 * i + 3].tolist()
        if self._min_interval > 0:
            period = self._check_period
            t_end = laws.blackout_end(t_last, self._min_interval, period) - laws.GRID_SLACK * period
            if t < t_end or t_check < t_end:
                return -laws.decay_term(t, self.params) - 1e-12
        x = self._state_input.Eval(context)
        index = self._rows_index
        x0 = [
            *self._leader_q_input.Eval(context).tolist(),
            *self._leader_v_input.Eval(context).tolist(),
        ]
        heard = {j: x[index[j]].tolist() for j in self._heard[i]}
        a1, a2, b1, b2 = tl.edge_local_difference_row(self._edges, i, heard, x0)
        q1, q2, v1, v2 = heard[i] if i in heard else x[index[i]].tolist()
        kappa = self.params.kappa
        s = (b1 + kappa * a1, b2 + kappa * a2)  # eq. (8)
        m11, m12, m22, c1, c2 = self._models[i].terms_2(q1, q2, v1, v2)
        smc = self._smc
        switch = laws.switching_term_2(s[0], s[1], smc.switching, smc.boundary_layer)
        tau = self._tau_hat_input.Eval(context)[2 * i : 2 * i + 2].tolist()
        current = laws.held_terms_2((m11, m12, m22), (v1, v2), s, switch, (c1, c2), tau)
        held = context.get_discrete_state(self._held_index).value()[10 * i : 10 * i + 10]
        h = laws.trigger_function_2(held.tolist(), current, s, t, self.params)
        if not self.has_eta:
            return h
        eta = context.get_continuous_state_vector().GetAtIndex(i)
        return float(self._theta[i] * h - eta)

    def _on_witness_of(self, i: int):
        rows = np.array([i])

        def on_witness(context, event, state):
            current, _ = self._current(context)
            self._sample(
                state.get_mutable_discrete_state(), rows, current, context.get_time(), True
            )

        return on_witness

    def _calc_witness_values(self, context, output: BasicVector):
        """The rule's values, with WitnessController's floor for the silent followers."""
        t = context.get_time()
        trigger = context.get_discrete_state(self._trigger_index).value().reshape(self._N, 3)
        silent = self._silent(t, trigger)
        if silent.all():
            values = np.full(self._N, -laws.decay_term(t, self.params) - 1e-12)
        else:
            current, S = self._current(context)
            values = self._rule_values(context, self._held(context), current, S)
            values[silent] = -laws.decay_term(t, self.params) - 1e-12
        output.SetFromVector(values)

    def DoGetWitnessFunctions(self, context):  # noqa: N802 (Drake's name)
        """Every follower's witness; with the promise, not the silent ones
        (WitnessController.DoGetWitnessFunctions, follower by follower)."""
        if not (self._witness_left_out_while_silent and self._min_interval > 0):
            return self._witnesses
        trigger = context.get_discrete_state(self._trigger_index).value().reshape(self._N, 3)
        silent = self._silent(context.get_time(), trigger)
        return [w for w, quiet in zip(self._witnesses, silent) if not quiet]


class TeamDynamicController(TeamWitnessController):
    """The whole team's controllers under Girard's dynamic rule (trigger.mode:
    dynamic): eta_i per follower, continuous state, and each follower's
    witness w_i = theta_i h_i - eta_i.

    .. pydrake_system::

        name: TeamDynamicController
        input_ports:
        - state
        - leader_position
        - leader_velocity
        - disturbance_estimate
        output_ports:
        - control
        - trigger
        - current_terms
        - trigger_function
        - eta
        - witness_values
    """

    trigger_modes = (TriggerMode.DYNAMIC,)
    has_eta = True

    def DoCalcTimeDerivatives(self, context, derivatives):  # noqa: N802 (Drake's name)
        """d/dt eta_i = -lambda_i eta_i - h_i (laws.dynamic_trigger_rate, row by row)."""
        held = self._held(context)
        current, S = self._terms(context)
        h = self._static_values(held, current, S, context.get_time())
        eta = context.get_continuous_state_vector().CopyToVector()
        derivatives.get_mutable_vector().SetFromVector(-self._rate * eta - h)


def team_controller_class(mode: TriggerMode) -> type[TeamController]:
    """The controller class of a team for a trigger mode (a TriggerMode, or the
    name of one)."""
    classes = {
        TriggerMode.PERIODIC: TeamPeriodicController,
        TriggerMode.WITNESS: TeamWitnessController,
        TriggerMode.CONTINUOUS: TeamContinuousController,
        TriggerMode.DYNAMIC: TeamDynamicController,
    }
    return classes[trigger_mode(mode)]
