"""Ctrl-C and SIGTERM in the command line: what counts as an interrupt,
holding Ctrl-C (while pydrake's C++ libraries load, while a batch's runs
stop), and SIGTERM taken as Ctrl-C (partial results kept, exit code 130)."""

import contextlib
import importlib
import signal
import threading


def interrupted(error: BaseException) -> bool:
    """True for Ctrl-C, and for an error raised because of one: a
    KeyboardInterrupt inside a C++ module's initialisation (pybind11, as in
    pydrake) comes out as ImportError("initialization failed") whose
    __cause__ is the KeyboardInterrupt."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


@contextlib.contextmanager
def interrupts_deferred():
    """Holds a Ctrl-C until the block ends, then raises KeyboardInterrupt.
    Only where Python's own handler is installed (the main thread, SIGINT
    not ignored): otherwise the block runs as it is. The one deferral of
    drake_el: while pydrake loads (:func:`load_libraries`), and while the
    runner answers a first Ctrl-C (stops its runs, or abandons a local
    cluster's start), where a second one is held rather than cutting the
    answer short; the block then ends in KeyboardInterrupt all the same."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    received = []
    signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if received:
        raise KeyboardInterrupt


# The modules whose import loads pydrake's C++ libraries (drake_el imports
# them lazily, where they are used).
DRAKE_MODULES = (
    "pydrake.common.yaml",
    "pydrake.math",
    "pydrake.multibody.plant",
    "pydrake.multibody.tree",
    "drake_el.simulate",
)


def load_libraries() -> None:
    """Imports pydrake with Ctrl-C held: a KeyboardInterrupt inside its
    module initialisation would be an ImportError, a multi-line log from
    pydrake, and a half-initialised pydrake."""
    with interrupts_deferred():
        for name in DRAKE_MODULES:
            importlib.import_module(name)


def terminate_as_interrupt(signum, frame) -> None:
    """SIGTERM (``kill``, ``timeout``, a batch scheduler) taken as Ctrl-C:
    the same SIGINT, so that it is held, passed on and answered as Ctrl-C is
    (partial results kept, exit code 130)."""
    signal.raise_signal(signal.SIGINT)


@contextlib.contextmanager
def sigterm_as_ctrl_c():
    """SIGTERM taken as Ctrl-C while the block runs, then its handler as it
    was (main() called from Python leaves no handler behind). Only from the
    main thread, and only where Ctrl-C is Python's own: a background job
    that ignores SIGINT keeps SIGTERM's default (it ends)."""
    if not (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGINT) is signal.default_int_handler
        and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    ):
        yield
        return
    signal.signal(signal.SIGTERM, terminate_as_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
