"""The one engine for every batch of runs: cases on Dask distributed.

:func:`run_cases` runs a list of :class:`Case` on a Dask cluster, a
``LocalCluster`` of worker processes on this machine by default or the
scheduler at a given address, and hands each :class:`Outcome` to the
caller as it arrives. The workers return results; the caller writes every
file, so workers need no shared filesystem. This is the only module that
starts processes or knows about workers.

What it guarantees:

- **Cooperative stop.** A Ctrl-C (KeyboardInterrupt in the calling thread)
  asks every worker to stop the runs in progress at their next chunk; each
  returns what it has logged, marked incomplete (``stop_kind``
  ``"interrupted"``), and is handed to the caller; cases not yet started are
  not started. Then :func:`run_cases` raises KeyboardInterrupt.
- **No bystanders.** A worker that dies (killed, out of memory, a C++
  abort) fails its own case only: its outcome carries the reason and no
  result. The engine submits at most one case per worker thread, so no
  case waits in a dead worker's queue, and the local cluster's scheduler
  retries nothing (``allowed-failures`` 0; a remote scheduler needs
  ``DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=0`` in its environment,
  else it re-runs a dead worker's case on another worker).
- **Quiet.** The local workers start with SIGINT and SIGTERM blocked, so a
  Ctrl-C or a SIGTERM to the whole process group reaches this process only
  (which stops the runs as above), and Dask's log lines stay off the
  terminal. The local cluster starts in a thread of its own (the one that
  blocks the signals), so a Ctrl-C or SIGTERM while it starts ends the
  start within seconds: its worker processes are killed and
  KeyboardInterrupt raised.
- **Bounded.** A local cluster has at most MAX_JOBS_PER_CORE worker
  processes per core (a larger ``jobs`` is refused) and never more than
  the cases it runs.
"""

import contextlib
import logging
import math
import multiprocessing.resource_tracker
import os
import queue
import signal
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from drake_el.errors import ScenarioError
from drake_el.interrupts import interrupts_deferred

# After a Ctrl-C, how long the engine waits for the runs in progress to stop
# (each at its next chunk, 0.1 s of simulated time) and come back.
INTERRUPT_GRACE_S = 30.0
# How often a run in a worker reports its simulated time and looks whether
# it was asked to stop (wall-clock seconds).
REPORT_PERIOD_S = 0.5
# How often the client looks at its futures and the progress messages.
POLL_S = 0.05
PROGRESS_TOPIC = "drake-el-progress"
_HELD_SIGNALS = {signal.SIGINT, signal.SIGTERM}
# The most worker processes of a local cluster, per core of this machine
# (--jobs beyond it is refused): each is a Python process with pydrake
# loaded, and more than a few per core only time-slice.
MAX_JOBS_PER_CORE = 4
# After a Ctrl-C while a local cluster starts, how long its start is given
# to end once its worker processes are killed (wall-clock seconds).
ABANDON_START_S = 5.0


@dataclass
class Case:
    """One run to do: ``scenario`` simulated to ``t_final`` (None: the
    scenario's own), known by ``key`` (unique within a batch)."""

    key: str
    scenario: object  # drake_el.scenario.Scenario
    t_final: float | None = None


@dataclass
class Outcome:
    """What came back for one case.

    Attributes:
        key: the case's key.
        result: the run's :class:`drake_el.simulate.Result` (complete or
            not), or None when the case failed without one.
        failure: None, or why the case has no result (its worker died, or
            the run raised).
        worker: the address of the worker that ran it ("" if unknown).
    """

    key: str
    result: object | None
    failure: str | None = None
    worker: str = ""


# --------------------------------------------------------------- in workers

# Stop requests received by this worker process: the tokens of the batches
# whose runs must stop (see request_stop).
_stop_tokens: set[str] = set()


def request_stop(token: str) -> int:
    """Run in every worker by the client (``Client.run``): the runs of the
    batch ``token`` stop at their next report. Returns the worker's pid."""
    _stop_tokens.add(token)
    return os.getpid()


def run_case(case: Case, token: str) -> tuple:
    """The task a worker runs: ``simulate.run`` of one case, reporting its
    simulated time to the client every REPORT_PERIOD_S and stopping
    cooperatively when the batch ``token`` is asked to stop. Returns
    (Result, worker address)."""
    from distributed import get_worker

    from drake_el.simulate import run

    worker = get_worker()
    last = [-math.inf]

    def progress(t: float) -> None:
        now = time.monotonic()
        if now - last[0] < REPORT_PERIOD_S:
            return
        last[0] = now
        if token in _stop_tokens:
            raise KeyboardInterrupt  # run() ends the run here, with its log
        worker.log_event(PROGRESS_TOPIC, {"token": token, "key": case.key, "t": t})

    worker.log_event(PROGRESS_TOPIC, {"token": token, "key": case.key, "t": 0.0})
    result = run(case.scenario, t_final=case.t_final, progress=progress)
    return result, worker.address


# ---------------------------------------------------------------- the client


def cores() -> int:
    """The cores of this machine (os.cpu_count(), at least 1)."""
    return os.cpu_count() or 1


def max_jobs() -> int:
    """The most worker processes of a local cluster: MAX_JOBS_PER_CORE per
    core."""
    return MAX_JOBS_PER_CORE * cores()


def checked_jobs(jobs, *, local: bool = True) -> int | None:
    """``jobs`` if it is None (the default) or an integer >= 1, and with a
    local cluster (``local``; not with a scheduler or a client, where
    ``jobs`` caps the cases in flight) at most :func:`max_jobs`; else
    ScenarioError naming it."""
    import numpy as np

    from drake_el.text import shown

    if jobs is not None and (
        isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1
    ):
        raise ScenarioError(f"jobs: expected None or an integer >= 1, got {shown(jobs)}")
    if jobs is not None and local and jobs > max_jobs():
        raise ScenarioError(
            f"jobs: {int(jobs)} worker processes is more than {max_jobs()} "
            f"({MAX_JOBS_PER_CORE} per core, {cores()} cores here)"
        )
    return None if jobs is None else int(jobs)


# How long a scheduler may take to answer before it counts as unreachable.
SCHEDULER_TIMEOUT_S = 10.0


def checked_scheduler(address, *, reach: bool = True) -> str | None:
    """``address`` if it is None or a Dask scheduler address such as
    ``tcp://host:8786`` (a ``host:port`` gets ``tcp://``), else
    ScenarioError naming ``--scheduler``. With ``reach`` (the default),
    the scheduler must also answer a client within SCHEDULER_TIMEOUT_S
    (else ScenarioError): the commands call this before they touch their
    folder, so that an unreachable scheduler leaves it as it was."""
    if address is None:
        return None
    if not isinstance(address, str) or not address.strip():
        raise ScenarioError(
            f"scheduler: expected an address such as tcp://host:8786, got {address!r}"
        )
    address = address.strip()
    if "://" not in address:
        address = f"tcp://{address}"
    protocol, _, rest = address.partition("://")
    host, _, port = rest.rpartition(":")
    if (
        protocol not in ("tcp", "tls", "inproc", "ucx", "ws", "wss")
        or not host
        or not port.isdigit()
    ):
        raise ScenarioError(
            f"scheduler: {address!r} is not a scheduler address (expected tcp://host:port)"
        )
    if reach:
        _reach_scheduler(address)
    return address


def _cannot_reach(address: str, error: BaseException) -> ScenarioError:
    text = " ".join(str(error).split())[:200] or type(error).__name__
    return ScenarioError(f"scheduler: cannot reach {address}: {text}")


def _reach_scheduler(address: str) -> None:
    """A client connects to the scheduler at ``address`` and leaves; a
    refused TCP connection fails at once, anything else within about
    SCHEDULER_TIMEOUT_S. ScenarioError when it cannot."""
    import socket

    from distributed import Client

    deadline = time.monotonic() + SCHEDULER_TIMEOUT_S
    protocol, _, rest = address.partition("://")
    if protocol in ("tcp", "tls", "ws", "wss"):
        host, _, port = rest.rpartition(":")
        try:
            socket.create_connection((host.strip("[]"), int(port)), SCHEDULER_TIMEOUT_S).close()
        except (OSError, ValueError) as e:
            raise _cannot_reach(address, e) from None
    left = max(1.0, deadline - time.monotonic())
    try:
        with _quiet_dask_logs(), Client(address, timeout=f"{left}s", set_as_default=False):
            pass
    except (OSError, TimeoutError, ValueError) as e:
        raise _cannot_reach(address, e) from None


def default_workers(num_cases: int) -> int:
    """Worker processes of the local cluster when ``jobs`` is not given,
    for every batch (reproduce, compare, study): one per case up to twice
    the cores (time-slicing three runs of similar length over two cores
    ends sooner than running two and then the third), and one per core for
    larger batches."""
    n = cores()
    return max(1, num_cases if num_cases <= 2 * n else n)


def local_workers(jobs: int | None, num_cases: int) -> int:
    """The worker processes of a local cluster for ``num_cases`` cases:
    ``jobs`` (default :func:`default_workers`), never more than the cases."""
    return max(1, min(jobs or default_workers(num_cases), num_cases))


@contextlib.contextmanager
def _quiet_dask_logs() -> Iterator[None]:
    """Dask's loggers in this process (the local scheduler's, the client's)
    say nothing below CRITICAL while the batch runs: a dead worker is
    reported in its case's outcome, not as log lines."""
    names = ("distributed", "tornado", "asyncio", "bokeh")
    before = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for n, level in before.items():
            logging.getLogger(n).setLevel(level)


def _start_local_cluster(workers: int):
    """A ``LocalCluster`` of ``workers`` processes, started in a thread of
    its own that blocks SIGINT and SIGTERM: its event loop and the worker
    processes inherit the block (a Ctrl-C or a group SIGTERM then reaches
    this process only), while this thread waits and answers them. A
    KeyboardInterrupt meanwhile kills the worker processes started so far,
    gives the start ABANDON_START_S to end, and is raised again."""
    from distributed import LocalCluster

    # Started first, here: starting the resource tracker later unblocks
    # the signals in the thread that starts it.
    multiprocessing.resource_tracker.ensure_running()
    before = {p.pid for p in multiprocessing.active_children()}
    box: dict = {}

    def start() -> None:
        signal.pthread_sigmask(signal.SIG_BLOCK, _HELD_SIGNALS)
        try:
            box["cluster"] = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",  # a free loopback port (None took 8787)
                worker_dashboard_address=None,
                silence_logs=logging.CRITICAL,
            )
        except BaseException as e:  # handed to the waiting thread
            box["error"] = e

    thread = threading.Thread(target=start, name="drake-el-cluster-start", daemon=True)
    thread.start()
    try:
        while thread.is_alive():
            thread.join(POLL_S)
    except KeyboardInterrupt:
        with interrupts_deferred():
            _abandon_start(thread, box, before)
        raise
    if "error" in box:
        error = box["error"]
        if isinstance(error, RuntimeError) and "failed to start" in str(error):
            raise RuntimeError(_workers_did_not_start()) from error
        raise error
    return box["cluster"]


def _workers_did_not_start() -> str:
    """Why a local cluster's worker processes may not start, in one line:
    each is a new Python process that imports the main script again."""
    import sys

    main_file = getattr(sys.modules.get("__main__"), "__file__", None)
    if main_file is not None and not os.path.isfile(main_file):
        return (
            f"the local Dask workers did not start: they import the main script, and "
            f"{main_file} is not a file (run the script from a file, or pass client= or "
            "scheduler=)"
        )
    return (
        "the local Dask workers did not start: a script that runs batches needs "
        'its code under if __name__ == "__main__": (docs/studies.md), since each '
        "worker imports it again"
    )


def _kill_new_children(before: set) -> None:
    for p in multiprocessing.active_children():
        if p.pid not in before:
            with contextlib.suppress(Exception):
                p.kill()


def _abandon_start(thread, box: dict, before: set) -> None:
    """After a Ctrl-C while a local cluster starts: its worker processes
    (the children started since ``before``) killed until the start ends,
    at most ABANDON_START_S; a cluster that started meanwhile closed."""
    deadline = time.monotonic() + ABANDON_START_S
    while thread.is_alive() and time.monotonic() < deadline:
        _kill_new_children(before)
        thread.join(POLL_S)
    cluster = box.get("cluster")
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=ABANDON_START_S)
    _kill_new_children(before)


@contextlib.contextmanager
def dask_client(*, scheduler: str | None = None, workers: int = 1) -> Iterator[object]:
    """A ``distributed.Client``: of the cluster at ``scheduler``, or of a
    new ``LocalCluster`` of ``workers`` processes (one thread each, bound
    to 127.0.0.1, its dashboard on a free loopback port), closed on exit."""
    import dask
    from distributed import Client

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s")
        except (OSError, TimeoutError) as e:
            raise ScenarioError(
                f"scheduler: cannot reach {scheduler}: {' '.join(str(e).split())[:200]}"
            ) from None
        with client:
            _note_retries(client, scheduler)
            yield client
        return
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = _start_local_cluster(workers)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def _allowed_failures() -> int:
    import dask

    return int(dask.config.get("distributed.scheduler.allowed-failures"))


def _note_retries(client, scheduler: str) -> None:
    """One line on stderr when the scheduler at ``scheduler`` retries a
    task whose worker died (its ``allowed-failures`` is not 0): a case that
    kills its worker then runs again, up to that many times more, before it
    counts as failed. The local cluster is started with 0."""
    try:
        retries = client.run_on_scheduler(_allowed_failures)
    except Exception:  # an old or restricted scheduler: nothing to say
        return
    if isinstance(retries, int) and retries > 0:
        print(
            f"drake-el: the scheduler at {scheduler} retries a case whose worker dies "
            f"(allowed-failures = {retries}): such a case runs up to {retries + 1} times "
            "before it counts as failed; start it with "
            "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=0 to fail it at once",
            file=sys.stderr,
        )


def _slots(client, jobs: int | None) -> int:
    """How many cases may be in flight: the cluster's worker threads (at
    least one worker is waited for), at most ``jobs``."""
    client.wait_for_workers(1, timeout=120)
    threads = sum(client.nthreads().values()) or 1
    return threads if jobs is None else max(1, min(threads, jobs))


def _failure(error: BaseException) -> str:
    from distributed import KilledWorker

    text = " ".join(str(error).split())
    if isinstance(error, KilledWorker):
        return "its worker process died while running it (killed, out of memory or aborted)"
    return f"{type(error).__name__}: {text[:300]}"


def run_cases(
    cases: Sequence[Case],
    *,
    on_outcome: Callable[[Outcome], None],
    on_progress: Callable[[str, float], None] | None = None,
    client=None,
    scheduler: str | None = None,
    jobs: int | None = None,
) -> None:
    """Runs every case on Dask and calls ``on_outcome`` with each outcome,
    in the calling thread, as it arrives.

    Args:
        cases: the cases, with unique keys; submitted in this order.
        on_outcome: receives each :class:`Outcome` (write its files here).
        on_progress: receives (key, simulated time) of the runs in
            progress, about every REPORT_PERIOD_S; (key, 0.0) when a run
            starts.
        client: a ``distributed.Client`` to use (and leave open); else one
            is made for the batch from ``scheduler``.
        scheduler: the address of a running Dask scheduler; None: a
            ``LocalCluster`` of ``jobs`` (default :func:`default_workers`;
            never more than the cases) worker processes on this machine.
        jobs: with a local cluster, its worker processes (at most
            :func:`max_jobs`); with a client or a scheduler, the most cases
            in flight at once (default: every worker thread).

    Raises:
        KeyboardInterrupt: after a Ctrl-C, once the runs in progress have
            stopped and their partial results were handed to
            ``on_outcome`` (within INTERRUPT_GRACE_S).
        ScenarioError: bad arguments (before any run), or a scheduler that
            cannot be reached.
    """
    keys = [c.key for c in cases]
    if len(set(keys)) != len(keys):
        raise ScenarioError("cases: their keys must be unique")
    jobs = checked_jobs(jobs, local=client is None and scheduler is None)
    scheduler = checked_scheduler(scheduler, reach=False)  # dask_client connects
    if not cases:
        return
    if client is None:
        workers = local_workers(jobs, len(cases))
        with _quiet_dask_logs(), dask_client(scheduler=scheduler, workers=workers) as new:
            _run_on(new, cases, on_outcome, on_progress, None if scheduler is None else jobs)
        return
    with _quiet_dask_logs():
        _run_on(client, cases, on_outcome, on_progress, jobs)


def _run_on(client, cases, on_outcome, on_progress, jobs) -> None:
    token = uuid.uuid4().hex
    messages: queue.SimpleQueue = queue.SimpleQueue()

    def on_message(event) -> None:  # in the client's event-loop thread
        _, msg = event
        if isinstance(msg, dict) and msg.get("token") == token:
            messages.put((msg["key"], float(msg["t"])))

    client.subscribe_topic(PROGRESS_TOPIC, on_message)
    try:
        _submit_and_collect(client, cases, on_outcome, on_progress, jobs, token, messages)
    finally:
        with contextlib.suppress(Exception):
            client.unsubscribe_topic(PROGRESS_TOPIC)


def _submit_and_collect(client, cases, on_outcome, on_progress, jobs, token, messages):
    slots = _slots(client, jobs)
    waiting = list(cases)
    running: dict = {}  # future -> case

    def drain_progress() -> None:
        while True:
            try:
                key, t = messages.get_nowait()
            except queue.Empty:
                return
            if on_progress is not None:
                on_progress(key, t)

    def collect(future) -> None:
        case = running.pop(future)
        try:
            result, worker = future.result()
            outcome = Outcome(case.key, result, None, worker)
        except Exception as e:  # the case's own failure; the batch goes on
            outcome = Outcome(case.key, None, _failure(e), "")
        finally:
            future.release()
        on_outcome(outcome)

    def submit_more() -> None:
        while waiting and len(running) < slots:
            case = waiting.pop(0)
            future = client.submit(
                run_case, case, token, key=f"drake-el-{token[:8]}-{case.key}", pure=False
            )
            running[future] = case

    try:
        submit_more()
        while running:
            time.sleep(POLL_S)
            drain_progress()
            for future in [f for f in running if f.done()]:
                collect(future)
            submit_more()
    except KeyboardInterrupt:
        # Runs in progress stop at their next report and come back with
        # what they logged; nothing more is submitted.
        waiting.clear()
        with interrupts_deferred():
            _stop_and_collect(client, token, running, collect, drain_progress)
        raise


def _stop_and_collect(client, token, running, collect, drain_progress) -> None:
    with contextlib.suppress(Exception):
        client.run(request_stop, token, on_error="ignore")
    deadline = time.monotonic() + INTERRUPT_GRACE_S
    while running and time.monotonic() < deadline:
        time.sleep(POLL_S)
        drain_progress()
        for future in [f for f in running if f.done()]:
            collect(future)
    for future in list(running):  # past the grace period: given up
        with contextlib.suppress(Exception):
            future.cancel()
        running.pop(future)


__all__ = [
    "Case",
    "Outcome",
    "checked_jobs",
    "dask_client",
    "default_workers",
    "local_workers",
    "max_jobs",
    "run_cases",
]
