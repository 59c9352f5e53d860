"""Shared fixtures and marks: the letter's scenario, the command line run
in this process, a script loaded as a module, and one local Dask cluster
per test process for the batches run from Python."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: runs simulations of seconds or starts processes (deselect: -m 'not slow')"
    )


@pytest.fixture(scope="module")
def letter():
    """The letter's scenario (a new one per test module)."""
    from drake_el.scenario import load_scenario

    return load_scenario()


@pytest.fixture
def run_cli(capsys):
    """``run_cli(*args)`` runs drake-el in this process: (exit code, stdout
    lines, stderr lines without the theory report's warnings)."""
    from drake_el import cli

    def run(*args):
        code = cli.main([str(a) for a in args])
        captured = capsys.readouterr()
        err = [e for e in captured.err.splitlines() if not e.startswith("warning:")]
        return code, captured.out.splitlines(), err

    return run


@pytest.fixture
def load_module():
    """``load_module(path)``: a script (an example, a benchmark) as a module."""
    from support import load_module as load

    return load


_CLUSTER: dict = {}  # the test process's one local cluster, made on first use


@pytest.fixture(scope="session")
def dask_client():
    """One local Dask cluster (two worker processes) for the tests of a
    test process that run batches in Python, made by the first test that
    asks and closed when pytest ends (pytest_unconfigure); the CLI makes
    its own."""
    if "client" not in _CLUSTER:
        from drake_el.runner import dask_client as make_client

        context = make_client(workers=2)
        _CLUSTER["client"] = context.__enter__()
        _CLUSTER["context"] = context
    return _CLUSTER["client"]


def pytest_unconfigure(config):
    context = _CLUSTER.pop("context", None)
    if context is not None:
        context.__exit__(None, None, None)
