"""Signal sources built from Drake's C++ primitives (no Python at run time):
the leader trajectory and the external disturbances tau*_i."""

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, MatrixGain, Sine

from drake_el.scenario import (
    LeaderConfig,
    Sinusoid,
    validate_disturbance,
    validate_leader,
    validate_num_joints,
)
from drake_el.systems.arguments import checked_name
from drake_el.text import shown


class LeaderTrajectory(Diagram):
    """The leader, agent 0: per joint q0_j(t) = amplitude_j sin(frequency_j t
    + phase_j) + offset_j, with its velocity and acceleration.

    .. pydrake_system::

        name: leader
        output_ports:
        - position
        - velocity
        - acceleration
    """

    def __init__(self, config: LeaderConfig, name: str = "leader"):
        super().__init__()
        validate_leader(config)  # Drake's Sine aborts the process on mismatched sizes
        builder = DiagramBuilder()
        n = len(config.amplitude)
        sine = builder.AddNamedSystem(
            "sine",
            Sine(
                np.array(config.amplitude, dtype=float),
                np.array(config.frequency, dtype=float),
                np.array(config.phase, dtype=float),
            ),
        )
        offset = builder.AddNamedSystem(
            "offset", ConstantVectorSource(np.array(config.offset, dtype=float))
        )
        add = builder.AddNamedSystem("position_sum", Adder(2, n))
        builder.Connect(sine.get_output_port(0), add.get_input_port(0))
        builder.Connect(offset.get_output_port(), add.get_input_port(1))
        builder.ExportOutput(add.get_output_port(), "position")
        builder.ExportOutput(sine.get_output_port(1), "velocity")
        builder.ExportOutput(sine.get_output_port(2), "acceleration")
        builder.BuildInto(self)
        self.set_name(checked_name(name))
        self._position_output = self.GetOutputPort("position")
        self._velocity_output = self.GetOutputPort("velocity")
        self._acceleration_output = self.GetOutputPort("acceleration")

    def get_position_output_port(self):
        return self._position_output

    def get_velocity_output_port(self):
        return self._velocity_output

    def get_acceleration_output_port(self):
        return self._acceleration_output


class ExternalDisturbance(Diagram):
    """tau*_i(t): for each joint, a sum of amplitude*sin(frequency*t + phase).

    .. pydrake_system::

        name: disturbance
        output_ports:
        - tau_star
    """

    def __init__(self, terms: list[list[Sinusoid]], name: str = "disturbance"):
        super().__init__()
        if not isinstance(terms, list) or not terms:
            raise ValueError(f"terms: expected one list of sinusoids per joint, got {shown(terms)}")
        validate_num_joints("terms", len(terms))  # as a scenario's arms and leader
        validate_disturbance(terms, len(terms), "terms")
        builder = DiagramBuilder()
        n = len(terms)
        flat = [(j, s) for j, joint in enumerate(terms) for s in joint]
        if flat:
            sine = builder.AddNamedSystem(
                "sine",
                Sine(
                    np.array([s.amplitude for _, s in flat], dtype=float),
                    np.array([s.frequency for _, s in flat], dtype=float),
                    np.array([s.phase for _, s in flat], dtype=float),
                ),
            )
            S = np.zeros((n, len(flat)))
            for k, (j, _) in enumerate(flat):
                S[j, k] = 1.0
            total = builder.AddNamedSystem("sum", MatrixGain(S))
            builder.Connect(sine.get_output_port(0), total.get_input_port())
            builder.ExportOutput(total.get_output_port(), "tau_star")
        else:
            zero = builder.AddNamedSystem("zero", ConstantVectorSource(np.zeros(n)))
            builder.ExportOutput(zero.get_output_port(), "tau_star")
        builder.BuildInto(self)
        self.set_name(checked_name(name))
        self._tau_star_output = self.GetOutputPort("tau_star")

    def get_tau_star_output_port(self):
        return self._tau_star_output


def disturbance_value(terms: list[list[Sinusoid]], t: np.ndarray) -> np.ndarray:
    """tau*_i at times ``t`` (shape (K,)); returns (K, n). For checks and plots."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = np.zeros((t.shape[0], len(terms)))
    for j, joint in enumerate(terms):
        for s in joint:
            out[:, j] += s.amplitude * np.sin(s.frequency * t + s.phase)
    return out
