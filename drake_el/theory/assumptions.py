"""Assumption 2 of the letter (the m-th derivative of the lumped
disturbance in L2), judged before a run. (Assumption 1 is with Lemma 1 in
:mod:`drake_el.theory.graph_conditions`, Assumption 3 with Theorem 3 and
Assumption 4, the leader's bounds, with Theorem 2 in
:mod:`drake_el.theory.theorems`.)"""

import math
from collections.abc import Sequence

import numpy as np

from drake_el import arms
from drake_el.files import plain
from drake_el.scenario import (
    Scenario,
    Sinusoid,
)


def _joint_amplitudes(terms: Sequence[Sinusoid], m: int) -> float:
    """Amplitude of the persistent part of d^m/dt^m of sum A sin(w t + p):
    terms are grouped by |w| (complex amplitudes summed, so cancelling terms
    cancel); returns the largest resulting amplitude times |w|^m (0 when the
    m-th derivative vanishes, i.e. is in L2)."""
    groups: dict[float, complex] = {}
    for s in terms:
        w = float(s.frequency)
        if w == 0.0 or s.amplitude == 0.0:
            continue
        # A sin(w t + p) with w < 0 equals -A sin(|w| t - p).
        a, p = (
            (float(s.amplitude), float(s.phase))
            if w > 0
            else (-float(s.amplitude), -float(s.phase))
        )
        key = round(abs(w), 12)
        groups[key] = groups.get(key, 0j) + a * complex(math.cos(p), math.sin(p))
    amps = [abs(z) * w**m for w, z in groups.items() if abs(z) > 1e-12]
    return max(amps, default=0.0)


def _model_error(fol, arm_factory) -> bool:
    """Whether follower ``fol``'s actual arm differs from its nominal one:
    by their parameters for the planar arms of rods; for a user's robot or
    model files by the two plants (M-hat and the bias at 20 sampled states),
    since a factory may ignore the parameters and two files may describe
    one robot."""
    if arm_factory is None and fol.nominal.robot is None and fol.actual.robot is None:
        return fol.actual != fol.nominal
    nominal = arms.nominal_model(fol.nominal, arm_factory)
    actual = arms.nominal_model(fol.actual, arm_factory)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, v = (
            rng.uniform(-math.pi, math.pi, nominal.num_joints),
            rng.normal(size=nominal.num_joints),
        )
        Mn, bn = nominal.mass_and_bias(q, v)
        Ma, ba = actual.mass_and_bias(q, v)
        if not (
            np.allclose(Mn, Ma, rtol=1e-12, atol=1e-12)
            and np.allclose(bn, ba, rtol=1e-12, atol=1e-12)
        ):
            return True
    return False


def assumption2_report(scenario: Scenario, arm_factory=None) -> dict:
    """Assumption 2 of the letter: tau_i and its derivative are bounded,
    tau_i is m times differentiable and d^m tau_i / dt^m is in L2
    (m = observer order). Theorems 1 and 2 rest on it (Theorem 1's error
    e_i is driven by omega_i = d^m tau_i / dt^m, eq. (6)).

    Only the external part tau*_i can be judged before a run. A sum of
    sinusoids is smooth and bounded, but its m-th derivative is a
    persistent sinusoid, not square-integrable on [0, inf), unless every
    non-zero frequency cancels. The model-error part of the lumped tau_i
    (Delta M qddot + Delta C qdot + Delta G along a leader that never stops)
    is persistent too whenever actual and nominal arms differ. So for the
    letter's own simulation Assumption 2 fails: the observer error can only
    be expected to become small (higher gains, smaller error), not to reach
    zero.

    Args:
        scenario: The scenario (validated).
        arm_factory: A user's arm factory (as for
            :func:`drake_el.builder.build_diagram`), or None for the planar arms.

    Returns:
        A JSON-serialisable dict: ``order_m``, per-follower rows,
        ``external_holds``, ``failing_followers``, ``model_error_followers``,
        ``model_error_failing_followers``, ``holds`` and a ``note``.
    """
    m = int(scenario.observer.order)
    rows, failing = [], []
    for i, fol in enumerate(scenario.followers, start=1):
        amp = max((_joint_amplitudes(terms, m) for terms in fol.disturbance), default=0.0)
        model_error = _model_error(fol, arm_factory)
        rows.append(
            {
                "follower": i,
                "persistent_mth_derivative_amplitude": amp,
                "external_in_L2": amp == 0.0,
                "model_error": model_error,
            }
        )
        if amp > 0.0:
            failing.append(i)
    lead = scenario.leader
    leader_moves = any(a != 0 and w != 0 for a, w in zip(lead.amplitude, lead.frequency))
    model_error = [r["follower"] for r in rows if r["model_error"]]
    # Along a leader that never stops, a follower that tracks it moves
    # periodically for ever; its model-error torque (Delta M qddot + Delta C
    # qdot + Delta G) then persists, and its m-th derivative is not in L2
    # unless it vanishes along the motion; with a held u_i it also jumps at
    # every event (the note says so).
    model_failing = model_error if leader_moves else []
    return plain(
        {
            "order_m": m,
            "followers": rows,
            "external_holds": not failing,
            "failing_followers": failing,
            "model_error_followers": model_error,
            "model_error_failing_followers": model_failing,
            "holds": not failing and not model_failing,
            "note": (
                "Bounded and smooth: yes (sums of sinusoids). d^m tau*/dt^m in L2: only if it "
                "vanishes; a persistent sinusoid is not square-integrable. The lumped tau_i also "
                "contains the model error (actual != nominal arm); along a leader that never "
                "stops it persists, so its m-th derivative is not in L2 either, and with a "
                "held u_i (event-triggered or periodic control) it jumps at every event, so it "
                "is not even continuous (M^-1 - M-hat^-1 multiplies u_i). Where Assumption 2 fails, Theorem 1's 'observer error -> 0' is not "
                "guaranteed (only an ultimately small error)."
            ),
        }
    )
