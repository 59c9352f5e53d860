"""docs/testing-systems.md: each of its Python blocks runs as a script (in a
fresh interpreter, in an empty folder) and prints the numbers the page
quotes beside its hand computations."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

PAGE = Path(__file__).resolve().parent.parent / "docs" / "testing-systems.md"
BLOCKS = re.findall(r"```python\n(.*?)```", PAGE.read_text(), flags=re.S)

# What each block prints (the page quotes these after the block).
PRINTED = [
    ["tau-hat = [10.1 -0.2]", "z+ = [-0.0517 -0.196  -0.684   0.022   0.495   2.01  ]"],
    [
        "u = [-3.37333333 -0.92      ]",
        "h after the event = -0.4951",
        "h after tau-hat moved = 4.5337",
        "u after the second event = [-3.64       -1.00333333]",
    ],
    [
        "follower 1: [x_i1r; x_i2r] = [-2.5  2.  -0.2 -1. ]",
        "follower 2: [x_i1r; x_i2r] = [ 1.  -1.   0.1  0. ]",
        "follower 3: [x_i1r; x_i2r] = [ 3.5 -4.   0.4 -1. ]",
        "follower 4: [x_i1r; x_i2r] = [ 1.  -1.   0.1  0. ]",
    ],
]


def test_the_page_has_one_block_per_system():
    assert len(BLOCKS) == len(PRINTED) == 3
    for block, system in zip(BLOCKS, ("observer", "controller", "graph_mux")):
        assert f"from drake_el.systems.{system} import" in block


@pytest.mark.parametrize("index", range(len(PRINTED)))
def test_each_block_runs_as_a_script_and_prints_the_quoted_numbers(index, tmp_path):
    script = tmp_path / "block.py"
    script.write_text(BLOCKS[index])
    proc = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert len(lines) == len(PRINTED[index]), lines
    for line, start in zip(lines, PRINTED[index]):
        assert line.startswith(start), (line, start)
    assert list(tmp_path.iterdir()) == [script]  # writes nothing
