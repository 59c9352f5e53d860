"""Package hygiene: import without side effects, lint clean."""

import ast
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_import_has_no_side_effects():
    code = (
        "import sys, drake_el; "
        "assert 'pydrake' not in sys.modules, 'import drake_el loaded pydrake'; "
        "assert 'matplotlib' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_math_modules_import_nothing_from_pydrake():
    code = (
        "import sys, drake_el.graph, drake_el.laws, drake_el.observer_laws, drake_el.arm_kinematics; "
        "assert not any(m.startswith('pydrake') for m in sys.modules)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.skipif(importlib.util.find_spec("ruff") is None, reason="ruff is a test extra")
def test_ruff_is_clean():
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "drake_el", "tests", "benchmarks", "examples"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout


def _imports_of(path: Path, module: str, modules: set[str]) -> set[str]:
    """The drake_el modules that ``module`` (source ``path``) imports, at
    module level or inside functions: ``import a.b``, ``from a.b import c``
    (c itself when it is a module) and relative imports."""
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            names = [f"{base}.{a.name}" for a in node.names] + [base]
        else:
            continue
        for name in names:
            # the longest prefix that is one of drake_el's modules
            while name and name not in modules:
                name = name.rpartition(".")[0]
            if name and name != module and name != "drake_el":
                found.add(name)
    return found


def import_graph() -> dict[str, set[str]]:
    """drake_el's modules and the drake_el modules each imports (from their
    source). A package's __init__ is not counted as imported by its own
    submodules (Python runs it first, but it only gathers their names)."""
    files = {}
    for path in sorted((ROOT / "drake_el").rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        files[".".join(parts)] = path
    return {m: _imports_of(p, m, set(files)) for m, p in files.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (its modules in order), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(m):
        state[m] = 1
        path.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return path[path.index(n) :] + [n]
            if n not in state:
                found = visit(n)
                if found:
                    return found
        path.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return None


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycles():
    graph = import_graph()
    assert {"drake_el.theory.report", "drake_el.text", "drake_el.choices"} <= set(graph)
    assert "drake_el.choices" in graph["drake_el.theory.report"]
    cycle = _cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def test_neutral_modules_import_no_systems_and_no_theory():
    graph = import_graph()
    assert graph["drake_el.text"] == set()
    for module in (
        "drake_el.laws",
        "drake_el.observer_laws",
        "drake_el.graph",
        "drake_el.text",
        "drake_el.choices",
    ):
        assert not any(m.startswith("drake_el.systems") for m in graph[module]), module
    assert not any(m.startswith("drake_el.theory") for m in graph["drake_el.results"])
