"""docs/make_results.py writes docs/results.md's tables from a short run;
every Python snippet of docs/ runs as a script."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from drake_el.compare import VARIANTS

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "docs" / "make_results.py"
CLAIMS_HEADER = "| claim of the letter | measured here | verdict |"
VARIANTS_HEADER = "| variant | ended | events per follower |"


def table_after(lines: list[str], header_start: str) -> list[str]:
    """The rows (header and separator left out) of the table whose header
    line starts with ``header_start``."""
    start = next(i for i, line in enumerate(lines) if line.startswith(header_start))
    assert lines[start + 1].startswith("|---"), lines[start + 1]
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append(line)
    return rows


def check_results_markdown(text: str) -> None:
    lines = text.splitlines()
    assert lines[0] == "# Results"
    for key in ("- date: ", "- horizon: ", "- drake_el ", "- machine: "):
        assert any(line.startswith(key) for line in lines), key
    assert any(", drake " in line for line in lines if line.startswith("- drake_el "))
    assert any(" cores" in line for line in lines if line.startswith("- machine: "))
    claims = table_after(lines, CLAIMS_HEADER)
    assert [r.split("|")[1].strip().split(":")[0] for r in claims] == [
        "Fig. 3",
        "Fig. 4",
        "Fig. 5 / Theorem 3",
        "Event triggering reduces the update frequency",
    ]
    variants = table_after(lines, VARIANTS_HEADER)
    assert len(variants) == len(VARIANTS)
    for row, v in zip(variants, VARIANTS):
        assert row.startswith(f"| {v.label}"), (row, v.label)


def test_make_results_writes_the_tables(tmp_path):
    out = tmp_path / "results.md"
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    )
    proc = subprocess.run(
        [
            sys.executable,
            str(SCRIPT),
            "--t-final",
            "0.02",
            "--output",
            str(out),
            "--workdir",
            str(tmp_path / "runs"),
            "--jobs",
            "2",
        ],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    text = out.read_text()
    check_results_markdown(text)
    assert "- horizon: 0.02 s" in text
    assert (tmp_path / "runs" / "reproduce" / "report.md").is_file()
    assert (tmp_path / "runs" / "compare" / "compare.md").is_file()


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
