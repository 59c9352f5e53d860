"""The README's Python example runs as written."""

import re
from pathlib import Path

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()


def test_python_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    assert blocks, "README has no Python example"
    exec(compile(blocks[0], "README.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("digraph"), out[0]  # the Graphviz export
    complete, counts = out[-1].split(" ", 1)
    assert complete == "True"  # result.complete
    counts = [int(c) for c in counts.strip("[]").split(",")]
    # 2 s of periodic checks every 1 ms: four followers, each with events,
    # at most one per check
    assert len(counts) == 4 and all(0 < c <= 2000 for c in counts), counts


def test_ci_commands_are_marked():
    assert "<!-- ci:install -->" in README and "<!-- ci:test -->" in README
