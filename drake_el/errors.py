"""The library's typed errors. The CLI turns each into one line and an exit code."""

from drake_el.graph import GraphError
from drake_el.scenario import ScenarioError


class RunStopped(RuntimeError):
    """A simulation stopped before t_final for a reason the physics explains."""


class ZenoError(RunStopped):
    """Events of one follower piled up (Zeno-like accumulation)."""

    def __init__(self, follower: str, time: float, num_events: int, span: float):
        self.follower = follower
        self.time = time
        self.num_events = num_events
        self.span = span
        rate = num_events / span if span > 0 else float("inf")
        super().__init__(
            f"Zeno detection: {follower} asked for {num_events} events within {span:.3g} s "
            f"at t = {time:.6g} s (event rate {rate:.3g} /s); the run stops before the last, "
            f"{num_events - 1} recorded"
        )


class DivergenceError(RunStopped):
    """The state left the bound simulation.divergence_bound or became non-finite."""


class TriggerLawError(RunStopped):
    """A user-supplied trigger law returned something other than a finite number."""


class ControlLawError(RunStopped):
    """A user-supplied control law raised, or returned arrays of the wrong
    size or not finite."""


class StallError(RunStopped):
    """The integrator's steps became so small that the run would not finish."""


__all__ = [
    "ControlLawError",
    "DivergenceError",
    "GraphError",
    "RunStopped",
    "ScenarioError",
    "StallError",
    "TriggerLawError",
    "ZenoError",
]
