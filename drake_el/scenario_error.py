"""ScenarioError alone, so that modules the scenario checks call
(:mod:`drake_el.robot_files`) raise it without importing
:mod:`drake_el.scenario` (no import cycle). Import it from
:mod:`drake_el.scenario` or :mod:`drake_el.errors`."""


class ScenarioError(ValueError):
    """A scenario value is missing, malformed or outside its allowed range."""
