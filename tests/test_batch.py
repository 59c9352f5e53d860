"""The batch skeleton (drake_el.batch.run_batch) on its own: what it
leaves in a folder after a Ctrl-C, and that it refuses a folder before
writing anything."""

import json

import pytest

from drake_el.batch import BatchCase, run_batch
from drake_el.results import RUN_FILES, RUN_QUEUED, FolderLayout
from drake_el.scenario import ScenarioError, load_scenario, replace

LAYOUT = FolderLayout(
    "compare", ("summary.json",), {"variants/a": RUN_FILES, "variants/b": RUN_FILES}
)


def summary(folder):
    return json.loads((folder / "summary.json").read_text())


def test_a_ctrl_c_leaves_each_run_written_the_rest_queued_and_the_marker_incomplete(
    tmp_path, dask_client
):
    periodic = replace(load_scenario(), **{"trigger.mode": "periodic"})
    cases = [BatchCase(key, periodic, 30.0, tmp_path / "variants" / key) for key in ("a", "b")]
    failures, reports = [], []

    def progress(key, t):
        if t > 0:  # as the signal would be, in the waiting loop
            raise KeyboardInterrupt

    def on_failure(error):
        failures.append(type(error).__name__)
        return {"complete": False, "reason": "interrupted here"}

    with pytest.raises(KeyboardInterrupt):
        run_batch(
            tmp_path,
            LAYOUT,
            cases,
            report=reports.append,
            on_failure=on_failure,
            on_progress=progress,
            client=dask_client,
            jobs=1,
        )
    assert failures == ["KeyboardInterrupt"] and reports == []
    assert summary(tmp_path) == {"complete": False, "reason": "interrupted here"}
    first = summary(tmp_path / "variants" / "a")
    assert first["complete"] is False and first["stop_kind"] == "interrupted"
    assert (tmp_path / "variants" / "a" / "trajectories.npz").is_file()
    assert summary(tmp_path / "variants" / "b") == {"complete": False, "reason": RUN_QUEUED}


def test_a_folder_that_cannot_be_used_is_refused_before_any_write(tmp_path):
    (tmp_path / "variants").write_text("a file where a folder goes")
    with pytest.raises(ScenarioError, match="outdir: .*variants exists and is not a folder"):
        run_batch(tmp_path, LAYOUT, [], report=lambda outcomes: {})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["variants"]
