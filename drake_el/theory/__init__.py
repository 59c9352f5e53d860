"""The theory report ("drake-el check"): the letter's conditions, judged for
a :class:`~drake_el.scenario.Scenario` before (and, for Theorem 3, after) a run.

Every condition of the letter that can be evaluated from the scenario alone
is computed as plain NumPy math, each function citing the letter's
statement it checks, one module per family:

- :mod:`~drake_el.theory.graph_conditions`: Assumption 1 (directed spanning
  tree rooted at the leader) and Lemma 1 (H = L + B nonsingular,
  T = H^-1 1, W = diag(1/t_i), R = WH + H^T W);
- :mod:`~drake_el.theory.property2`: Property 2 (k_m-lower, k_m-upper,
  k_c, k_g of the nominal models);
- :mod:`~drake_el.theory.assumptions`: Assumption 2 (the m-th derivative
  of the disturbance in L2);
- :mod:`~drake_el.theory.theorems`: Theorem 1 (A_i Hurwitz and
  lambda_min(Q) - lambda_max(P)^2 > 0), Assumption 4 (phi02 >= ||x02||,
  varphi02 >= ||xdot02|| for the leader), Theorem 2
  (k1 > (2 sigma + ||WH||^2) / lambda_min(R), k2 > varphi02 + kappa phi02),
  the trigger's parameter ranges of eq. (10), Theorem 3's hypothesis
  (Assumption 3) and whether the usual argument for it (a continuous e_i)
  applies;
- :mod:`~drake_el.theory.report`: the whole report, a JSON-serialisable
  dict (:func:`theory_report`), what a run measured
  (:func:`add_run_measurements`) and the report in words
  (:func:`format_report`);
- :mod:`~drake_el.theory.verdicts`: the sufficient conditions that fail
  (:func:`failed_conditions`), from the report's typed entries, failing
  closed.

Nothing here prints, exits, or has import-time side effects; pydrake is
imported inside the functions that need it.
"""

from drake_el.theory.assumptions import assumption2_report
from drake_el.theory.graph_conditions import (
    assumption1,
    graph_matrix_H,
    lemma1_repaired_W,
    lemma1_report,
)
from drake_el.theory.property2 import (
    AGREEMENT_RTOL,
    christoffel_tensor,
    coriolis_bounds,
    gravity_bound,
    property2_follower,
    property2_report,
    two_link_coriolis_bounds,
    two_link_gravity_bound,
    two_link_mass_bounds_exact,
)
from drake_el.theory.report import (
    add_run_measurements,
    departures_from_letter,
    format_report,
    theory_report,
)
from drake_el.theory.theorems import (
    leader_bounds,
    lyapunov_P,
    theorem1_gain_set,
    theorem1_report,
    theorem2_bounds,
    theorem3_report,
    trigger_parameters_report,
)
from drake_el.theory.verdicts import CONDITION_SECTIONS, NO_REPORT, failed_conditions

__all__ = [
    "AGREEMENT_RTOL",
    "CONDITION_SECTIONS",
    "NO_REPORT",
    "add_run_measurements",
    "assumption1",
    "assumption2_report",
    "christoffel_tensor",
    "coriolis_bounds",
    "departures_from_letter",
    "failed_conditions",
    "format_report",
    "graph_matrix_H",
    "gravity_bound",
    "leader_bounds",
    "lemma1_repaired_W",
    "lemma1_report",
    "lyapunov_P",
    "property2_follower",
    "property2_report",
    "theorem1_gain_set",
    "theorem1_report",
    "theorem2_bounds",
    "theorem3_report",
    "theory_report",
    "trigger_parameters_report",
    "two_link_coriolis_bounds",
    "two_link_gravity_bound",
    "two_link_mass_bounds_exact",
]
