"""Package hygiene: import without side effects, lint clean."""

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
        "import sys, drake_el.graph, drake_el.laws; "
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
