"""Checks of the arguments a user may give a LeafSystem or Diagram of
drake_el by hand: a wrong one is refused in one line (pybind11's multi-line
TypeError or an AttributeError deep inside would say less)."""

from drake_el.text import shown

__all__ = ["checked_model", "checked_name", "shown"]


def checked_name(name, key: str = "name") -> str:
    """A system's name: a non-empty string."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"{key}: expected a non-empty string, got {shown(name)}")
    return name


def checked_model(model, key: str = "model"):
    """A nominal model (drake_el.arms.nominal_model): num_joints >= 1 and the
    methods the systems call."""
    n = getattr(model, "num_joints", None)
    methods = ("nominal_acceleration", "mass_and_bias")
    if (
        isinstance(n, bool)
        or not isinstance(n, int)
        or n < 1
        or not all(callable(getattr(model, m, None)) for m in methods)
    ):
        raise ValueError(
            f"{key}: expected a nominal model (drake_el.arms.nominal_model), got {shown(model)}"
        )
    return model
