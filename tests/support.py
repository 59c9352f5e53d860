"""What several test files use: the repository's folders and loading a
script (an example, a benchmark) as a module."""

import importlib.util
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"
BENCHMARKS = REPO / "benchmarks"


def load_module(path: Path, name: str | None = None):
    """The Python file at ``path`` imported as a module (not on sys.path)."""
    path = Path(path)
    spec = importlib.util.spec_from_file_location(name or path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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
    """docs/results.md's shape: its header lines, the claims table and one
    row per compare variant."""
    from drake_el.compare import VARIANTS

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
