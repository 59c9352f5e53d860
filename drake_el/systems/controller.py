"""The event-triggered distributed sliding-mode controller, eqs. (8)-(11)."""

import math

import numpy as np
from pydrake.systems.framework import (
    BasicVector,
    LeafSystem,
    UnrestrictedUpdateEvent,
    WitnessFunctionDirection,
)

from drake_el import arms, control_laws, laws
from drake_el.errors import ZenoError
from drake_el.keys import is_trigger, trigger_mode
from drake_el.scenario import (
    ControllerConfig,
    ScenarioError,
    TriggerConfig,
)
from drake_el.scenario_types import TriggerMode, event_keys
from drake_el.systems.arguments import checked_model, shown
from drake_el.systems.controller_checks import checked_arguments, checked_settings


def zeno_detection_possible(trigger: TriggerConfig) -> bool:
    """Whether ``trigger.zeno_events`` events of one follower can fall within
    ``trigger.zeno_window`` seconds in a simulation: no event comes sooner
    than ``min_interval`` after the last one, and in periodic mode none
    sooner than ``period`` (events come only at checks). When they cannot,
    the controller keeps no record of recent events (a cost per event saved).
    A forced update ignores the blackout: forced events are checked only
    where simulated ones could pile up."""
    if trigger.mode is TriggerMode.CONTINUOUS:
        return False  # no events
    spacing = float(trigger.min_interval)
    if trigger.mode is TriggerMode.PERIODIC:
        spacing = max(spacing, float(trigger.period))
    # The blackout ends up to 1e-9 periods early (see blackout_end): margin.
    return (int(trigger.zeno_events) - 1) * spacing * (1.0 - 1e-6) < float(trigger.zeno_window)


class EventTriggeredSlidingModeController(LeafSystem):
    """Controller (11) of one follower, re-sampled when h_i of eq. (10) reaches 0
    (or any control law and trigger law: see ``control_law``).

    .. pydrake_system::

        name: EventTriggeredSlidingModeController
        input_ports:
        - state
        - local_differences
        - disturbance_estimate
        output_ports:
        - control
        - trigger
        - current_terms
        - trigger_function
        - eta

    Inputs: x_i = [q_i; v_i]; [x_i1r; x_i2r] of eq. (7); tau-hat_i.
    ``control`` is u_i; ``trigger`` is [t_k, number of events, time of the
    last periodic check (-inf until the first check after initialization)];
    ``current_terms`` is [the terms of eq. (9) now;
    s_i] (a control law's terms and signal s); ``trigger_function`` is
    the value the rule compares with 0: h_i(t) of eq. (10), or a stateful
    law's event value (w_i in dynamic mode). The last two are for logging
    and tests: the check and the witness compute the terms themselves.
    ``eta`` is eta_i, the dynamic rule's continuous state, in dynamic mode
    (size 1), and empty (size 0) in the other modes.
    ``label`` (the follower's name) appears in error messages.
    ``unrestricted_update_at_every_check``: True promises that the diagram
    applies an unrestricted update at every check time (see
    :meth:`DoGetWitnessFunctions`); it only saves work.

    ``trigger_law`` replaces eq. (10): any function with the signature of
    :func:`drake_el.laws.trigger_function`, ``h(held, current, s, t,
    params) -> float`` (held and current terms of eq. (9) ordered as
    ``laws.HELD_TERMS``, s_i, the time, and :class:`laws.TriggerParameters`).
    An event comes where it reaches 0 (from below, for the witness; never
    at t_k itself); the blackout, the checks and Zeno detection work as for
    eq. (10). Its arrays are read-only. An exception, or a value that is
    not a finite number, stops the run with
    :class:`drake_el.errors.TriggerLawError`. It must be a pure function of
    its arguments: one law serves every follower, and witness isolation
    calls it at times out of order, so a law cannot keep state of its own;
    a law with a state is a :class:`drake_el.laws.StatefulTriggerLaw`
    (witness or periodic mode): its state is continuous state of this
    system (the ``eta`` output), its ``derivative`` integrated by the
    simulator and its ``event`` the trigger function.

    ``control_law`` (a :class:`drake_el.control_laws.ControlLaw`) replaces
    eq. (11): its ``terms`` are sampled at events and held in ``held``,
    u_i = ``control(held, held)`` is held in ``u`` (or, for a law with
    ``needs_current``, ``control(held, current)`` is the ``control`` output);
    the trigger law (default: the control law's ``trigger_law()``, eq. (10)
    for the letter's law) compares the held terms with the current ones.
    None is the law ``controller.law`` names (default: the letter's).

    Discrete state (zero-order hold), four groups:
      ``held``   the terms of eq. (9) sampled at t_k (see laws.HELD_TERMS);
      ``u``      u_i(t_k) of eq. (11);
      ``trigger`` [t_k, events so far (the sample at t = 0 is not counted),
                 time of the last periodic check (-inf before the first
                 one since initialization)];
      ``recent`` the last ``zeno_events`` event times (Zeno detection;
                 written only where it can fire, see
                 :func:`zeno_detection_possible`).

    This class holds what every mode shares (the terms, the held sample,
    the check, the blackout, Zeno detection); each trigger mode has a class
    of its own, which :func:`controller_class` picks and
    :func:`make_controller` builds: :class:`WitnessController`,
    :class:`PeriodicController`, :class:`ContinuousController`,
    :class:`DynamicController`, and for a StatefulTriggerLaw
    :class:`StatefulWitnessController` and
    :class:`StatefulPeriodicController`. Only the witness classes override
    DoGetWitnessFunctions and only the classes with a trigger state
    DoCalcTimeDerivatives: pybind11 decides per type whether Drake's C++
    calls into Python (Drake asks for the active witnesses after every
    unrestricted update, for the derivatives at every integrator stage).
    Building a class in a mode it does not serve is refused.

    Trigger modes (``trigger.mode``):
      ``witness``    h_i is a witness function (negative then non-negative);
                     its UnrestrictedUpdateEvent re-samples (the letter). A
                     jump of h_i to >= 0 that no witness can see (the end of
                     the blackout, a zero-order-hold update of tau-hat) is
                     taken by a periodic check every ``trigger.period``;
      ``periodic``   h_i is checked every ``trigger.period`` only;
      ``continuous`` nothing is held: u_i uses the current values;
      ``dynamic``    the witness mode with the dynamic rule (Girard, IEEE
                     TAC 2015) as its guard: one continuous state eta_i,
                     d/dt eta_i = -lambda_i eta_i - h_i(t) (the static
                     rule's slack r_i = -h_i), eta_i(0) = eta0_i, and an
                     event where w_i = theta_i h_i - eta_i reaches 0 (from
                     below, for the witness; w_i >= 0 at a periodic check).
                     eta_i >= 0 makes w_i >= 0 imply h_i >= 0: no event
                     sooner than the static rule's from the same state.
                     eta_i is not reset at events (it keeps integrating).
                     The rule is the StatefulTriggerLaw
                     :func:`drake_el.laws.dynamic_trigger_law`.
    The initial sample (at initialization, t_0) is taken again by the first
    check after it when that check comes at t_0 (t_0 on the check grid, as
    t = 0 is), after the observers' updates due then, so that it holds the
    estimate those updates give, as an event would; that is not an event.
    No event comes sooner than ``trigger.min_interval`` after the last one:
    the blackout lasts until the first check time at or after
    t_k + min_interval (see :meth:`blackout_end`).
    An event that would make ``zeno_events`` events fall within
    ``zeno_window`` seconds raises :class:`drake_el.errors.ZenoError`.
    """

    def __init__(
        self,
        *,
        model,
        controller: ControllerConfig,
        trigger: TriggerConfig,
        trigger_gain: float,
        label: str = "controller",
        trigger_law: laws.TriggerLaw | None = None,
        unrestricted_update_at_every_check: bool = False,
        fast_path: bool = True,
        dynamic: laws.DynamicTriggerParameters | None = None,
        control_law: control_laws.ControlLaw | None = None,
    ):
        """Builds the controller of one follower; every argument by keyword.

        Args:
            model: The follower's nominal model (drake_el.arms.nominal_model),
                giving M-hat_i and C-hat_i v + G-hat_i.
            controller: Gains and switching of eq. (11) (checked briefly:
                types, finite numbers; a scenario validates its ranges).
            trigger: The trigger of eq. (10), a dataclass of its mode
                (:func:`drake_el.scenario.trigger_config`; checked briefly).
            trigger_gain: ||WH|| / k_m-lower of eq. (10), finite and > 0.
            label: The follower's name in error messages.
            trigger_law: A function replacing eq. (10) (see the class
                docstring), or None for the letter's.
            unrestricted_update_at_every_check: True promises that the
                diagram applies an unrestricted update at every check time.
            fast_path: True (the default) computes eqs. (8)-(11) on Python
                floats (laws.held_terms_2 and the other two-joint variants)
                for the closed-form two-joint model and eq. (10); False
                keeps the generic NumPy functions (any n; for comparison).
            dynamic: This follower's lambda_i, theta_i, eta0_i in dynamic
                mode (:func:`drake_el.scenario.dynamic_parameters`); None
                takes them from ``trigger`` when it gives one value of each.
            control_law: A control law replacing eq. (11) (see the class
                docstring), or None for the one ``controller.law`` names.

        Raises:
            ValueError: An argument is refused (a ScenarioError, itself a
                ValueError, for the configurations, the label, the promise
                and the trigger law).
        """
        super().__init__()
        self._check_class(trigger, trigger_law)
        n = checked_model(model).num_joints
        stateful, static_law, dynamic, law, sizes = checked_arguments(
            controller=controller,
            trigger=trigger,
            trigger_gain=trigger_gain,
            label=label,
            trigger_law=trigger_law,
            unrestricted_update_at_every_check=unrestricted_update_at_every_check,
            fast_path=fast_path,
            dynamic=dynamic,
            control_law=control_law,
            num_joints=n,
        )
        self._n = n
        self._law = law
        self._dynamic = dynamic
        # The letter's law (exactly; not a subclass): its gains, eq. (11) as
        # one matrix, and the two-joint path.
        smc = law if type(law) is control_laws.SlidingModeLaw else None
        self._terms_size, self._signal_size = sizes
        self._model = model
        self._mode = trigger.mode
        if smc is not None:
            self._switching = smc.switching
            self._boundary_layer = smc.boundary_layer
        events = event_keys(trigger)  # a continuous trigger's: the defaults
        self._min_interval = float(events.min_interval)
        self._zeno_events = int(events.zeno_events)
        self._zeno_window = float(events.zeno_window)
        self._label = label
        # See WitnessController.DoGetWitnessFunctions.
        # (No effect without a witness, or with min_interval 0: never silent.)
        self._witness_left_out_while_silent = unrestricted_update_at_every_check
        self._zeno_possible = zeno_detection_possible(trigger)
        # The two-joint path on Python floats (same values as the generic
        # NumPy one to rounding; tests/test_speed_equivalence.py): the
        # letter's law and eq. (10), alone or under the dynamic rule.
        self._two_joint = (
            fast_path
            and isinstance(model, arms.TwoLinkNominalModel)
            and static_law is laws.trigger_function
            and stateful is None
            and smc is not None
        )
        # The trigger law on the terms _terms gives (lists on the two-joint
        # path), and the stateful law built on it (the dynamic rule) or given.
        self._trigger_law = laws.trigger_function_2 if self._two_joint else static_law
        if dynamic is not None:
            stateful = laws.dynamic_trigger_law(dynamic, self._trigger_law)
        self._stateful = stateful
        # Eq. (11) as one matrix applied to the held terms (the letter's law).
        self._control_gain = None if smc is None else smc.gain_matrix(n)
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

        self._state_input = self.DeclareVectorInputPort("state", 2 * n)
        self._local_input = self.DeclareVectorInputPort("local_differences", 2 * n)
        self._tau_hat_input = self.DeclareVectorInputPort("disturbance_estimate", n)
        inputs = {
            self.input_port_ticket(p.get_index())
            for p in (self._state_input, self._local_input, self._tau_hat_input)
        }

        self._held_index = self.DeclareDiscreteState(self._terms_size)
        self._u_index = self.DeclareDiscreteState(n)
        self._trigger_index = self.DeclareDiscreteState(3)
        self._recent_index = self.DeclareDiscreteState(np.full(self._zeno_events, -np.inf))
        if self._stateful is not None:
            # The trigger law's state (eta_i in dynamic mode): continuous
            # state, integrated by the simulator; its default value is the
            # law's initial value (eta0_i).
            self.DeclareContinuousState(BasicVector(self._stateful.initial))

        self._control_output = self._declare_control_output(inputs)
        self._trigger_output = self.DeclareStateOutputPort("trigger", self._trigger_index)
        # [terms of eq. (9) now; s_i now]: an output port, so that Drake caches
        # it for the trigger function output and the sample.
        self._terms_output = self.DeclareVectorOutputPort(
            "current_terms",
            self._terms_size + self._signal_size,
            self._calc_terms,
            prerequisites_of_calc=inputs,
        )
        self._h_output = self.DeclareVectorOutputPort(
            "trigger_function",
            1,
            self._calc_trigger_function,
            prerequisites_of_calc=inputs | {self.xd_ticket(), self.xc_ticket(), self.time_ticket()},
        )

        self._eta_output = self.DeclareVectorOutputPort(
            "eta",
            self.trigger_state_size,
            self._calc_eta,
            prerequisites_of_calc={self.xc_ticket()},
        )
        self._check_period = float(events.period)
        self._declare_trigger_events()

    # -- what each mode's class declares
    # The trigger modes the class serves, and whether it takes a
    # StatefulTriggerLaw (None: it builds its own, the dynamic rule).
    trigger_modes: tuple[TriggerMode, ...] = ()
    stateful_trigger_law: bool | None = False

    def _check_class(self, trigger, trigger_law) -> None:
        """Refuses a mode this class does not serve (its overrides would be
        wrong: a witness never declared, a state never integrated)."""
        if not is_trigger(trigger):
            return  # refused by the trigger's check
        mode = trigger.mode
        stateful = isinstance(trigger_law, laws.StatefulTriggerLaw)
        if any(m is mode for m in type(self).trigger_modes) and (
            self.stateful_trigger_law is None or stateful == self.stateful_trigger_law
        ):
            return
        want = controller_class(mode, trigger_law)
        kind = " with a StatefulTriggerLaw" if stateful else ""
        raise ScenarioError(
            f"trigger.mode: {mode}{kind} needs {want.__name__} (or a subclass of it), not "
            f"{type(self).__name__}: see drake_el.systems.controller.controller_class"
        )

    def _declare_control_output(self, inputs):
        """The ``control`` output: u_i held (or control(held, current))."""
        if self._law.needs_current:
            port = self.DeclareVectorOutputPort(
                "control",
                self._n,
                self._calc_mixed_control,
                prerequisites_of_calc=inputs | {self.xd_ticket()},
            )
        else:
            port = self.DeclareStateOutputPort("control", self._u_index)
        # A discrete update: Drake runs it after the unrestricted ones,
        # among them the observer's initialization (tau-hat(0) = 0), so
        # the initial sample holds the estimate that initialization sets
        # (until the check at t_0 takes it again, see _on_check).
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        return port

    def _declare_trigger_events(self) -> None:
        """The forced re-sample and the periodic check (the held modes)."""
        # A forced unrestricted update re-samples now, as an event does
        # (CalcForcedUnrestrictedUpdate runs it without a simulator).
        self.DeclareForcedUnrestrictedUpdateEvent(self._on_forced)
        # Periodic mode: the only check. Witness mode: h_i can also become
        # non-negative by a jump no witness sees at the start of a step
        # (the end of the blackout, a zero-order-hold update of tau-hat);
        # the same check every trigger.period takes those events.
        # Offset 0, as the observer's zero-order hold: Drake puts both on
        # the grid k * period, so checks and observer updates with equal
        # periods fall on bit-identical times (with offset = period,
        # 0.001 + (k - 1) * 0.001 != k * 0.001 for 31 % of k: two steps
        # a few 1e-19 s apart, where one was due).
        self.DeclarePeriodicDiscreteUpdateEvent(self._check_period, 0.0, self._on_check)

    # -- port handles
    def get_state_input_port(self):
        return self._state_input

    def get_local_differences_input_port(self):
        return self._local_input

    def get_disturbance_estimate_input_port(self):
        return self._tau_hat_input

    def get_control_output_port(self):
        return self._control_output

    def get_trigger_output_port(self):
        return self._trigger_output

    def get_trigger_function_output_port(self):
        return self._h_output

    def get_eta_output_port(self):
        """eta_i (dynamic mode; empty in the others)."""
        return self._eta_output

    @property
    def dynamic(self) -> laws.DynamicTriggerParameters | None:
        """lambda_i, theta_i, eta0_i in dynamic mode, else None."""
        return self._dynamic

    @property
    def mode(self) -> str:
        return self._mode

    @property
    def control_law(self) -> control_laws.ControlLaw:
        """The control law (checked: a user's law is wrapped)."""
        return self._law

    @property
    def trigger_state_size(self) -> int:
        """The size of the trigger's continuous state (the ``eta`` output):
        1 in dynamic mode (eta_i), a StatefulTriggerLaw's ``size``, else 0."""
        return 0 if self._stateful is None else self._stateful.size

    def discrete_state_index(self, group: str) -> int:
        """The index of a discrete-state group: "held", "u", "trigger" or
        "recent" (see the class docstring)."""
        groups = {
            "held": self._held_index,
            "u": self._u_index,
            "trigger": self._trigger_index,
            "recent": self._recent_index,
        }
        if group not in groups:
            raise ValueError(f"group: {shown(group)} is not one of {', '.join(groups)}")
        return groups[group]

    # -- math on the current inputs
    def _current(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(current terms of eq. (9), s_i), through the cached output port."""
        both = self._terms_output.Eval(context)
        return both[: self._terms_size], both[self._terms_size :]

    def _calc_terms(self, context, output: BasicVector):
        current, s = self._terms(context)
        if self._two_joint:
            output.SetFromVector(np.array((*current, *s)))
            return
        output.SetFromVector(np.concatenate((current, s)))

    def _terms(self, context):
        """(current terms of eq. (9), s_i) computed from the inputs (no
        cache): lists of floats on the two-joint path, else arrays."""
        if self._two_joint:
            return self._terms_now_2(context)
        return self._terms_now(context)

    def _terms_now_2(self, context) -> tuple[list[float], tuple[float, float]]:
        """:meth:`_terms_now` for two joints, on Python floats: the ten
        terms of eq. (9) and (s_1, s_2)."""
        q1, q2, v1, v2 = self._state_input.Eval(context).tolist()
        a1, a2, b1, b2 = self._local_input.Eval(context).tolist()
        kappa = self.params.kappa
        s = (b1 + kappa * a1, b2 + kappa * a2)  # eq. (8), as laws.sliding_surface
        m11, m12, m22, c1, c2 = self._model.terms_2(q1, q2, v1, v2)
        switch = laws.switching_term_2(s[0], s[1], self._switching, self._boundary_layer)
        tau_hat = self._tau_hat_input.Eval(context).tolist()
        return laws.held_terms_2((m11, m12, m22), (v1, v2), s, switch, (c1, c2), tau_hat), s

    def _terms_now(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(current terms of eq. (9), s_i) computed from the inputs (no cache)."""
        n = self._n
        x = self._state_input.Eval(context)
        local = self._local_input.Eval(context)
        tau_hat = self._tau_hat_input.Eval(context)
        q, v = x[:n], x[n:]
        M, bias = self._model.mass_and_bias(q, v)
        info = control_laws.LocalInformation(q, v, local[:n], local[n:], tau_hat, M, bias)
        return self._law.terms(info)

    def blackout_end(self, t_last: float) -> float:
        """:func:`drake_el.laws.blackout_end` with this controller's
        min_interval and check period: no event comes before it. The witness
        is silent until then, so an event due at the blackout's end is taken
        by the periodic check, on its grid, without a witness isolation
        search."""
        return laws.blackout_end(t_last, self._min_interval, self._check_period)

    def _blackout_cutoff(self, t_last: float) -> float:
        """blackout_end(t_last), less a tolerance of laws.GRID_SLACK periods for the
        rounding of check times."""
        return self.blackout_end(t_last) - laws.GRID_SLACK * self._check_period

    def _in_blackout(self, t: float, t_last: float) -> bool:
        """For the periodic check: t < blackout_end(t_last)."""
        if self._min_interval <= 0:
            return False
        return t < self._blackout_cutoff(t_last)

    def _rule_value(self, context, held: np.ndarray) -> tuple[float, object]:
        """(the value the trigger rule compares with 0, the current terms),
        computed from the inputs and the ``held`` terms: h_i of eq. (10) (or
        the trigger law), or a stateful law's event value (w_i = theta_i h_i
        - eta_i in dynamic mode). The one evaluation of the rule: the check,
        the witness and the ``trigger_function`` output call it.

        Computes the terms directly rather than through the cached output
        port: the check and the witness run where the state has moved (the
        ends of steps, inside isolation searches), so the cache would almost
        never be warm and would cost two Python callbacks more."""
        current, s = self._terms(context)
        if self._two_joint:
            held = held.tolist()
        t = context.get_time()
        if self._stateful is None:
            return self._trigger_law(held, current, s, t, self.params), current
        x = context.get_continuous_state_vector().CopyToVector()
        return self._stateful.event(held, current, s, t, self.params, x), current

    def _sample(
        self,
        context,
        discrete,
        count_event: bool,
        current=None,
        t_check=None,
        t=None,
        trigger=None,
        held=None,
    ) -> None:
        """Re-samples eq. (9)'s terms and u_i (eq. (11)) into ``discrete``
        (the DiscreteValues being updated, which Drake fills with the
        context's values before an update: it is written in place, through
        its arrays). ``current`` (the terms now: an array, or the ten floats
        of the two-joint path), ``t`` (the time) and the ``trigger`` and
        ``held`` arrays of ``discrete`` if the caller has them; ``t_check``,
        the time of the last periodic check to record (default: now)."""
        if t is None:
            t = context.get_time()
        if current is None:
            current, _ = self._current(context)
        if held is None:
            held = discrete.get_mutable_value(self._held_index)
        if trigger is None:
            trigger = discrete.get_mutable_value(self._trigger_index)
        held[:] = current
        u = discrete.get_mutable_value(self._u_index)
        if isinstance(current, list):  # the two-joint path
            p = self.params
            u[:] = laws.control_from_held_terms_2(current, p.kappa, p.k1, p.k2)
        elif self._control_gain is not None:  # the letter's law
            u[:] = self._control_gain @ current
        else:
            u[:] = self._law.control(current, current)
        count = float(trigger[1]) + (1.0 if count_event else 0.0)
        trigger[:] = (t, count, t if t_check is None else t_check)
        if count_event and self._zeno_possible:
            recent = discrete.get_mutable_value(self._recent_index)
            span = t - float(recent[1])
            recent[:-1] = recent[1:]  # in place: np.append would allocate twice
            recent[-1] = t
            if span < self._zeno_window:
                raise ZenoError(self._label, t, self._zeno_events, span)

    # -- callbacks (an update returns None, which Drake takes as succeeded:
    # returning EventStatus.Succeeded() would cost a pybind11 call)
    def _initialize(self, context, discrete_state):
        # No check since this sample yet (-inf): the first check, if it comes
        # at this instant, takes the sample again (see _on_check).
        self._sample(context, discrete_state, count_event=False, t_check=-np.inf)

    def _internal_state(self, context) -> np.ndarray:
        return context.get_continuous_state_vector().CopyToVector()

    def _calc_eta(self, context, output: BasicVector):
        if self._stateful is not None:
            output.SetFromVector(self._internal_state(context))

    def _calc_trigger_state_derivative(self, context, derivatives):
        """The stateful law's derivative (d/dt eta_i = -lambda_i eta_i - h_i
        in dynamic mode): for DoCalcTimeDerivatives, in the classes that
        have a trigger state only."""
        held = context.get_discrete_state(self._held_index).value()
        current, s = self._terms(context)
        if self._two_joint:
            held = held.tolist()
        x = self._internal_state(context)
        dx = self._stateful.derivative(held, current, s, context.get_time(), self.params, x)
        derivatives.get_mutable_vector().SetFromVector(dx)

    def _on_forced(self, context, state):
        self._sample(context, state.get_mutable_discrete_state(), count_event=True)

    def _on_check(self, context, discrete_state):
        """Every trigger.period: an event when h_i >= 0 outside the blackout.

        Computes h_i directly rather than through the cached output ports:
        at a check the cache is almost never warm (the witness is silent in
        the blackout), and each port evaluation is a Python callback more.
        Reads and writes ``discrete_state`` in place (Drake fills it with the
        context's values first): one call for each group it touches."""
        t = context.get_time()
        trigger = discrete_state.get_mutable_value(self._trigger_index)
        t_last, _, t_check = trigger.tolist()
        if t_check == -math.inf and t - t_last <= laws.GRID_SLACK * self._check_period:
            # The first check since initialization, at the initial sample's
            # instant (t = 0 is on the grid; a start time may differ from
            # Drake's k * period by a rounding): the observer's update due now
            # came after that sample, as the initialization events come
            # before the timed ones. Take the initial sample again, with the
            # estimate that update gives, as an event would: not an event.
            self._sample(context, discrete_state, False, t=t, trigger=trigger)
            return
        # Never at t_k itself: a re-sample there would repeat the sample
        # (eq. (10) is negative there; a user's law need not be).
        if t > t_last and not self._in_blackout(t, t_last):
            held = discrete_state.get_mutable_value(self._held_index)
            h, current = self._rule_value(context, held)
            if h >= 0:
                self._sample(
                    context, discrete_state, True, current, t=t, trigger=trigger, held=held
                )
                return
        # The check ran (see _witness_silent).
        trigger[2] = t

    def _calc_mixed_control(self, context, output: BasicVector):
        """u_i = control(held, current), for a law with ``needs_current``."""
        held = context.get_discrete_state(self._held_index).value()
        output.SetFromVector(self._law.control(held, self._current(context)[0]))

    def _calc_trigger_function(self, context, output: BasicVector):
        """The value the rule compares with 0 (see :meth:`_rule_value`)."""
        held = context.get_discrete_state(self._held_index).value()
        output.SetFromVector([self._rule_value(context, held)[0]])


class PeriodicController(EventTriggeredSlidingModeController):
    """Controller (11) of one follower, re-sampled when h_i of eq. (10) is
    >= 0 at a check every ``trigger.period`` (trigger.mode: periodic; see
    :class:`EventTriggeredSlidingModeController`).

    .. pydrake_system::

        name: PeriodicController
        input_ports:
        - state
        - local_differences
        - disturbance_estimate
        output_ports:
        - control
        - trigger
        - current_terms
        - trigger_function
        - eta
    """

    trigger_modes = (TriggerMode.PERIODIC,)


class StatefulPeriodicController(PeriodicController):
    """Controller (11) of one follower with a
    :class:`drake_el.laws.StatefulTriggerLaw` checked every
    ``trigger.period`` (trigger.mode: periodic): the law's state is
    continuous state (the ``eta`` output), integrated by the simulator.

    .. pydrake_system::

        name: StatefulPeriodicController
        input_ports:
        - state
        - local_differences
        - disturbance_estimate
        output_ports:
        - control
        - trigger
        - current_terms
        - trigger_function
        - eta
    """

    stateful_trigger_law = True

    def DoCalcTimeDerivatives(self, context, derivatives):  # noqa: N802 (Drake's name)
        self._calc_trigger_state_derivative(context, derivatives)


class ContinuousController(EventTriggeredSlidingModeController):
    """Controller (11) of one follower on the current values: nothing is
    held, no event (trigger.mode: continuous; the continuous-communication
    baseline; see :class:`EventTriggeredSlidingModeController`).

    .. pydrake_system::

        name: ContinuousController
        input_ports:
        - state
        - local_differences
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
            "control", self._n, self._calc_continuous_control, prerequisites_of_calc=inputs
        )

    def _declare_trigger_events(self) -> None:
        pass  # no sample, no check

    def _calc_continuous_control(self, context, output: BasicVector):
        """Eq. (11) on the current terms (continuous mode: nothing held)."""
        current, _ = self._current(context)
        if self._control_gain is not None:
            output.SetFromVector(self._control_gain @ current)
        else:
            output.SetFromVector(self._law.control(current, current))


class WitnessController(EventTriggeredSlidingModeController):
    """Controller (11) of one follower, re-sampled when h_i of eq. (10)
    reaches 0: h_i is a witness function (trigger.mode: witness, the
    letter), with the periodic check for the jumps no witness sees (see
    :class:`EventTriggeredSlidingModeController`). The only classes that
    override DoGetWitnessFunctions are this one and its subclasses.

    .. pydrake_system::

        name: WitnessController
        input_ports:
        - state
        - local_differences
        - disturbance_estimate
        output_ports:
        - control
        - trigger
        - current_terms
        - trigger_function
        - eta
    """

    trigger_modes = (TriggerMode.WITNESS,)

    def _declare_trigger_events(self) -> None:
        self._witnesses = [  # kept on self: Drake holds no reference to them
            self.MakeWitnessFunction(
                "h_i",
                WitnessFunctionDirection.kNegativeThenNonNegative,
                self._guard,
                UnrestrictedUpdateEvent(self._on_witness),
            )
        ]
        super()._declare_trigger_events()

    def DoGetWitnessFunctions(self, context):  # noqa: N802 (Drake's name)
        """The witness h_i; none while it is silent (the blackout), if
        ``unrestricted_update_at_every_check`` was promised.

        Drake's Simulator asks for the active witnesses again only after an
        unrestricted update is applied. The blackout ends at a periodic
        check, a discrete update: without an unrestricted update at that
        instant a witness left out would stay out (events missed), so by
        default the witness is always declared and its guard is silent in
        the blackout. In drake_el's diagram with the discrete HODO and
        trigger.period = observer.period, the observers' zero-order holds
        are unrestricted updates at every check time (handled before the
        checks; Drake asks after both), and the builder makes the promise:
        a silent witness is then not evaluated at all, at the ends of steps
        and in every other follower's isolation search. Same events, same
        steps (tests/test_diagram.py)."""
        if self._witness_left_out_while_silent and self._witness_silent(
            context.get_time(), context.get_discrete_state(self._trigger_index).value()
        ):
            return []
        return self._witnesses

    def _guard(self, context) -> float:
        """The witness value: the rule's value (:meth:`_rule_value`), or a
        negative floor in the closed blackout [t_k, blackout_end] (the
        periodic check takes over there)."""
        t = context.get_time()
        old = context.get_discrete_state()
        if self._witness_silent(t, old.get_value(self._trigger_index)):
            # Below h_i's lowest value (all errors zero, s_i = 0): no
            # crossing (Drake's witness isolation looks at signs only).
            return -laws.decay_term(t, self.params) - 1e-12
        return self._rule_value(context, old.get_value(self._held_index))[0]

    def _on_witness(self, context, event, state):
        self._sample(context, state.get_mutable_discrete_state(), count_event=True)

    def _witness_silent(self, t: float, trigger_state) -> bool:
        """For the witness: silent until the periodic check at blackout_end
        has run. At blackout_end itself the step that ends there must not
        see h_i (a jump exactly at the end of a step breaks Drake's witness
        isolation); the step that starts there sees h_i after the check and
        after any zero-order-hold update made at that instant."""
        if self._min_interval <= 0:
            return False
        t_last, _, t_check = trigger_state.tolist()
        t_end = self._blackout_cutoff(t_last)
        return t < t_end or t_check < t_end


class StatefulWitnessController(WitnessController):
    """Controller (11) of one follower with a
    :class:`drake_el.laws.StatefulTriggerLaw` as its witness (trigger.mode:
    witness): the law's state is continuous state (the ``eta`` output),
    integrated by the simulator, and its event value the witness.

    .. pydrake_system::

        name: StatefulWitnessController
        input_ports:
        - state
        - local_differences
        - disturbance_estimate
        output_ports:
        - control
        - trigger
        - current_terms
        - trigger_function
        - eta
    """

    stateful_trigger_law = True

    def DoCalcTimeDerivatives(self, context, derivatives):  # noqa: N802 (Drake's name)
        self._calc_trigger_state_derivative(context, derivatives)


class DynamicController(StatefulWitnessController):
    """Controller (11) of one follower under Girard's dynamic rule
    (trigger.mode: dynamic): the witness mode with the stateful law
    :func:`drake_el.laws.dynamic_trigger_law` on eq. (10) (x = [eta_i],
    d/dt eta_i = -lambda_i eta_i - h_i, an event where w_i = theta_i h_i -
    eta_i reaches 0). ``eta`` is eta_i; ``trigger_function`` is w_i.

    .. pydrake_system::

        name: DynamicController
        input_ports:
        - state
        - local_differences
        - disturbance_estimate
        output_ports:
        - control
        - trigger
        - current_terms
        - trigger_function
        - eta
    """

    trigger_modes = (TriggerMode.DYNAMIC,)
    stateful_trigger_law = None  # its own: the dynamic rule


def controller_class(
    mode: TriggerMode, trigger_law=None
) -> type[EventTriggeredSlidingModeController]:
    """The controller class for a trigger mode (``trigger.mode``) and
    trigger law: only the witness classes override DoGetWitnessFunctions,
    and only the classes with a trigger state DoCalcTimeDerivatives
    (pybind11 decides per type whether Drake's C++ calls into Python).

    A subclass of one's own (a mix-in of methods, say) derives from the
    class this gives for its mode, e.g. ``class Mine(WitnessController)``;
    building it in another mode is refused."""
    stateful = isinstance(trigger_law, laws.StatefulTriggerLaw)
    mode = trigger_mode(mode)  # a TriggerMode, or the name of one
    if mode is TriggerMode.WITNESS:
        return StatefulWitnessController if stateful else WitnessController
    if mode is TriggerMode.PERIODIC:
        return StatefulPeriodicController if stateful else PeriodicController
    if mode is TriggerMode.CONTINUOUS:
        return ContinuousController
    return DynamicController


def make_controller(**kwargs) -> EventTriggeredSlidingModeController:
    """The controller of one follower, of the class :func:`controller_class`
    picks for ``trigger.mode`` and ``trigger_law``; the arguments (by
    keyword) are those of :class:`EventTriggeredSlidingModeController`."""
    trigger = kwargs.get("trigger")
    if not is_trigger(trigger):
        checked_settings(kwargs.get("controller"), trigger)  # refuses it in one line
    return controller_class(trigger.mode, kwargs.get("trigger_law"))(**kwargs)
