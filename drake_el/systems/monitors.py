"""Signals that are logged but not fed back."""

from pydrake.systems.framework import BasicVector, LeafSystem

from drake_el.systems.arguments import checked_model


class LumpedDisturbanceMonitor(LeafSystem):
    """The true lumped disturbance tau_i of eq. (3), from the plant:
    tau_i = xdot_i2 - f_i - g_i u_i, with xdot_i2 the plant's generalized
    acceleration and f_i, g_i from the nominal model.

    .. pydrake_system::

        name: LumpedDisturbanceMonitor
        input_ports:
        - state
        - acceleration
        - control
        output_ports:
        - lumped_disturbance

    It is evaluated only when a logger asks (no state, no events).
    """

    def __init__(self, model):
        """Builds the monitor of one follower.

        Args:
            model: The follower's nominal model (drake_el.arms.nominal_model).

        Raises:
            ValueError: ``model`` is not a nominal model.
        """
        super().__init__()
        n = checked_model(model).num_joints
        self._n = n
        self._model = model
        self._state_input = self.DeclareVectorInputPort("state", 2 * n)
        self._acceleration_input = self.DeclareVectorInputPort("acceleration", n)
        self._control_input = self.DeclareVectorInputPort("control", n)
        self._output = self.DeclareVectorOutputPort(
            "lumped_disturbance",
            n,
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
        x = self._state_input.Eval(context)
        qdd = self._acceleration_input.Eval(context)
        u = self._control_input.Eval(context)
        n = self._n
        output.SetFromVector(qdd - self._model.nominal_acceleration(x[:n], x[n:], u))
