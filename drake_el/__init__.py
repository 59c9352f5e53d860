"""drake_el: event-triggered leader-following consensus of Euler-Lagrange
systems (HODO + distributed sliding-mode control) as a Drake block diagram.

Importing the package has no side effects; the heavy parts (pydrake) load
when a submodule that needs them is imported.
"""

__version__ = "0.1.0"
