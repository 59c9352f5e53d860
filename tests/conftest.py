import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def dask_client():
    """One local Dask cluster (two worker processes) for the tests of a
    test process that run batches in Python; the CLI makes its own."""
    from drake_el.runner import dask_client as make_client

    with make_client(workers=2) as client:
        yield client
