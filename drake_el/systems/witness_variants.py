"""The controller's per-mode subclasses: the overrides that only some trigger
modes may have.

pybind11 decides per type whether Drake's C++ calls into Python for a
virtual method, so an override costs a Python callback wherever Drake asks,
even when it returns nothing: DoGetWitnessFunctions is asked after every
unrestricted update, DoCalcTimeDerivatives at every integrator stage. The
controller's ``__new__`` therefore picks, for its trigger mode, a subclass
made here (once per class and kind) that adds only the overrides that mode
needs; the periodic and continuous modes get neither.
"""


class _WitnessFunctions:
    """DoGetWitnessFunctions for the witness mode (see
    EventTriggeredSlidingModeController.__new__)."""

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


class _DynamicRule(_WitnessFunctions):
    """DoCalcTimeDerivatives for the dynamic mode (eta_i), as a mix-in of
    its own for the reason of EventTriggeredSlidingModeController.__new__:
    the other modes have no continuous state and no override."""

    def DoCalcTimeDerivatives(self, context, derivatives):  # noqa: N802 (Drake's name)
        self._calc_eta_derivative(context, derivatives)


class _StatefulPeriodic:
    """DoCalcTimeDerivatives for a stateful law in periodic mode (no witness)."""

    def DoCalcTimeDerivatives(self, context, derivatives):  # noqa: N802 (Drake's name)
        self._calc_eta_derivative(context, derivatives)


_WITNESS_VARIANTS: dict[tuple[type, bool, bool], type] = {}


def with_witness_functions(cls: type, dynamic: bool = False, witness: bool = True) -> type:
    """``cls`` with the override of DoGetWitnessFunctions if ``witness``,
    and with DoCalcTimeDerivatives if ``dynamic`` (one subclass per class
    and kind, made once)."""
    mixin = {
        (True, True): _DynamicRule,
        (True, False): _WitnessFunctions,
        (False, True): _StatefulPeriodic,
    }[witness, dynamic]
    base = plain_class(cls)
    key = (base, witness, dynamic)
    if key not in _WITNESS_VARIANTS:
        _WITNESS_VARIANTS[key] = type(
            base.__name__,
            (mixin, base),
            {
                "__doc__": base.__doc__,
                "__module__": base.__module__,
                "__qualname__": base.__qualname__,
            },
        )
    return _WITNESS_VARIANTS[key]


def plain_class(cls: type) -> type:
    """The class a witness variant was made from (``cls`` itself if none)."""
    for (base, *_), variant in _WITNESS_VARIANTS.items():
        if variant is cls:
            return base
    return cls
