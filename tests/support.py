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
