"""examples/tutorial.ipynb: stored without outputs, and run top to bottom
(short horizons) by a Jupyter kernel of this interpreter, in an empty folder."""

import json
import sys
from pathlib import Path

NOTEBOOK = Path(__file__).resolve().parent.parent / "examples" / "tutorial.ipynb"
SHORT = {"DRAKE_EL_TUTORIAL_T_FINAL": "0.2", "DRAKE_EL_TUTORIAL_STUDY_T_FINAL": "0.2"}


def read_notebook():
    import nbformat

    return nbformat.read(NOTEBOOK, as_version=4)


def test_the_notebook_is_stored_without_outputs():
    nb = read_notebook()
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert len(code) >= 9
    for cell in code:
        assert cell.outputs == [], cell.source[:80]
        assert cell.execution_count is None, cell.source[:80]


def test_its_first_code_cell_reads_the_horizons_from_the_environment():
    first = next(c for c in read_notebook().cells if c.cell_type == "code")
    assert "parameters" in first.metadata.get("tags", [])
    for name in SHORT:
        assert f'os.environ.get("{name}"' in first.source


def _kernel_of_this_interpreter(folder: Path, monkeypatch) -> None:
    """A python3 kernelspec that starts sys.executable, first on JUPYTER_PATH
    (a python3 kernelspec of the user's would otherwise win)."""
    from ipykernel.kernelspec import get_kernel_dict

    spec = folder / "kernels" / "python3"
    spec.mkdir(parents=True)
    kernel = get_kernel_dict()
    assert kernel["argv"][0] == sys.executable
    (spec / "kernel.json").write_text(json.dumps(kernel))
    monkeypatch.setenv("JUPYTER_PATH", str(folder))
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(folder / "runtime"))


def _outputs(cell) -> tuple[str, set]:
    """The cell's text (streams and text/plain or text/html) and MIME types."""
    text, mimes = [], set()
    for out in cell.outputs:
        if out.output_type == "stream":
            text.append(out.text)
        elif out.output_type in ("display_data", "execute_result"):
            mimes |= set(out.data)
            text.append(out.data.get("text/html", "") or out.data.get("text/plain", ""))
    return "".join(text), mimes


def test_the_notebook_runs_top_to_bottom(tmp_path, monkeypatch):
    import nbformat
    from nbclient import NotebookClient

    _kernel_of_this_interpreter(tmp_path / "jupyter", monkeypatch)
    for name, value in SHORT.items():
        monkeypatch.setenv(name, value)
    work = tmp_path / "work"
    work.mkdir()
    nb = read_notebook()
    nb.cells.append(nbformat.v4.new_code_cell("import sys\nprint(sys.executable)"))
    NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(work)}}
    ).execute()

    code = [c for c in nb.cells if c.cell_type == "code"]
    for cell in code:  # execute() raises on an error; no cell warns on stderr either
        streams = [o for o in cell.outputs if o.output_type == "stream"]
        assert all(o.name == "stdout" for o in streams), (cell.source[:60], streams)

    def cell_with(call: str):
        (cell,) = [c for c in code if call in c.source]
        return cell

    def text(call: str) -> str:
        return _outputs(cell_with(call))[0]

    def images(call: str) -> int:
        return sum("image/png" in o.get("data", {}) for o in cell_with(call).outputs)

    assert "here 0.2 s" in text("replace(letter") and "refused: trigger.sigma" in text(
        "replace(letter"
    )
    diagram, mimes = _outputs(cell_with("write_diagram("))
    assert "image/svg+xml" in mimes or "digraph" in diagram
    assert "finished at t = 0.2 s" in text("result = run(scenario)")
    assert images("plots.tracking_figure") == 3
    assert '<iframe srcdoc="' in text("write_replay(")
    assert "Theory report" in text("theory_report(") and "Theorem 2: k1 = 0.9" in text(
        "theory_report("
    )
    assert text("run_study(").startswith("4 cases: 4 run now, 0 done earlier, 0 failed")
    assert images("run_study(") == 1  # tradeoff.png, once
    assert "floor 0.5" in text("trigger_law=law") and "eq. (10)" in text("trigger_law=law")
    # The kernel ran this interpreter, and the notebook wrote only into its folder.
    assert code[-1].outputs[0].text.strip() == sys.executable
    results = work / "results" / "tutorial"
    for name in ("diagram.dot", "observer.png", "tracking.png", "triggers.png", "replay.html"):
        assert (results / name).stat().st_size > 0, name
    assert (results / "study" / "runs.csv").is_file()
    assert sorted(p.name for p in work.iterdir()) == ["results"]
