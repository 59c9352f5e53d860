"""The high-order disturbance observer (HODO) of eq. (5)."""

from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_el import arms, number_check, observer_laws
from drake_el.scenario import MAX_OBSERVER_ORDER, ScenarioError
from drake_el.systems.arguments import checked_model, shown


def _checked_initial_velocity(initial_velocity, n: int) -> np.ndarray:
    """v(0) as n floats (zeros for None); ValueError naming it unless it is
    n finite real numbers (not bools, strings, complex numbers, or ints
    too large for a float)."""
    if initial_velocity is None:
        return np.zeros(n)
    bad = ValueError(
        f"initial_velocity: expected {n} finite numbers, got {shown(initial_velocity)}"
    )
    if isinstance(initial_velocity, (str, bytes)):
        raise bad
    try:
        raw = np.asarray(initial_velocity)
    except (TypeError, ValueError, OverflowError):  # ragged, say
        raise bad from None
    if raw.dtype.kind not in "iuf" or raw.shape != (n,):  # bool, complex, str, object
        raise bad
    v0 = raw.astype(float)
    if not np.all(np.isfinite(v0)):
        raise bad
    return v0


class HighOrderDisturbanceObserver(LeafSystem):
    """The m-th order disturbance observer of eq. (5) for one follower.

    .. pydrake_system::

        name: HighOrderDisturbanceObserver
        input_ports:
        - state
        - control
        output_ports:
        - disturbance_estimate
        - all_estimates
        - observer_state

    ``state`` is x_i = [q_i; v_i], ``control`` is u_i. ``disturbance_estimate``
    is tau-hat_i = z_i1 + K_i1 v_i; ``all_estimates`` stacks tau-hat_i and the
    estimates of its first m-1 derivatives; ``observer_state`` is z itself
    (a state output port, no Python; the discrete observer only: the
    continuous one, :class:`ContinuousHighOrderDisturbanceObserver`, has
    the first two outputs).

    With ``period > 0`` the state z is discrete (zero-order hold), updated
    every ``period`` by forward Euler of eq. (5), as a periodic unrestricted
    update: Drake handles it before the discrete updates due at the same
    instant (the controllers' trigger checks), which thus see its estimate
    (the diagram's ``CalcForcedUnrestrictedUpdate`` therefore steps every
    observer too, besides re-sampling every controller); with
    ``period == 0`` z is continuous. z starts at -K v(0) (all estimates zero): the default state
    uses ``initial_velocity`` and an initialization event sets it from the
    ``state`` input.

    ``model`` is a nominal model (see drake_el.arms) giving f_i + g_i u_i.
    This class is the discrete observer (``period > 0``);
    :class:`ContinuousHighOrderDisturbanceObserver` the continuous one, and
    :func:`make_observer` builds the one for a period.
    """

    # The continuous observer is a subclass: only it overrides
    # DoCalcTimeDerivatives, so the discrete one costs no Python call per
    # derivative evaluation (pybind11 decides per type, not per instance).
    # :func:`make_observer` picks the class for the period.
    continuous = False

    def __init__(
        self,
        model,
        gains: Sequence[np.ndarray],
        period: float,
        initial_velocity: np.ndarray | None = None,
        fast_path: bool = True,
    ):
        """Builds the observer of one follower.

        Args:
            model: The follower's nominal model (drake_el.arms.nominal_model).
            gains: K_1..K_m of eq. (5), each a scalar or an n x n matrix.
            period: The zero-order hold's step in seconds, or 0 for the
                continuous observer.
            initial_velocity: v_i(0) for the default state (z = -K v(0)),
                n finite numbers, or None for zeros.
            fast_path: True (the default) reads the inputs and computes
                f_i + g_i u_i on Python floats for the closed-form two-joint
                model; False keeps the generic NumPy path (any n; for
                comparison). The same values to rounding.

        Raises:
            ValueError: A model, gains, period or velocity that is refused.
        """
        super().__init__()
        n = checked_model(model).num_joints
        self._model = model
        period = number_check.period_or_zero("period", period)
        if (period == 0) != self.continuous:
            raise ScenarioError(
                f"period: {period:g} needs {'the continuous' if period == 0 else 'the discrete'} "
                "observer (drake_el.systems.observer.make_observer picks it), not "
                f"{type(self).__name__}"
            )
        # The order first: the Hurwitz check of many gains would take minutes.
        m = len(gains) if isinstance(gains, (list, tuple, np.ndarray)) and np.ndim(gains) else 0
        if m > MAX_OBSERVER_ORDER:  # the scenario's observer.order range
            raise ScenarioError(
                f"gains: {m} gains make an order-{m} HODO; the order must be in "
                f"[1, {MAX_OBSERVER_ORDER}]"
            )
        self._gains = observer_laws.checked_observer_gains(gains, n, period)
        m = len(self._gains)
        self._n, self._m = n, m
        if not isinstance(fast_path, bool):
            raise ValueError(f"fast_path: expected True or False, got {shown(fast_path)}")
        self._two_joint = fast_path and isinstance(model, arms.TwoLinkNominalModel)
        self._period = float(period)
        # [Phi Gv Ga] applied to [z; v; f + g u] in one product (eq. (5)).
        self._affine_matrix = observer_laws.observer_update_matrix(self._gains, self._period)
        v0 = _checked_initial_velocity(initial_velocity, n)
        z0 = observer_laws.observer_initial_state(v0, self._gains)

        self._state_input = self.DeclareVectorInputPort("state", 2 * n)
        self._control_input = self.DeclareVectorInputPort("control", n)
        if self._period > 0:
            self._z_index = self.DeclareDiscreteState(z0)
            z_ticket = self.xd_ticket()
            # An unrestricted update, although z is discrete state: Drake
            # handles the unrestricted updates due at an instant before the
            # discrete ones, so the controllers' trigger checks on the same
            # grid (discrete updates) see the estimate this update gives, and
            # an event samples it. (Both discrete: the checks read the
            # estimate from before, h_i jumped to >= 0 just after a check and
            # waited for the next one, 1 ms late.) The update itself reads
            # the values from before any update at that instant, as before.
            self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._zoh_update)
            # Lets a test (or a user) run one update without a simulator.
            self.DeclareForcedUnrestrictedUpdateEvent(self._zoh_update)
        else:
            self._z_index = None
            self.DeclareContinuousState(BasicVector(z0), 0, 0, m * n)
            z_ticket = self.xc_ticket()
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        deps = {z_ticket, self.input_port_ticket(self._state_input.get_index())}
        self._estimate_output = self.DeclareVectorOutputPort(
            "disturbance_estimate", n, self._calc_estimate, prerequisites_of_calc=deps
        )
        self._all_output = self.DeclareVectorOutputPort(
            "all_estimates", m * n, self._calc_all, prerequisites_of_calc=deps
        )
        # The discrete z itself (no Python): lets a diagram form
        # tau-hat = z_1 + K_1 v with C++ primitives (see estimate_matrix).
        self._z_output = (
            self.DeclareStateOutputPort("observer_state", self._z_index)
            if self._z_index is not None
            else None
        )

    # -- helpers
    @property
    def order(self) -> int:
        return self._m

    def get_state_input_port(self):
        return self._state_input

    def get_control_input_port(self):
        return self._control_input

    def get_disturbance_estimate_output_port(self):
        return self._estimate_output

    def get_all_estimates_output_port(self):
        return self._all_output

    def get_observer_state_output_port(self):
        """z (discrete observer only; None for the continuous one)."""
        return self._z_output

    def estimate_matrix(self) -> np.ndarray:
        """E with tau-hat = E @ [z; x] (x = [q; v]), eq. (5)'s first line."""
        return observer_laws.estimate_matrix(self._gains)

    def _z(self, context) -> np.ndarray:
        if self._z_index is None:
            return context.get_continuous_state_vector().CopyToVector()
        return context.get_discrete_state().get_value(self._z_index)

    def _affine_map(self, context, z: np.ndarray) -> np.ndarray:
        """Phi z + Gv v + Ga (f + g u): the rates of eq. (5) (continuous) or
        the forward-Euler update of z (discrete), for the observer state z."""
        if self._two_joint:
            q1, q2, v1, v2 = self._state_input.Eval(context).tolist()
            u1, u2 = self._control_input.Eval(context).tolist()
            a1, a2 = self._model.nominal_acceleration_2(q1, q2, v1, v2, u1, u2)
            return self._affine_matrix @ np.array((*z.tolist(), v1, v2, a1, a2))
        x = self._state_input.Eval(context)
        u = self._control_input.Eval(context)
        n = self._n
        accel = self._model.nominal_acceleration(x[:n], x[n:], u)
        return self._affine_matrix @ np.concatenate((z, x[n:], accel))

    # -- callbacks (an update returns None, which Drake takes as succeeded:
    # returning EventStatus.Succeeded() would cost a pybind11 call)
    def _initialize(self, context, state):
        v = self._state_input.Eval(context)[self._n :]
        z0 = observer_laws.observer_initial_state(v, self._gains)
        if self._z_index is None:
            state.get_mutable_continuous_state().SetFromVector(z0)
        else:
            state.get_mutable_discrete_state(self._z_index).set_value(z0)

    def _zoh_update(self, context, state):
        """The zero-order hold's step: z <- forward Euler of eq. (5). Drake
        fills ``state`` with the context's values before an update: z is read
        and written in place, through one array."""
        z = state.get_mutable_discrete_state(self._z_index).get_mutable_value()
        z[:] = self._affine_map(context, z)

    def _calc_all(self, context, output: BasicVector):
        """tau-hat_i and its first m-1 derivatives (eq. (5), first lines)."""
        v = self._state_input.Eval(context)[self._n :]
        output.SetFromVector(observer_laws.observer_estimates(self._z(context), v, self._gains))

    def _calc_estimate(self, context, output: BasicVector):
        """tau-hat_i = z_i1 + K_i1 x_i2 (eq. (5), first line)."""
        v = self._state_input.Eval(context)[self._n :]
        z1 = self._z(context)[: self._n]
        output.SetFromVector(observer_laws.observer_estimates(z1, v, self._gains[:1]))


class ContinuousHighOrderDisturbanceObserver(HighOrderDisturbanceObserver):
    """The HODO of eq. (5) with continuous z (``period == 0``), the class
    ``make_observer(..., period=0)`` builds.

    .. pydrake_system::

        name: HighOrderDisturbanceObserver
        input_ports:
        - state
        - control
        output_ports:
        - disturbance_estimate
        - all_estimates
    """

    continuous = True

    def DoCalcTimeDerivatives(self, context, derivatives):  # noqa: N802 (Drake's name)
        derivatives.get_mutable_vector().SetFromVector(self._affine_map(context, self._z(context)))


def make_observer(
    model,
    gains: Sequence[np.ndarray],
    period: float,
    initial_velocity: np.ndarray | None = None,
    fast_path: bool = True,
) -> HighOrderDisturbanceObserver:
    """The HODO of eq. (5) of the class for ``period`` (arguments as
    :class:`HighOrderDisturbanceObserver`): the continuous one for 0, the
    discrete one (zero-order hold) otherwise."""
    cls = ContinuousHighOrderDisturbanceObserver if period == 0 else HighOrderDisturbanceObserver
    return cls(model, gains, period, initial_velocity=initial_velocity, fast_path=fast_path)
