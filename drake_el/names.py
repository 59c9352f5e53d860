"""The functions a user hands to drake_el (a trigger law, an arm factory):
their names, for messages, Results and summary.json, and a cache that
takes them as keys where it can."""

import functools
import inspect


def callable_name(fun) -> str:
    """``module.qualname`` of a function; ``functools.partial(name, args)``
    for a partial; ``module.Class instance`` for a callable object. Closures
    made by one factory share a qualname: set ``__qualname__`` to tell them
    apart (``examples/custom_trigger.py`` does)."""
    if isinstance(fun, functools.partial):
        args = [repr(a) for a in fun.args] + [f"{k}={v!r}" for k, v in fun.keywords.items()]
        return f"functools.partial({', '.join([callable_name(fun.func), *args])})"
    function_like = (
        inspect.isfunction(fun)
        or inspect.ismethod(fun)
        or inspect.isbuiltin(fun)
        or inspect.isclass(fun)
        or isinstance(getattr(fun, "__name__", None), str)  # numpy ufuncs, say
    )
    if not function_like:
        cls = type(fun)
        return f"{cls.__module__}.{cls.__qualname__} instance"
    name = getattr(fun, "__qualname__", None) or getattr(fun, "__name__", None) or repr(fun)
    module = getattr(fun, "__module__", None)
    if module is None and not inspect.isfunction(fun):
        module = type(fun).__module__  # numpy for a ufunc
    return f"{module}.{name}" if module and module != "builtins" else name


def check_call_signature(fun, num_args: int, what: str, signature: str) -> None:
    """Raises ScenarioError (a ValueError), naming ``what``, when ``fun``
    cannot be called with ``num_args`` positional arguments (functions whose
    signature Python cannot read are let through)."""
    from drake_el.scenario import ScenarioError  # local: scenario is the config layer

    try:
        sig = inspect.signature(fun)
    except (TypeError, ValueError):
        return
    try:
        sig.bind(*range(num_args))
    except TypeError as e:
        raise ScenarioError(
            f"{what}: {callable_name(fun)} cannot be called as {signature}: {e}"
        ) from None


def cache_for_planar_arms(maxsize: int):
    """An lru_cache for ``fun(*params, arm_factory)`` that caches only the
    calls with ``arm_factory`` None: drake_el's planar arms are functions
    of their parameters, a user's factory need not be (it may load a model
    file the user has since edited), so its results are never reused
    across calls."""

    def wrap(fun):
        cached = functools.lru_cache(maxsize=maxsize)(fun)

        @functools.wraps(fun)
        def call(*args):
            return cached(*args) if args[-1] is None else fun(*args)

        call.cache_clear = cached.cache_clear
        return call

    return wrap
