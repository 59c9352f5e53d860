"""docs/results.md has its tables (docs/make_results.py writes them from a
short run in tests/test_compare.py); every Python snippet of docs/ runs as a
script."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from support import check_results_markdown

ROOT = Path(__file__).resolve().parent.parent


def test_committed_results_have_the_tables():
    check_results_markdown((ROOT / "docs" / "results.md").read_text())


# A snippet right after this comment is not a script (a signature).
NOT_A_SCRIPT = "<!-- not a script"
# README.md's snippet runs in tests/test_readme.py, and docs/testing-systems.md's
# in tests/test_docs_systems.py (which also checks the numbers they print).
SNIPPET_PAGES = sorted(p for p in (ROOT / "docs").glob("*.md") if p.name != "testing-systems.md")


def python_snippets(text: str) -> list[tuple[int, str]]:
    """(line number, code) of each ```python block not marked NOT_A_SCRIPT."""
    out = []
    for m in re.finditer(r"^```python\n(.*?)^```$", text, flags=re.S | re.M):
        before = text[: m.start()].rstrip().splitlines()
        if before and before[-1].startswith(NOT_A_SCRIPT):
            continue
        out.append((text.count("\n", 0, m.start()) + 1, m.group(1)))
    return out


SNIPPETS = [
    pytest.param(code, id=f"{page.name}:{line}")
    for page in SNIPPET_PAGES
    for line, code in python_snippets(page.read_text())
]


def test_the_docs_have_snippets_and_the_study_one_is_guarded():
    names = {p.values[0] for p in SNIPPETS}
    assert len(SNIPPETS) >= 4, [p.id for p in SNIPPETS]
    study = [code for code in names if "run_study(" in code]
    assert study and all('if __name__ == "__main__":' in code for code in study)


@pytest.mark.slow
@pytest.mark.parametrize("code", SNIPPETS)
def test_every_docs_snippet_runs_as_a_script(code, tmp_path):
    """Saved as a file and run by Python in an empty folder (the examples
    beside it, as in a checkout): it ends with exit code 0, and what it
    writes stays in that folder."""
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    script = tmp_path / "snippet.py"
    script.write_text(code)
    proc = subprocess.run(
        [sys.executable, str(script)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "MPLBACKEND": "Agg"},
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    if "run_study(" in code:
        complete, ran, resumed = proc.stdout.split()[-3:]
        assert complete == "True" and int(ran) == 9, proc.stdout
        assert (tmp_path / "results" / "sigma" / "study.json").is_file()


def test_the_departures_table_of_the_docs_is_the_code_s():
    """docs/modelling-choices.md's table is drake_el.choices.DEPARTURES."""
    from drake_el.choices import departures_table

    text = (ROOT / "docs" / "modelling-choices.md").read_text()
    block = re.search(r"<!-- departures: begin -->\n(.*?)\n<!-- departures: end -->", text, re.S)
    assert block is not None and block.group(1) == departures_table()
